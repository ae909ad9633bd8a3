"""Variable-length legs (S-P-S, U-P-S, R-P-S) in the linkage format: the derived equations at
configurations computed here from the geometry, the Gough–Stewart example's forward cover
against the roots of its Pluecker determinant, the classes of a reduced leg against the same
mechanism written joint by joint, and the user errors."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hexapod_support import base_and_platform, forward_singular_points, in_cover, legs, pluecker_det
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from solver.model import MechanismError, build_system, compile_mechanism, load_mechanism
from solver.model.linkage.schema import Linkage
from solver.model.linkage.space import SpatialDerivation
from solver.model.mechanism import Mechanism
from solver.paver import solve_paver
from solver.run import SPECS
from solver.witness import witness

LINKAGES = Path(__file__).parent.parent / "examples" / "linkages"
RNG_SEED = 11
# The Gough–Stewart example has the geometry of tests/data's platform (hexapod_support).


def gough_stewart_doc() -> dict:
    """The Gough–Stewart example (a fresh copy to modify)."""
    return json.loads((LINKAGES / "gough_stewart.json").read_text())


def model_of(doc: dict):
    """The compiled model of a linkage document."""
    return compile_mechanism(load_mechanism(copy.deepcopy(doc)))


def user_values(model, values: dict[str, float]) -> np.ndarray:
    """User values in declaration order (fixed variables at their value)."""
    return np.array([values[v.name] if v.value is None else v.value
                     for v in model.mechanism.variables])


def residual(model, values: dict[str, float]) -> float:
    """The largest equation residual at user values given by name."""
    return float(np.abs(model.phi_at(model.q_of(user_values(model, values)))[: model.N]).max())


def roles(model) -> dict[str, set[str]]:
    """Variable names by role."""
    out: dict[str, set[str]] = {"input": set(), "output": set(), "passive": set()}
    for v in model.mechanism.variables:
        out[v.role].add(v.name)
    return out


def gs_values(p: np.ndarray) -> dict[str, float]:
    """The example's variables at platform position p: the legs' lengths from the pose."""
    values = dict(zip("xyz", map(float, p), strict=True))
    values |= dict(zip(("roll", "pitch", "yaw"), map(float, base_and_platform()[2]),
                       strict=True))
    for i, u in enumerate(legs(p)):
        values[f"L{i + 1}"] = float(np.linalg.norm(u))
    return values


# (a) the derived equations at configurations computed from the geometry

def test_the_gough_stewart_legs_are_one_distance_equation_each():
    model = model_of(gough_stewart_doc())
    assert roles(model)["input"] == {f"L{i}" for i in range(1, 7)}
    assert roles(model)["output"] == {"x", "y", "z", "roll", "pitch", "yaw"}
    assert not roles(model)["passive"] and model.N == 6
    rng = np.random.default_rng(RNG_SEED)
    for p in rng.uniform([0, -1, 0.1], [1, 0, 0.6], (20, 3)):
        assert residual(model, gs_values(p)) < 1e-9
    values = gs_values(np.array([0.4, -0.5, 0.3]))
    values["L3"] += 0.05
    assert residual(model, values) > 1e-3


def test_s_p_s_legs_derive_the_same_equations_as_u_p_s_legs():
    doc = gough_stewart_doc()
    for joint in doc["joints"]:
        joint["type"] = "S-P-S"
    ups = load_mechanism(gough_stewart_doc())
    sps = load_mechanism(doc)
    assert [str(e) for e in sps.equations] == [str(e) for e in ups.equations]


def test_a_free_platform_gets_its_whole_pose_and_the_count_holds():
    """Without the section every pose coordinate is a variable: 6 outputs, 6 legs, 6
    equations (Grübler–Kutzbach 6*(2 - 1) - 0 = 6)."""
    doc = gough_stewart_doc()
    del doc["output"]["values"]
    doc["output"]["ranges"] = {"x": [-0.5, 0.5], "y": [-0.5, 0.5], "z": [0.6, 1.4]}
    model = model_of(doc)
    rng = np.random.default_rng(RNG_SEED)
    for p, angles in zip(rng.uniform([-0.5, -0.5, 0.6], [0.5, 0.5, 1.4], (10, 3)),
                         rng.uniform(-0.3, 0.3, (10, 3)), strict=True):
        values = dict(zip("xyz", map(float, p), strict=True))
        values |= dict(zip(("roll", "pitch", "yaw"), map(float, angles), strict=True))
        for i, u in enumerate(legs(p, angles)):
            values[f"L{i + 1}"] = float(np.linalg.norm(u))
        assert residual(model, values) < 1e-9
    doc["joints"][0]["actuated"] = False
    with pytest.raises(MechanismError) as err:
        load_mechanism(doc)
    assert err.value.field == "joints" and "6*(2 - 1) - 0 = 6" in err.value.message


TOOL = np.array([[0.3, 0, 0], [-0.15, 0.26, 0], [-0.15, -0.26, 0]])
TOOL_GROUND = np.array([[0.75, 0, 1.5], [-0.375, 0.65, 1.25], [-0.375, -0.65, 1.25]])
TOOL_AXES = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 1]])


def platform_and_tool_doc() -> dict:
    """The free Gough–Stewart platform carrying a tool on a ball joint at C = (0, 0, 0.3) (its
    frame); three passive R-P-S legs from G_j on the ground to the tool's points T_j hold the
    tool, the first turning about y (it keeps the tool's yaw), the others about z (they keep
    T_2 and T_3 at height 1.25): Grübler–Kutzbach 6*(3 - 1) - 3 - 3 = 6."""
    doc = gough_stewart_doc()
    del doc["output"]["values"]
    doc["output"]["ranges"] = {"x": [-0.5, 0.5], "y": [-0.5, 0.5], "z": [0.6, 1.4]}
    doc["bodies"][0]["points"] |= {f"G{j}": TOOL_GROUND[j - 1].tolist() for j in (1, 2, 3)}
    doc["bodies"][1]["points"]["C"] = [0, 0, 0.3]
    doc["bodies"].append({"name": "tool", "points": {f"T{j}": TOOL[j - 1].tolist()
                                                      for j in (1, 2, 3)}})
    doc["joints"].append({"name": "c", "type": "S", "bodies": ["platform", "tool"],
                          "at": ["C", None]})
    doc["joints"] += [{"name": f"m{j}", "type": "R-P-S", "bodies": ["ground", "tool"],
                       "at": [f"G{j}", f"T{j}"], "axis": TOOL_AXES[j - 1].tolist(),
                       "range": [0.05, 3]} for j in (1, 2, 3)]
    return doc


def test_a_body_joined_to_a_free_body_is_placed_from_it():
    model = model_of(platform_and_tool_doc())
    assert roles(model)["passive"] == {"roll_tool", "pitch_tool", "yaw_tool", "m1", "m2", "m3"}
    assert model.N == 12
    rng = np.random.default_rng(RNG_SEED)
    ground = TOOL_GROUND
    for _ in range(6):
        p, angles = rng.uniform([-0.2, -0.2, 0.9], [0.2, 0.2, 1.0]), rng.uniform(-0.1, 0.1, 3)
        centre = p + Rotation.from_euler("xyz", angles).apply([0, 0, 0.3])

        def tool_legs(rpy, centre=centre):
            """The tool's legs, ground point to tool point, at tool angles rpy."""
            return centre + Rotation.from_euler("xyz", rpy).apply(TOOL) - ground

        found = root(lambda rpy, legs=tool_legs: np.einsum("ij,ij->i", legs(rpy), TOOL_AXES),
                     [0, 0, 0], tol=1e-13)
        assert found.success and abs(found.x[1]) < 1
        values = dict(zip("xyz", map(float, p), strict=True))
        values |= dict(zip(("roll", "pitch", "yaw"), map(float, angles), strict=True))
        values |= dict(zip(("roll_tool", "pitch_tool", "yaw_tool"), found.x, strict=True))
        for i, u in enumerate(legs(p, angles)):
            values[f"L{i + 1}"] = float(np.linalg.norm(u))
        for j, u in enumerate(tool_legs(found.x)):
            values[f"m{j + 1}"] = float(np.linalg.norm(u))
        assert residual(model, values) < 1e-9
    values["yaw_tool"] += 0.05
    assert residual(model, values) > 1e-3


