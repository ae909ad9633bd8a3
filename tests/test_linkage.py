"""The linkage format: derived equations checked at configurations computed
independently (numpy forward kinematics), equivalence with the hand-written examples, the
classes at known singular configurations, sections, and the user errors."""

import copy
import json
import math
from math import pi
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from jobs import pipeline
from singmap.cli import main
from solver.classify import Classifier
from solver.model import MechanismError, compile_mechanism, load_mechanism

EXAMPLES = Path(__file__).parent.parent / "examples"
LINKAGES = EXAMPLES / "linkages"
RNG_SEED = 5


def model_of(name: str):
    """The compiled model of an example linkage."""
    return compile_mechanism(load_mechanism(LINKAGES / f"{name}.json"))


def linkage(name: str) -> dict:
    """An example linkage document (a fresh copy to modify)."""
    return json.loads((LINKAGES / f"{name}.json").read_text())


def angle(v: np.ndarray) -> float:
    """The direction angle of a planar vector."""
    return float(np.arctan2(v[1], v[0]))


def rot(t: float) -> np.ndarray:
    """The planar rotation by t."""
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def circles(c1, r1, c2, r2, side: int) -> np.ndarray | None:
    """A meeting point of the circles (c1, r1) and (c2, r2) (side +1 or -1), or None."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d = np.linalg.norm(c2 - c1)
    if d > r1 + r2 or d < abs(r1 - r2) or d == 0:
        return None
    a = (r1**2 - r2**2 + d**2) / (2 * d)
    h = np.sqrt(max(r1**2 - a**2, 0.0))
    e = (c2 - c1) / d
    return c1 + a * e + side * h * np.array([-e[1], e[0]])


def residual(model, values: dict[str, float]) -> float:
    """The largest loop residual at user values given by name."""
    u = np.array([values[v.name] for v in model.mechanism.variables])
    return float(np.abs(model.phi_at(model.q_of(u))[: model.N]).max())


def roles(model) -> dict[str, set[str]]:
    """Variable names by role."""
    out: dict[str, set[str]] = {"input": set(), "output": set(), "passive": set()}
    for v in model.mechanism.variables:
        out[v.role].add(v.name)
    return out


# Forward kinematics of each example, written from its geometry (not from the derived text).

def fourbar(a: float, side: int) -> dict | None:
    """Crank angle a: the four-bar A = 0, D = (4, 0), AB = 2, BC = 4, DC = 3."""
    B, D = 2 * np.array([np.cos(a), np.sin(a)]), np.array([4.0, 0.0])
    C = circles(B, 4, D, 3, side)
    return None if C is None else {"A": a, "th_coupler": angle(C - B), "D": angle(C - D)}


def fivebar(a1: float, a2: float, side: int) -> dict | None:
    """Input angles: the five-bar A1 = 0, A2 = (2, 0), proximal 1.5, distal 2."""
    B1 = 1.5 * np.array([np.cos(a1), np.sin(a1)])
    B2 = np.array([2.0, 0.0]) + 1.5 * np.array([np.cos(a2), np.sin(a2)])
    P = circles(B1, 2, B2, 2, side)
    if P is None:
        return None
    return {"tA1": a1, "tA2": a2, "th_dist1": angle(P - B1), "th_dist2": angle(P - B2),
            "x": P[0], "y": P[1]}


def rpr3(x: float, y: float, phi: float) -> dict:
    """Platform pose: the 3-RPR leg lengths and angles (inverse kinematics)."""
    base = np.array([[0, 0], [1.5, 0], [0.4, 1.2]])
    plat = np.array([[0, 0], [0.6, 0], [0.25, 0.45]])
    values = {"x": x, "y": y, "phi": phi}
    for i in range(3):
        leg = np.array([x, y]) + rot(phi) @ plat[i] - base[i]
        values[f"r{i + 1}"], values[f"th_cyl{i + 1}"] = np.linalg.norm(leg), angle(leg)
    return values


def slider_crank(t: float) -> dict:
    """Crank angle t: the in-line slider-crank, crank 1, rod 2.5."""
    B = np.array([np.cos(t), np.sin(t)])
    s = np.cos(t) + np.sqrt(2.5**2 - np.sin(t) ** 2)
    return {"t": t, "s": s, "th_rod": angle(np.array([s, 0.0]) - B)}


def stephenson(a: float, side1: int, side2: int) -> dict | None:
    """Crank angle a: the Stephenson III six-bar, four-bar first, then the dyad E-G-F."""
    B, D, F = 1.5 * np.array([np.cos(a), np.sin(a)]), np.array([4.0, 0]), np.array([2.0, 4])
    C = circles(B, 3.5, D, 3, side1)
    if C is None:
        return None
    tc = angle(C - B)
    E = B + rot(tc) @ np.array([1.5, 1.5])
    G = circles(E, 2.5, F, 2, side2)
    if G is None:
        return None
    return {"A": a, "th_coupler": tc, "th_rocker": angle(C - D), "th_link5": angle(G - E),
            "F": angle(G - F)}


def watt(a: float, side1: int, side2: int) -> dict | None:
    """Crank angle a: the Watt II six-bar, first four-bar, then the second from E."""
    B, D, G = np.array([np.cos(a), np.sin(a)]), np.array([3.0, 0]), np.array([6.0, 0])
    C = circles(B, 3, D, 2, side1)
    if C is None:
        return None
    tr = angle(C - D)
    E = D + rot(tr) @ np.array([1.5, 1.0])
    F = circles(E, 3, G, 2, side2)
    if F is None:
        return None
    return {"A": a, "th_coupler": angle(C - B), "th_rocker": tr, "th_coupler2": angle(F - E),
            "G": angle(F - G)}


def planar_2dof(ta: float, te: float, s1: int, s2: int) -> dict | None:
    """Input angles: the paper's manipulator (A = (-2, 0), D = 0, E = (1, 0))."""
    A, D, E = np.array([-2.0, 0]), np.zeros(2), np.array([1.0, 0])
    B = A + np.array([np.cos(ta), np.sin(ta)])
    C = circles(B, 1, D, 2, s1)
    if C is None:
        return None
    F = E + 3 * np.array([np.cos(te), np.sin(te)])
    G = circles(C, 1.5, F, 2, s2)
    if G is None:
        return None
    return {"A": ta, "E": te, "th_BC": angle(C - B), "th_DC": angle(C - D),
            "th_CG": angle(G - C), "th_GF": angle(F - G), "x": G[0], "y": G[1]}