RPS_F = np.radians([90, 210, 330])


def rps_doc() -> dict:
    """The 3-RPS of examples/linkages/3rps_section.json with R-P-S legs: ground and platform."""
    full = json.loads((LINKAGES / "3rps_section.json").read_text())
    axes = {j["name"]: j["axis"] for j in full["joints"] if j["type"] == "R"}
    return {
        "format": "linkage", "name": "3rps-legs", "space": "3d",
        "bodies": [full["bodies"][0], full["bodies"][-1]],
        "joints": [{"name": f"r{i}", "type": "R-P-S", "bodies": ["ground", "platform"],
                    "at": [f"B{i}", f"P{i}"], "axis": axes[f"a{i}"], "range": [0.5, 2],
                    "actuated": True} for i in (1, 2, 3)],
        "output": full["output"],
    }


def rps3(roll: float, pitch: float) -> dict | None:
    """Platform roll and pitch at z = 1.2: x, y, yaw from the three leg planes (scipy's root
    finder), then the leg lengths and revolute angles."""
    base = np.stack([np.cos(RPS_F), np.sin(RPS_F), 0 * RPS_F], axis=1)
    axes = np.stack([-np.sin(RPS_F), np.cos(RPS_F), 0 * RPS_F], axis=1)

    def legs(x, y, yaw):
        """The leg vectors from the base joints to the platform's spherical joints."""
        return (np.array([x, y, 1.2]) + Rotation.from_euler("xyz", [roll, pitch, yaw])
                .apply(0.5 * base) - base)

    solution = root(lambda p: np.einsum("ij,ij->i", legs(*p), axes), [0.0, 0.0, 0.0])
    if not solution.success:
        return None
    x, y, yaw = solution.x
    values = {"roll": roll, "pitch": pitch, "yaw": yaw, "x": x, "y": y, "z": 1.2}
    for i, v in enumerate(legs(x, y, yaw)):
        values[f"r{i + 1}"] = float(np.linalg.norm(v))
        values[f"a{i + 1}"] = float(np.arctan2(np.cross([0, 0, 1], v) @ axes[i], v[2]))
    return values


def rps_configurations(count: int) -> list[dict]:
    """3-RPS configurations at random roll and pitch in [-0.4, 0.4]."""
    rng = np.random.default_rng(RNG_SEED)
    found = [rps3(*rng.uniform(-0.4, 0.4, 2)) for _ in range(count)]
    return [v for v in found if v is not None]


def test_r_p_s_legs_are_a_distance_and_a_plane_equation_each():
    model = model_of(rps_doc())
    assert roles(model) == {"input": {"r1", "r2", "r3"}, "output": {"z", "roll", "pitch"},
                            "passive": {"x", "y", "yaw"}}
    assert model.N == 6
    configurations = rps_configurations(8)
    assert len(configurations) == 8
    for values in configurations:
        assert residual(model, values) < 1e-9
    values = dict(configurations[0])
    values["x"] += 0.05
    assert residual(model, values) > 1e-3


# (b) the forward cover of the Gough–Stewart example holds the roots of the Pluecker
# determinant

def test_the_forward_cover_holds_the_forward_singular_points():
    model = model_of(gough_stewart_doc())
    system = build_system(model, SPECS["forward"])
    result = solve_paver(system, model).run(0.3)
    assert result.complete
    xy = [(x, y) for x in np.linspace(0.1, 0.9, 5) for y in np.linspace(-0.9, -0.1, 5)]
    points = forward_singular_points(xy)
    assert len(points) >= 10
    for p in points:
        assert in_cover(model, result.solutions, p), p


# (c) the classes of a reduced leg against the same mechanism written joint by joint

A_POINT = np.array([2.0, 0.5, 1.0])


def crank_and_leg(reduced: bool, actuated: str) -> dict:
    """A crank turning about z (its ball C at radius 1) and a U-P-S leg from the ground point
    A = (2, 0.5, 1) to C; ``actuated`` is the crank's angle ``t`` or the leg's length ``r``,
    the other is the output. ``reduced``: the leg is one entry, else its U, P and S joints
    and its two bodies."""
    bodies = [{"name": "ground", "points": {"A": A_POINT.tolist()}},
              {"name": "crank", "points": {"C": [1, 0, 0]}}]
    crank = {"name": "t", "type": "R", "bodies": ["ground", "crank"], "axis": [0, 0, 1]}
    length = {"name": "r", "range": [0.5, 4]}
    if reduced:
        joints = [crank, {**length, "type": "U-P-S", "bodies": ["ground", "crank"],
                          "at": ["A", "C"]}]
    else:
        bodies += [{"name": "cylinder"}, {"name": "rod"}]
        joints = [crank,
                  {"name": "u", "type": "U", "bodies": ["ground", "cylinder"], "at": ["A", None],
                   "axis": [0, 0, 1], "axis2": [0, 1, 0]},
                  {**length, "type": "P", "bodies": ["cylinder", "rod"], "axis": [1, 0, 0]},
                  {"name": "s", "type": "S", "bodies": ["rod", "crank"], "at": [None, "C"]}]
    for joint in joints:
        if joint["name"] == actuated:
            joint["actuated"] = True
    return {"format": "linkage", "name": "crank-leg", "space": "3d", "bodies": bodies,
            "joints": joints, "output": {"joints": ["r" if actuated == "t" else "t"]}}