def configurations(fk, count: int, *ranges) -> list[dict]:
    """``count`` configurations of ``fk`` at random arguments (skipping unassemblable ones)."""
    rng = np.random.default_rng(RNG_SEED)
    found = []
    while len(found) < count:
        args = [rng.uniform(lo, hi) if isinstance(lo, float) else rng.choice((lo, hi))
                for lo, hi in ranges]
        values = fk(*args)
        if values is not None:
            found.append(values)
    return found


def rssr(t: float, side: int) -> dict | None:
    """Crank angle t: the RSSR; |B - C| = 3.5 with B = (cos t, sin t, 0) and the rocker's
    C = (2, 3 - 2 sin psi, 2 cos psi) gives sin psi in closed form."""
    v = ((2 - np.cos(t)) ** 2 + (3 - np.sin(t)) ** 2 + 4 - 3.5**2) / (4 * (3 - np.sin(t)))
    if abs(v) > 1:
        return None
    psi = np.arcsin(v) if side > 0 else np.sign(v) * pi - np.arcsin(v)
    return {"t": t, "psi": float((psi + pi) % (2 * pi) - pi)}


def rusr(t: float, side: int) -> dict | None:
    """Crank angle t: the RUSR; the RSSR's rocker angle, then the universal joint's angles
    from the coupler's direction w = (C - B) / 3.5 = Rz(t + B_1) Ry(B_2) (1, 0, 0)."""
    values = rssr(t, side)
    if values is None:
        return None
    psi = values["psi"]
    B = np.array([np.cos(t), np.sin(t), 0.0])
    C = np.array([2.0, 3 - 2 * np.sin(psi), 2 * np.cos(psi)])
    w = (C - B) / 3.5
    first = np.arctan2(w[1], w[0]) - t
    return {**values, "B_1": float((first + pi) % (2 * pi) - pi), "B_2": -np.arcsin(w[2])}


def rsrc(t: float, side: int, flip: int) -> dict | None:
    """Crank angle t: the spatial slider-crank; the ball B at 3 from the slider's point
    (s, 0.5, 2) gives s, then B - (s, 0.5, 2) = Rx(s_t) Rz(E) (-3, 0, 0) gives E and s_t."""
    B = np.array([np.cos(t), np.sin(t), 0.0])
    s = B[0] + side * np.sqrt(9 - (B[1] - 0.5) ** 2 - 4)
    rel = B - np.array([s, 0.5, 2.0])
    cos_e = -rel[0] / 3
    sin_e = flip * np.sqrt(1 - cos_e**2)
    alpha = np.arctan2(-rel[2] / (3 * sin_e), -rel[1] / (3 * sin_e))
    if not -2 <= s <= 5:
        return None
    return {"t": t, "s_d": s, "E": float(np.arctan2(sin_e, cos_e)), "s_t": float(alpha)}


SPHERICAL = {"a": np.array([0.0, 0, 1]), "b": np.array([np.sin(pi / 9), 0, np.cos(pi / 9)]),
             "c": np.array([0.673648, 0.729444, 0.118782]),
             "d": np.array([np.sin(pi / 3), 0, np.cos(pi / 3)])}


def turned(axis: np.ndarray, t: float, v: np.ndarray) -> np.ndarray:
    """``v`` turned by t about the unit axis (scipy's rotation vectors)."""
    return Rotation.from_rotvec(t * axis / np.linalg.norm(axis)).apply(v)