def crank_and_leg_values(t: float) -> dict[str, float]:
    """Crank angle t: the leg's length and its universal joint's angles (the cylinder's x
    axis, Rz(u_1) Ry(u_2) e_x, along C - A)."""
    d = np.array([np.cos(t), np.sin(t), 0.0]) - A_POINT
    r = float(np.linalg.norm(d))
    return {"t": t, "r": r, "u_1": float(np.arctan2(d[1], d[0])),
            "u_2": float(np.arcsin(-d[2] / r))}


def class_at(model, values: dict[str, float]) -> tuple[str, ...]:
    """The class of a configuration by the ranks of L (witness), checking it closes."""
    assert residual(model, values) < 1e-9
    cls, _ = witness(model, model.q_of(user_values(model, values)))
    return tuple(cls)


@pytest.mark.parametrize("actuated", ["t", "r"])
def test_a_reduced_leg_keeps_the_classes_of_its_joints(actuated):
    reduced = model_of(crank_and_leg(True, actuated))
    full = model_of(crank_and_leg(False, actuated))
    assert full.N == 3 and reduced.N == 1
    dead = float(np.arctan2(A_POINT[1], A_POINT[0]))  # C - A is perpendicular to C's path
    seen = set()
    for t in (dead, dead - np.pi, -2.0, -0.7, 1.1, 2.5):
        values = crank_and_leg_values(t)
        cls = class_at(reduced, values)
        assert cls == class_at(full, values), t
        seen.add(cls)
    # the dead points are singular (the crank's angle does not move the leg's length there),
    # the other configurations regular: two classes
    assert len(seen) == 2
    singular = class_at(reduced, crank_and_leg_values(dead))
    assert singular == (("RI", "IO") if actuated == "t" else ("RO", "II"))


def gough_stewart_joint_by_joint() -> dict:
    """The Gough–Stewart example with every leg written as a U joint at A_i (about the
    ground's z, then the cylinder's y), a P joint along the cylinder's x and an S joint at B_i,
    with its cylinder and rod as bodies."""
    doc = gough_stewart_doc()
    bodies, joints = doc["bodies"], []
    for i in range(1, 7):
        bodies += [{"name": f"cyl{i}"}, {"name": f"rod{i}"}]
        joints += [{"name": f"u{i}", "type": "U", "bodies": ["ground", f"cyl{i}"],
                    "at": [f"A{i}", None], "axis": [0, 0, 1], "axis2": [0, 1, 0]},
                   {"name": f"L{i}", "type": "P", "bodies": [f"cyl{i}", f"rod{i}"],
                    "axis": [1, 0, 0], "range": [0.1, 2.6], "actuated": True},
                   {"name": f"s{i}", "type": "S", "bodies": [f"rod{i}", "platform"],
                    "at": [None, f"B{i}"]}]
    doc["joints"] = joints
    return doc


def joint_by_joint_values(p: np.ndarray) -> dict[str, float]:
    """The joint-by-joint form's variables at platform position p: the legs' lengths, and the
    U angles that turn each cylinder's x axis, Rz(u_1) Ry(u_2) e_x, along its leg."""
    values = gs_values(p)
    for i, u in enumerate(legs(p)):
        values[f"u{i + 1}_1"] = float(np.arctan2(u[1], u[0]))
        values[f"u{i + 1}_2"] = float(np.arcsin(-u[2] / np.linalg.norm(u)))
    return values