def rocker_angles(target: np.ndarray, cosine: float) -> list[float]:
    """The rocker angles psi at which ``target . (c turned by psi about d) = cosine``."""
    d, c = SPHERICAL["d"] / np.linalg.norm(SPHERICAL["d"]), SPHERICAL["c"]
    c = c / np.linalg.norm(c)
    along = d * (d @ c)
    p, q, k = target @ (c - along), target @ np.cross(d, c), cosine - target @ along
    if abs(k) > np.hypot(p, q):
        return []
    base, spread = np.arctan2(q, p), np.arccos(k / np.hypot(p, q))
    return [float((base + s * spread + pi) % (2 * pi) - pi) for s in (-1, 1)]


def spherical_fourbar(theta: float, side: int) -> dict | None:
    """Crank angle theta: the spherical four-bar, the coupler keeping angle(b, c)."""
    b = SPHERICAL["b"] / np.linalg.norm(SPHERICAL["b"])
    c = SPHERICAL["c"] / np.linalg.norm(SPHERICAL["c"])
    psis = rocker_angles(turned(SPHERICAL["a"], theta, b), b @ c)
    return {"A": theta, "D": psis[int(side > 0)]} if psis else None


def rps3(roll: float, pitch: float) -> dict | None:
    """Platform roll and pitch at z = 1.2: the 3-RPS's x, y, yaw from its three leg planes
    (scipy's root finder), then the leg lengths and angles."""
    f = np.radians([90, 210, 330])
    base = np.stack([np.cos(f), np.sin(f), 0 * f], axis=1)
    axes = np.stack([-np.sin(f), np.cos(f), 0 * f], axis=1)
    plat = 0.5 * base

    def legs(x, y, yaw):
        """The leg vectors from the base joints to the platform's spherical joints."""
        turn = Rotation.from_euler("xyz", [roll, pitch, yaw])
        return np.array([x, y, 1.2]) + turn.apply(plat) - base

    solution = root(lambda p: np.einsum("ij,ij->i", legs(*p), axes), [0.0, 0.0, 0.0])
    if not solution.success:
        return None
    x, y, yaw = solution.x
    values = {"roll": roll, "pitch": pitch, "yaw": yaw, "z": 1.2}
    for i, v in enumerate(legs(x, y, yaw)):
        values[f"r{i + 1}"] = np.linalg.norm(v)
        values[f"a{i + 1}"] = float(np.arctan2(np.cross([0, 0, 1], v) @ axes[i], v[2]))
    return values