def test_u_p_s_legs_keep_the_classes_of_the_gough_stewart_joints():
    """At roots of the Pluecker determinant and at regular positions, the six reduced legs
    and the 18 joints give one class. (The joint-by-joint form, 24 variables, is compiled from
    its derived equations: the mobility check's random starts do not assemble it.)"""
    link = Linkage.model_validate(gough_stewart_joint_by_joint())
    derivation = SpatialDerivation(link)
    full = compile_mechanism(Mechanism.model_validate(
        {"name": "joint-by-joint", "variables": derivation.variables,
         "equations": derivation.equations}))
    reduced = model_of(gough_stewart_doc())
    assert (full.N, full.n) == (18, 6)
    singular = forward_singular_points([(0.3, -0.6), (0.7, -0.4), (0.5, -0.8)])
    assert len(singular) >= 3
    for p in singular:
        assert class_at(full, joint_by_joint_values(p)) == class_at(reduced, gs_values(p)) == (
            "RO", "II")
    for p in ([0.5, -0.5, 0.45], [0.2, -0.3, 0.3], [0.8, -0.1, 0.55]):
        p = np.array(p)
        assert abs(pluecker_det(p)) > 1e-3
        assert class_at(full, joint_by_joint_values(p)) == class_at(reduced, gs_values(p)) == ()


def test_r_p_s_legs_keep_the_classes_of_the_3_r_p_s_joints():
    reduced = model_of(rps_doc())
    full = compile_mechanism(load_mechanism(LINKAGES / "3rps_section.json"))
    for values in rps_configurations(6):
        assert class_at(reduced, values) == class_at(full, values)


# user errors

@pytest.mark.parametrize(("edit", "field", "words"), [
    (lambda d: d["joints"][2].update(range=[0, 2]), "joints[2].range",
     "a leg's length is positive"),
    (lambda d: d["joints"][2].pop("range"), "joints[2].range",
     "a U-P-S leg needs a range"),
    (lambda d: d["joints"][0].update(axis=[0, 0, 1]), "joints[0].axis",
     "a U-P-S leg has no axis"),
    (lambda d: d["joints"][1].update(type="R-P-S"), "joints[1].axis",
     "an R-P-S leg needs an axis"),
    (lambda d: d["joints"][3].update(unit="deg"), "joints[3].unit",
     "range is a length"),
    (lambda d: d["joints"][4].update(value=-1, range=None), "joints[4].value",
     "a leg's length is positive"),
    (lambda d: d["joints"][5].update(bodies=["ground", "plate"]), "joints[5].bodies[1]",
     "unknown body 'plate'"),
    (lambda d: d.update(space="plane"), "joints[0].type", "a plane linkage has joints R, P"),
    (lambda d: d["joints"][0].update(actuated=False), "joints",
     "Grübler–Kutzbach mobility 6*(2 - 1) - 0 = 6, but 5 joint(s) are actuated"),
    (lambda d: d["output"]["ranges"].update(z=[3, 4]), "joints", "no configuration found"),
])
def test_leg_errors_name_the_field(edit, field, words):
    doc = gough_stewart_doc()
    edit(doc)
    doc["joints"] = [{k: v for k, v in j.items() if v is not None} for j in doc["joints"]]
    if doc["space"] == "plane":
        doc["bodies"] = [{"name": "ground"}, {"name": "platform"}]
        doc["output"] = {"body": "platform"}
    with pytest.raises(MechanismError) as err:
        load_mechanism(doc)
    assert err.value.field == field and words in err.value.message, err.value


def test_legs_that_cannot_reach_one_platform_are_refused():
    doc = gough_stewart_doc()
    del doc["output"]["ranges"]
    doc["bodies"][0]["points"]["A1"] = [10, 0, 0]
    with pytest.raises(MechanismError) as err:
        load_mechanism(doc)
    assert err.value.field == "joints[0]" and "cannot all reach it" in err.value.message
    assert "along x" in err.value.message


def test_a_body_held_only_by_legs_between_free_bodies_is_refused():
    doc = gough_stewart_doc()
    doc["bodies"].append({"name": "tool"})
    doc["joints"] += [{"name": f"M{i}", "type": "R-P-S", "bodies": ["platform", "tool"],
                       "at": [f"B{i}", [0, 0, 0]], "axis": [0, 0, 1], "range": [0.1, 1]}
                      for i in range(1, 7)]
    with pytest.raises(MechanismError) as err:
        load_mechanism(doc)
    assert err.value.field == "bodies[2]" and "has no leg to a body that joints join" in (
        err.value.message)