SIDES = (-1, 1)
CASES = {
    "fourbar": (fourbar, [(-pi, pi), SIDES], {"A"}, {"D"}),
    "fivebar": (fivebar, [(-pi, pi), (-pi, pi), SIDES], {"tA1", "tA2"}, {"x", "y"}),
    "3rpr": (rpr3, [(0.3, 1.0), (0.3, 0.8), (-0.5, 0.5)], {"r1", "r2", "r3"},
             {"x", "y", "phi"}),
    "slider_crank": (slider_crank, [(-pi, pi)], {"t"}, {"s"}),
    "stephenson6": (stephenson, [(-pi, pi), SIDES, SIDES], {"A"}, {"F"}),
    "watt6": (watt, [(-pi, pi), SIDES, SIDES], {"A"}, {"G"}),
    "planar_2dof": (planar_2dof, [(-pi, pi), (-pi, pi), SIDES, SIDES], {"A", "E"}, {"x", "y"}),
    "rssr": (rssr, [(-pi, pi), SIDES], {"t"}, {"psi"}),
    "spherical_fourbar": (spherical_fourbar, [(-pi, pi), SIDES], {"A"}, {"D"}),
    "rusr": (rusr, [(-pi, pi), SIDES], {"t"}, {"psi"}),
    "rsrc": (rsrc, [(-pi, pi), SIDES, SIDES], {"t"}, {"s_d"}),
    "3rps_section": (rps3, [(-0.4, 0.4), (-0.4, 0.4)], {"r1", "r2", "r3"},
                     {"z", "roll", "pitch"}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_derived_equations_vanish_on_independent_configurations(name):
    fk, ranges, inputs, outputs = CASES[name]
    model = model_of(name)
    assert roles(model)["input"] == inputs and roles(model)["output"] == outputs
    for values in configurations(fk, 8, *ranges):
        assert residual(model, values) < 1e-9
    # and they are not satisfied by a perturbed configuration
    values = dict(configurations(fk, 1, *ranges)[0])
    name = sorted(roles(model)["passive"] or roles(model)["output"])[0]
    values[name] += 0.1
    assert residual(model, values) > 1e-3


@pytest.mark.parametrize(("hand", "link", "names"), [
    ("fourbar", "fourbar", {"t1": "A", "t2": "th_coupler", "t3": "D"}),
    ("planar_2dof", "planar_2dof", {"x": "x", "y": "y", "tA": "A", "tE": "E", "tB": "th_BC",
                                    "tC": "th_CG", "tD": "th_DC", "tG": "th_GF"}),
])
def test_same_singularity_set_as_the_hand_written_file(hand, link, names):
    """Phi_linkage = M Phi_hand for an invertible constant M, so L_linkage = M L_hand and every
    rank (hence every singularity and class) is the same at every configuration."""
    by_hand = compile_mechanism(load_mechanism(EXAMPLES / f"{hand}.json"))
    derived = model_of(link)
    assert {v.name: v.role for v in by_hand.mechanism.variables} == {
        h: next(v.role for v in derived.mechanism.variables if v.name == d)
        for h, d in names.items()}
    rng = np.random.default_rng(RNG_SEED)
    column = dict(zip(names, rng.uniform(-3, 3, (len(names), 40)), strict=True))
    hand_of = {d: h for h, d in names.items()}
    u_hand = np.stack([column[v.name] for v in by_hand.mechanism.variables], axis=1)
    u_derived = np.stack([column[hand_of[v.name]] for v in derived.mechanism.variables], axis=1)
    phi_h = by_hand.phi_at(by_hand.q_of(u_hand))[:, : by_hand.N]
    phi_d = derived.phi_at(derived.q_of(u_derived))[:, : derived.N]
    M, *_ = np.linalg.lstsq(phi_h, phi_d, rcond=None)
    assert np.abs(phi_h @ M - phi_d).max() < 1e-9
    assert np.linalg.cond(M) < 1e3


def classify_at(model, values: dict[str, float], half: float = 0.02):
    """The classification of a small box of coordinates around a configuration."""
    u = np.array([values[v.name] for v in model.mechanism.variables])
    q = model.q_of(u)
    lo = np.maximum(q - half, model.q_lo)
    hi = np.minimum(q + half, model.q_hi)
    return Classifier(model, 0.2).classify(lo, hi)


def fivebar_leg_stretched() -> dict:
    """Leg 1 of the five-bar stretched (proximal and distal links aligned) at angle 1.2."""
    P = 3.5 * np.array([np.cos(1.2), np.sin(1.2)])
    B2 = circles(np.array([2.0, 0]), 1.5, P, 2, 1)
    return {"tA1": 1.2, "th_dist1": 1.2, "tA2": angle(B2 - np.array([2.0, 0])),
            "th_dist2": angle(P - B2), "x": P[0], "y": P[1]}


def fivebar_distal_aligned() -> dict:
    """The two distal links of the five-bar on one line: B1 = (-1, h), P = (1, h), B2 = (3, h)."""
    h = np.sqrt(1.5**2 - 1)
    return {"tA1": angle(np.array([-1, h])), "tA2": angle(np.array([1, h])), "th_dist1": 0.0,
            "th_dist2": pi, "x": 1.0, "y": h}


def spherical_dead_point(stretched: bool, branch: int = 0) -> dict:
    """A dead point of the spherical crank-rocker: crank and coupler on one great circle,
    the rocker's axis at arc crank + coupler (stretched) or coupler - crank (folded) from a
    (two rocker angles each, ``branch`` 0 or 1)."""
    arcs = {k: np.arccos(SPHERICAL[k] @ SPHERICAL[m] / np.linalg.norm(SPHERICAL[k])
                         / np.linalg.norm(SPHERICAL[m])) for k, m in ("ab", "bc", "cd", "da")}
    reach = arcs["a"] + arcs["b"] if stretched else arcs["b"] - arcs["a"]
    psi = rocker_angles(SPHERICAL["a"], np.cos(reach))[branch]
    c = turned(SPHERICAL["d"], psi, SPHERICAL["c"])
    theta = np.arctan2(c[1], c[0]) + (0 if stretched else pi)
    return {"A": float((theta + pi) % (2 * pi) - pi), "D": psi}


def test_the_spherical_four_bar_is_a_grashof_crank_rocker():
    """Shortest + longest arc < the other two, the crank shortest: the crank turns fully and
    the rocker has the two dead points classified below."""
    arcs = [np.degrees(np.arccos(SPHERICAL[k] @ SPHERICAL[m] / np.linalg.norm(SPHERICAL[k])
                                 / np.linalg.norm(SPHERICAL[m]))) for k, m in ("ab", "bc", "cd",
                                                                                "da")]
    assert arcs == pytest.approx([20, 70, 50, 60], abs=1e-4)
    assert min(arcs) + max(arcs) < sum(arcs) - min(arcs) - max(arcs) and min(arcs) == arcs[0]
    assert all(spherical_fourbar(t, 1) is not None for t in np.linspace(-pi, pi, 25))


def rssr_dead_point(guess: tuple[float, float]) -> dict:
    """A dead point of the RSSR's rocker, by scipy from the geometry: |B - C| = 3.5 and the
    crank's velocity B'(t) orthogonal to the coupler B - C."""

    def conditions(x):
        """The coupler length and the orthogonality, at (t, psi)."""
        t, psi = x
        B, dB = np.array([np.cos(t), np.sin(t), 0]), np.array([-np.sin(t), np.cos(t), 0])
        C = np.array([2, 3 - 2 * np.sin(psi), 2 * np.cos(psi)])
        return [(B - C) @ (B - C) - 3.5**2, (B - C) @ dB]

    solution = root(conditions, guess)
    assert solution.success
    return {"t": float(solution.x[0]), "psi": float(solution.x[1])}


@pytest.mark.parametrize(("name", "values", "expected"), [
    ("rssr", rssr_dead_point((0.5, 0.3)), ("RI", "IO")),
    ("spherical_fourbar", spherical_dead_point(True), ("RI", "IO")),
    ("spherical_fourbar", spherical_dead_point(False), ("RI", "IO")),
    ("fivebar", fivebar_leg_stretched(), ("RI", "IO")),
    ("fivebar", fivebar_distal_aligned(), ("RO", "II")),
    ("slider_crank", {"t": 0.0, "s": 3.5, "th_rod": 0.0}, ("RI", "IO")),
    ("slider_crank", {"t": pi, "s": 1.5, "th_rod": 0.0}, ("RI", "IO")),
])
def test_known_singular_configurations_are_classified(name, values, expected):
    model = model_of(name)
    assert residual(model, values) < 1e-6  # the spherical example's axis c has 6 digits
    result = classify_at(model, values)
    assert expected in {tuple(c) for c in result.confirmed}


def test_a_section_fixes_an_output_and_numbers_may_say_pi_or_degrees():
    doc = linkage("3rpr")
    doc["output"]["values"] = {"phi": "pi/12"}
    doc["joints"][0]["range"] = [-90, 180]
    doc["joints"][0]["unit"] = "deg"
    mech = load_mechanism(doc)
    by_name = {v.name: v for v in mech.variables}
    assert by_name["phi"].value == pytest.approx(pi / 12)
    assert by_name["a1"].range == pytest.approx((-pi / 2, pi))
    assert by_name["a1"].role == "passive"
    values = rpr3(0.6, 0.5, pi / 12)
    values["a1"] = values.pop("th_cyl1")  # a joint with a range has its own variable
    assert residual(compile_mechanism(mech), values) < 1e-9


def error(doc: dict) -> MechanismError:
    """The MechanismError of loading a document."""
    with pytest.raises(MechanismError) as raised:
        load_mechanism(doc)
    return raised.value


def edited(name: str, edit) -> dict:
    """An example linkage changed by ``edit(doc)``."""
    doc = copy.deepcopy(linkage(name))
    edit(doc)
    return doc


@pytest.mark.parametrize(("name", "edit", "field", "words"), [
    ("fourbar", lambda d: d["joints"][1].update(bodies=["crank", "copuler"]),
     "joints[1].bodies[1]", "unknown body 'copuler'"),
    ("fourbar", lambda d: d["bodies"].append({"name": "loose"}), "bodies[4]",
     "not connected to the ground"),
    ("slider_crank", lambda d: d["joints"][3].update(axis=[0, 0]), "joints[3].axis",
     "zero length"),
    ("fourbar", lambda d: d["bodies"][2]["points"].update(C=[12, 0]), "joints",
     "no configuration found"),
    ("fourbar", lambda d: d["joints"][1].update(actuated=True), "joints",
     "Grübler–Kutzbach mobility 3*(4 - 1) - 2*4 = 1, but 2 joint(s) are actuated (A, B)"),
    ("fivebar", lambda d: d["output"].update(coordinates=["x"]), "output",
     "1 output coordinate(s) for 2 actuated joint(s)"),
    ("fourbar", lambda d: d["joints"][2].update(at=["C", "Q"]), "joints[2].at[1]",
     "body 'rocker' has no point 'Q'"),
    ("fourbar", lambda d: d.pop("output"), "output", "Field required"),
    ("fourbar", lambda d: [j.update(range=[-3, 3]) for j in d["joints"][1:3]], "joints[3]",
     "every revolute joint of the loop"),
    ("fourbar", lambda d: d.update(format="linkages"), "format", "unknown format"),
    ("slider_crank", lambda d: d["joints"][3].pop("range"), "joints[3].range",
     "needs a range"),
    ("fourbar", lambda d: d["joints"][0].update(range=[-200, 200], unit="deg"),
     "joints[0].range", "at most one turn"),
    ("fourbar", lambda d: d["joints"][0].update(value=200, unit="deg"), "joints[0].value",
     "inside [-pi, pi]"),
    ("slider_crank", lambda d: d["joints"][3].update(range=[0, 1e10]), "joints[3].range",
     "|bound| is at most 1e+06"),
    ("slider_crank", lambda d: d["joints"][3].update(range=[0, math.inf]), "joints[3].range[1]",
     "must be finite"),
    ("slider_crank", lambda d: d["joints"][3].pop("range") and d["joints"][3].update(value=2e6),
     "joints[3].value", "|value| is at most 1e+06"),
    ("fourbar", lambda d: d["joints"][0].update(value=math.nan), "joints[0].value",
     "must be finite"),
    ("fivebar", lambda d: d["output"].update(values={"x": 2e6}), "output.values.x",
     "|value| is at most 1e+06"),
    ("fivebar", lambda d: d["output"].update(ranges={"y": [0, 1e7]}), "output.ranges.y",
     "|bound| is at most 1e+06"),
    ("fourbar", lambda d: d["joints"][0].update(actuated="yes"), "joints[0].actuated",
     "valid boolean"),
    ("fourbar", lambda d: d["joints"][0].update(actuated=1), "joints[0].actuated",
     "valid boolean"),
])
def test_user_errors_name_the_field(name, edit, field, words):
    err = error(edited(name, edit))
    assert err.field == field and words in err.message


@pytest.mark.parametrize(("name", "edit", "field", "words"), [
    ("rssr", lambda d: d["joints"][1].update(actuated=True), "joints[1].type",
     "a spherical joint has no axis, range, value or actuator"),
    ("rssr", lambda d: d["bodies"][1]["points"].update(B=[1, 0]), "bodies[1].points.B",
     "give 3 coordinates"),
    ("rssr", lambda d: d["joints"][0].pop("axis"), "joints[0].axis",
     "a revolute joint has an axis in 3d"),
    ("spherical_fourbar", lambda d: d["joints"][3].update(type="P", range=[0, 1]),
     "joints[3].type",
     "a sphere linkage has joints R"),
    ("3rps_section", lambda d: d["output"].update(coordinates=["z", "yaw"]), "output",
     "2 output coordinate(s) for 3 actuated joint(s)"),
    ("rusr", lambda d: d["joints"][1].update(range=[0, 1]), "joints[1].type",
     "a universal joint has no range, value or actuator"),
    ("rusr", lambda d: d["joints"][1].pop("axis2"), "joints[1].axis2",
     "a universal joint, and only it, has a second axis"),
    ("spherical_fourbar", lambda d: d["joints"][0].update(at=[[0, 0, 1], [0, 0, 1]]),
     "joints[0].at", "on a sphere a joint has no points"),
    ("rusr", lambda d: d["output"].update(joints=["B"]), "output.joints[0]",
     "joint 'B' has no single variable"),
    ("rsrc", lambda d: d["joints"][3].pop("range"), "joints[3].range",
     "a C joint needs a range"),
    ("3rps_section", lambda d: d["joints"][0].update(actuated=True), "joints",
     "Grübler–Kutzbach mobility 6*(8 - 1) - 39 = 3, but 4 joint(s) are actuated (a1, r1, r2"),
    ("rssr", lambda d: d["bodies"][2]["points"].update(C=[20, 0, 0]), "joints",
     "no configuration found"),
    ("rsrc", lambda d: d["joints"][3].update(range=[0, 1e7]), "joints[3].range",
     "|bound| is at most 1e+06"),
    ("3rps_section", lambda d: d["output"]["values"].update(z=3e6), "output.values.z",
     "|value| is at most 1e+06"),
])
def test_spatial_user_errors_name_the_field(name, edit, field, words):
    err = error(edited(name, edit))
    assert err.field == field and words in err.message


def set_at(path: tuple, value: object):
    """An edit setting the item at ``path`` (keys and indices) of a document to ``value``."""
    def edit(doc: dict) -> None:
        """Walk to the item's parent and set it."""
        for key in path[:-1]:
            doc = doc[key]
        doc[path[-1]] = value
    return edit


@pytest.mark.parametrize(("name", "path", "value", "field"), [
    ("slider_crank", ("bodies", 1, "points", "B", 0), math.nan, "bodies[1].points.B[0]"),
    ("slider_crank", ("bodies", 1, "points", "B", 1), math.inf, "bodies[1].points.B[1]"),
    ("slider_crank", ("joints", 0, "at", 1, 0), math.nan, "joints[0].at[1][0]"),
    ("slider_crank", ("joints", 0, "at", 1, 1), -math.inf, "joints[0].at[1][1]"),
    ("slider_crank", ("joints", 3, "axis", 0), math.nan, "joints[3].axis[0]"),
    ("slider_crank", ("bodies", 2, "points", "C", 0), 10**400, "bodies[2].points.C[0]"),
    ("rssr", ("bodies", 1, "points", "B", 2), math.nan, "bodies[1].points.B[2]"),
    ("fivebar", ("output", "point"), [2, math.inf], "output.point[1]"),
])
def test_a_non_finite_number_is_refused_at_its_field(name, path, value, field):
    err = error(edited(name, set_at(path, value)))
    assert (err.field, err.message) == (field, "the number must be finite (not NaN, ±Infinity "
                                               "or beyond ±1.8e308)")


def test_build_refuses_a_nan_coordinate(tmp_path, capsys):
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(edited("slider_crank", set_at(("bodies", 1, "points", "B"),
                                                             [math.nan, 0]))))
    assert main(["build", str(path), "-o", str(tmp_path / "m.json")]) == 2
    assert capsys.readouterr().err.startswith("singmap: error: bodies[1].points.B[0]: the "
                                              "number must be finite")
    assert not (tmp_path / "m.json").exists()


def test_a_spatial_loop_of_revolute_joints_is_refused():
    """A 7R loop (mobility 1): no S joint or S-S link closes it, and the orientation
    equations of a revolute closure are not derived."""
    bodies = [{"name": "ground"}] + [{"name": f"l{k}"} for k in range(6)]
    names = [b["name"] for b in bodies]
    joints = [{"name": f"j{k}", "type": "R", "bodies": [names[k], names[(k + 1) % 7]],
               "at": [[0, 0, 0], [k, 0, 0]], "axis": [1, k, 2]} for k in range(7)]
    joints[0]["actuated"] = True
    doc = {"format": "linkage", "space": "3d", "bodies": bodies, "joints": joints,
           "output": {"joints": ["j3"]}}
    err = error(doc)
    assert err.field == "joints[6]" and "has no spherical joint or binary link" in err.message
    assert "j0, j6" in err.message or "j6" in err.message


def test_a_dependent_loop_is_a_mobility_mismatch():
    """The four-bar with a second coupler beside the first (Grübler 0, but it moves) and an
    actuated pendulum: the counts agree (mobility 1, one actuator), the Jacobian's rank does
    not, at every configuration."""
    doc = linkage("fourbar")
    doc["bodies"][0]["points"]["H"] = [6, 0]
    doc["bodies"] += [{"name": "twin", "points": {"C": [4, 0]}}, {"name": "pendulum"}]
    doc["joints"][0]["actuated"] = False
    doc["joints"] += [
        {"name": "B2", "type": "R", "bodies": ["crank", "twin"], "at": ["B", [0, 0]]},
        {"name": "C2", "type": "R", "bodies": ["twin", "rocker"], "at": ["C", "C"]},
        {"name": "H", "type": "R", "bodies": ["ground", "pendulum"], "at": ["H", [0, 0]],
         "actuated": True},
    ]
    doc["output"] = {"joints": ["A"]}
    err = error(doc)
    assert err.field == "joints"
    assert "rank 3 < 4" in err.message and "2 degrees of freedom" in err.message
    assert "C2" in err.message


def test_build_writes_the_derived_equations(tmp_path, capsys):
    out = tmp_path / "mechanism.json"
    assert main(["build", str(LINKAGES / "slider_crank.json"), "-o", str(out)]) == 0
    written = json.loads(out.read_text())
    assert "format" not in written
    assert {v["name"]: v["role"] for v in written["variables"]} == {
        "t": "input", "s": "output", "th_rod": "passive"}
    model = compile_mechanism(load_mechanism(out))
    assert residual(model, slider_crank(0.7)) < 1e-12
    assert "wrote" in capsys.readouterr().err


def test_build_reports_a_bad_linkage_as_a_user_error(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(edited("slider_crank", lambda d: d["joints"][3].update(
        axis=[0, 0]))))
    assert main(["build", str(path), "-o", str(tmp_path / "m.json")]) == 2
    assert capsys.readouterr().err.strip() == (
        "singmap: error: joints[3].axis: the axis has zero length")


def test_the_spherical_four_bar_inverse_singularities_are_its_two_dead_points():
    """End to end through the pipeline: the inverse-singularity boxes (sigma 0.2) cover the
    four dead points (two rocker extremes in each assembly mode), and every box lies next to
    one of them."""
    model = model_of("spherical_fourbar")
    records, _ = pipeline.solve(model, "inverse", 0.2, processes=1)
    points = [model.q_of(np.array([p["A"], p["D"]]))
              for p in (spherical_dead_point(s, b) for s in (True, False) for b in (0, 1))]

    def inside(q, record, pad=0.0):
        """Whether coordinates q lie in the record's cos/sin box (padded)."""
        return all(lo - pad <= q[k] <= hi + pad
                   for k, (lo, hi) in enumerate(record["cs"].values()))

    assert all(any(inside(q, r) for r in records) for q in points)
    assert all(any(inside(q, r, pad=0.3) for q in points) for r in records)


def reversed_joint(name: str, joint: str, **changes) -> dict:
    """An example linkage with one joint's bodies (and points) swapped, fields changed."""
    doc = linkage(name)
    spec = next(j for j in doc["joints"] if j["name"] == joint)
    spec["bodies"] = spec["bodies"][::-1]
    if "at" in spec:
        spec["at"] = spec["at"][::-1]
    spec.update(changes)
    return doc


@pytest.mark.parametrize(("name", "doc", "fk", "ranges", "mapping"), [
    ("rssr", reversed_joint("rssr", "psi"), rssr, [(-pi, pi), SIDES],
     lambda v: {**v, "psi": -v["psi"]}),
    ("rsrc", reversed_joint("rsrc", "s", range=[-5, 2]), rsrc, [(-pi, pi), SIDES, SIDES],
     lambda v: {**v, "s_t": -v["s_t"], "s_d": -v["s_d"]}),
    ("rusr", reversed_joint("rusr", "B", axis=[0, 1, 0], axis2=[0, 0, 1]), rusr,
     [(-pi, pi), SIDES], lambda v: {**v, "B_1": -v["B_2"], "B_2": -v["B_1"]}),
    ("slider_crank", reversed_joint("slider_crank", "s", range=[-4, 0]), slider_crank,
     [(-pi, pi)], lambda v: {**v, "s": -v["s"]}),
    ("fourbar", reversed_joint("fourbar", "D"), fourbar, [(-pi, pi), SIDES],
     lambda v: {**v, "D": -v["D"]}),
])
def test_a_joint_given_the_other_way_round_negates_its_variables(name, doc, fk, ranges,
                                                                 mapping):
    """Swapping a joint's bodies (the axis now in the other body's frame) turns and slides the
    other way: the same configurations with the joint's variables negated (U: also swapped)."""
    model = compile_mechanism(load_mechanism(doc))
    for values in configurations(fk, 6, *ranges):
        assert residual(model, mapping(values)) < 1e-9


def test_solve_takes_a_linkage_file(tmp_path):
    out = tmp_path / "boxes.json"
    assert main(["solve", str(LINKAGES / "rssr.json"), "--system", "inverse", "--sigma", "0.2",
                 "-o", str(out), "--processes", "1"]) == 0
    document = json.loads(out.read_text())
    assert document["mechanism"]["name"] == "rssr" and document["boxes"]
    assert {"t", "psi"} == set(document["boxes"][0]["intervals"])


def test_the_four_bar_gives_the_hand_written_singular_boxes_box_for_box():
    names = {"t1": "A", "t2": "th_coupler", "t3": "D"}
    boxes = []
    for path, order in ((EXAMPLES / "fourbar.json", list(names)),
                        (LINKAGES / "fourbar.json", list(names.values()))):
        records, _ = pipeline.solve(compile_mechanism(load_mechanism(path)), "singular", 0.1,
                                    processes=1)
        boxes.append(sorted(tuple(np.round(np.ravel([r["intervals"][n] for n in order]), 6))
                            for r in records))
    assert boxes[0] == boxes[1] and len(boxes[0]) == 4


def rocker_dead_angles() -> list[float]:
    """The four-bar rocker's angles at its dead points: C at 3 from D = (4, 0) and at 2 + 4
    (stretched) or 4 - 2 (folded) from A, on either side of the x axis."""
    angles = []
    for reach in (6.0, 2.0):
        x = (reach**2 - 9 + 16) / 8
        for side in (-1, 1):
            angles.append(float(np.arctan2(side * np.sqrt(reach**2 - x**2), x - 4)))
    return angles


@pytest.mark.parametrize("limit", [[2.5, 3.8], [-3.8, -2.5], [143, 218]])
def test_a_joint_limit_may_cross_pi(limit):
    """A rocker limit across pi, in the equation format and (in degrees) in the linkage
    format: the inverse singularities are exactly the dead points inside it (two of the
    four: the folded ones, near ±2.64)."""
    if limit[0] > 100:
        doc = linkage("fourbar")
        doc["joints"][3].update(range=limit, unit="deg")
        bounds, rocker = np.radians(limit), "D"
    else:
        doc = json.loads((EXAMPLES / "fourbar.json").read_text())
        doc["variables"][2]["range"] = limit
        bounds, rocker = np.array(limit), "t3"
    model = compile_mechanism(load_mechanism(doc))
    assert [limit.name for limit in model.limits] == [rocker]
    inside = [t for t in rocker_dead_angles()
              if bounds[0] + (t - bounds[0]) % (2 * pi) <= bounds[1]]
    assert len(inside) == 2
    outside = [t for t in rocker_dead_angles() if t not in inside]
    records, _ = pipeline.solve(model, "inverse", 0.1, processes=1)
    ranges = [record["intervals"][rocker] for record in records]

    def holds(interval: list[float], t: float) -> bool:
        """Whether the rocker's interval of a box holds the angle t (modulo 2 pi)."""
        return any(interval[0] - 1e-9 <= t + k * 2 * pi <= interval[1] + 1e-9 for k in (-1, 0, 1))

    # Every dead point inside is in a box and every box is at one: a neighbour of a point's
    # box that the contractors cannot empty at sigma may be there too; the outside ones not.
    assert all(any(holds(r, t) for r in ranges) for t in inside)
    assert all(any(holds(r, t) for t in inside) for r in ranges)
    assert not any(holds(r, t) for r in ranges for t in outside)
