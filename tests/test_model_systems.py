"""build_system: solutions of the model are solutions of the expanded form, inside its bounds."""

import json
from pathlib import Path

import numpy as np
import pytest
from test_model_compile import example, solve_config

from solver import tests_spec
from solver.model import (
    CONFIG,
    FORWARD,
    INVERSE,
    Kernel,
    MechanismError,
    Orthogonal,
    SystemSpec,
    build_system,
    compile_mechanism,
    lift,
    load_mechanism,
)
from solver.model.systems import symmetry_direction

T3 = SystemSpec("T3", (Kernel("xi_O", "L_O", "right"), Kernel("xi_p", "L_P", "right")),
                (Orthogonal("xi_O", "xi_p"),))
T5 = SystemSpec("T5", (Kernel("xi_I", "L_I", "left"), Kernel("xi_L", "L", "left")),
                (Orthogonal("xi_I", "xi_L"),))


def assert_solution(system, y, tol=1e-9):
    """x = lift(y) solves the expanded system and lies in its bounds."""
    x = lift(system, y)
    assert np.abs(system.residual(x)).max() < tol
    assert np.all(x >= system.lo) and np.all(x <= system.hi)


def unit_null_vector(M, side):
    """A unit vector of the left (or right) null space of M, with d . xi >= 0."""
    U, _, Vt = np.linalg.svd(M)
    xi = U[:, -1] if side == "left" else Vt[-1]
    return xi if symmetry_direction(len(xi)) @ xi >= 0 else -xi


@pytest.mark.parametrize("spec, block", [(FORWARD, "L_I"), (INVERSE, "L_O")])
def test_singular_configuration_solves_the_system(spec, block):
    model = example("planar_2dof")

    def det(u):
        """det of the block at user values u."""
        return np.linalg.det(model.submatrix(block, model.L_at(model.q_of(u))))

    u = solve_config(model, 0, extra=det)
    q = model.q_of(u)
    M = model.submatrix(block, model.L_at(q))
    assert np.linalg.svd(M, compute_uv=False)[-1] < 1e-9
    system = build_system(model, spec)
    xi = unit_null_vector(M, spec.kernels[0].side)
    assert_solution(system, np.concatenate([q, xi]))
    assert system.source == spec.name
    assert system.names[system.n_q:system.n_y] == tuple(f"xi[{k}]" for k in range(6))
    np.testing.assert_array_equal(system.xi_index["xi"], np.arange(14, 20))
    # The half-space keeps xi and cuts -xi off (its slack would be negative).
    x = lift(system, np.concatenate([q, -xi]))
    assert np.any(x < system.lo - 1e-12)
    unbroken = build_system(model, SystemSpec(spec.name, spec.kernels, break_symmetry=False))
    assert_solution(unbroken, np.concatenate([q, -xi]))


def test_configuration_system_and_fourbar_modes():
    d = json.load(open("examples/fourbar.json"))
    d["variables"][0]["value"] = 0.7
    model = compile_mechanism(load_mechanism(d))
    system = build_system(model, CONFIG)
    assert system.n_y == system.n_q == 6 and system.xi_index == {}
    for seed in range(4):
        assert_solution(system, model.q_of(solve_config(model, seed)))


def test_joint_limit_slack_in_the_system():
    d = json.load(open("examples/fourbar.json"))
    d["variables"][2]["range"] = [0.0, 3.0]
    model = compile_mechanism(load_mechanism(d))
    system = build_system(model, FORWARD)
    k = system.names.index("slack(t3)")
    assert k >= system.n_y and system.lo[k] == 0.0
    for seed in range(5):
        u = solve_config(model, seed)
        y = np.concatenate([model.q_of(u), unit_null_vector(np.eye(2), "left")])
        x = lift(system, y)
        assert 0.0 <= x[k] <= system.hi[k]


def expected_rows(model, spec, q, xis):
    """The linear rows of ``spec`` at (q, xi) computed directly with numpy."""
    L = model.L_at(q)
    rows = [model.phi_at(q)]
    for kernel in spec.kernels:
        M = model.submatrix(kernel.matrix, L)
        rows += [M.T @ xis[kernel.name] if kernel.side == "left" else M @ xis[kernel.name],
                 [xis[kernel.name] @ xis[kernel.name] - 1]]
    return rows


@pytest.mark.parametrize("name", ["planar_2dof", "fourbar"])
def test_combined_specs_match_direct_evaluation(name):
    model = example(name)
    rng = np.random.default_rng(9)
    n, N = model.n, model.N
    for spec in (T3, T5):
        system = build_system(model, spec)
        m = system.A.shape[0]
        for _ in range(5):
            q = rng.uniform(model.q_lo, model.q_hi)
            xis = {k: rng.uniform(-1, 1, len(idx)) for k, idx in system.xi_index.items()}
            y = np.concatenate([q, *xis.values()])
            rows = expected_rows(model, spec, q, xis)
            if spec is T3:
                rows.append([xis["xi_O"][n:] @ xis["xi_p"]])
            else:
                rows.append([xis["xi_I"] @ xis["xi_L"]])
            expected = np.concatenate([*rows, np.zeros(2)])
            r = system.residual(lift(system, y))
            np.testing.assert_allclose(r[:m], expected, atol=1e-12)
            assert np.abs(r[m:]).max() == 0.0
        assert [len(system.xi_index[k.name]) for k in spec.kernels] == (
            [N, N - n] if spec is T3 else [N, N])


HIGH_DEGREE = {
    "variables": [
        {"name": "x", "kind": "real", "range": [-1.5, 2]},
        {"name": "y", "kind": "real", "range": [-1, 1]},
        {"name": "z", "kind": "real", "range": [0.5, 3]},
        {"name": "t", "kind": "angle", "range": [-1, 2.5]},
    ],
    "equations": ["x**4 + x*y*z = 1", "x*y*z*y + cos(3*t) - z", "y**6 - x*z**2 + sin(t)"],
}


def test_quadratization_is_exact_and_bounds_are_valid():
    model = compile_mechanism(load_mechanism(HIGH_DEGREE))
    system = build_system(model, CONFIG)
    rng = np.random.default_rng(1)
    lo, hi = np.array([v.bounds for v in model.mechanism.variables]).T
    for _ in range(300):
        q = model.q_of(rng.uniform(lo, hi))
        x = lift(system, q)
        assert np.all(x >= system.lo) and np.all(x <= system.hi)
        r = system.residual(x)
        m = system.A.shape[0]
        phi = model.phi_at(q)
        np.testing.assert_allclose(r[: len(phi)], phi, atol=1e-12)
        assert np.abs(r[m:]).max() == 0.0
    assert not np.any(np.all(system.A == 0.0, axis=1) & (system.b == 0.0))
    squares = {system.names[k] for k, _ in system.squares}
    assert "x^2" in squares and len(system.names) - system.n_y <= 25


def test_identically_zero_rows_are_dropped():
    d = json.load(open("examples/fourbar.json"))
    d["velocity"] = {"columns": ["t1", "t2", "t3"],
                     "rows": [["-2*sin(t1)", "0", "3*sin(t3)"], ["2*cos(t1)", "0", "-3*cos(t3)"]]}
    model = compile_mechanism(load_mechanism(d))
    full = build_system(model, SystemSpec("lp", (Kernel("xi", "L", "left"),)))
    passive = build_system(model, SystemSpec("lp", (Kernel("xi", "L_P", "left"),)))
    assert passive.A.shape[0] == full.A.shape[0] - 2
    assert not np.any(np.all(passive.A == 0.0, axis=1) & (passive.b == 0.0))


def test_specs_are_checked():
    with pytest.raises(MechanismError, match="needs roles") as info:
        build_system(example("viviani"), FORWARD)
    assert info.value.field == "variables"
    model = example("fourbar")
    mixed = SystemSpec("bad", (Kernel("a", "L_I", "left"), Kernel("b", "L_O", "right")),
                       (Orthogonal("a", "b"),))
    with pytest.raises(ValueError, match="common space"):
        build_system(model, mixed)
    twice = SystemSpec("bad", (Kernel("a", "L_I", "left"), Kernel("a", "L_O", "left")))
    with pytest.raises(ValueError, match="distinct"):
        build_system(model, twice)


def test_symmetry_direction_is_fixed_and_unit():
    for k in (1, 2, 6):
        d = symmetry_direction(k)
        assert np.linalg.norm(d) == pytest.approx(1.0)
        np.testing.assert_array_equal(d, symmetry_direction(k))


def test_empty_kernel_vector_gives_an_infeasible_row():
    mech = {"variables": [{"name": "x", "kind": "real", "range": [-2, 2], "role": "output"},
                          {"name": "t", "kind": "angle", "role": "input"}],
            "equations": ["x = cos(t)"]}
    model = compile_mechanism(load_mechanism(mech))
    assert model.cols_P.size == 0
    system = build_system(model, SystemSpec("T1", (Kernel("xi_p", "L_P", "right"),)))
    assert len(system.xi_index["xi_p"]) == 0
    empty = np.all(system.A == 0.0, axis=1)
    assert np.any(empty & (system.b != 0.0))


def canonical(system) -> tuple:
    """A system by the names of its variables, so two column orders compare equal."""
    n = system.names
    rows = sorted(repr((sorted((n[c], float(r[c])) for c in np.flatnonzero(r)), float(b)))
                  for r, b in zip(system.A, system.b, strict=True))
    bounds = zip(system.lo.tolist(), system.hi.tolist(), strict=True)
    return (dict(zip(n, bounds, strict=True)), rows,
            sorted((n[k], n[i]) for k, i in system.squares),
            sorted((n[k], n[i], n[j]) for k, i, j in system.products), n[: system.n_q])


KERNEL_EXAMPLES = [str(p) for p in sorted(Path("examples").glob("**/*.json"))
                   if compile_mechanism(load_mechanism(str(p))).has_roles]


@pytest.mark.parametrize("path", KERNEL_EXAMPLES)
def test_model_part_of_every_kernel_system_is_the_configuration_system(path):
    """The part of a kernel system in the model coordinates alone (its split LP shrinks run
    on it) is Phi = 0 as build_system makes it on its own, for every example and every
    system of the solve and the classification, and its columns are the same variables."""
    model = compile_mechanism(load_mechanism(path))
    expected = canonical(build_system(model, CONFIG))
    tests = [tests_spec.spec(t) for t in tests_spec.default_schedule()]
    for system_spec in (FORWARD, INVERSE, *tests):
        system = build_system(model, system_spec)
        part, columns = system.model_part
        assert canonical(part) == expected, system_spec.name
        assert tuple(system.names[c] for c in columns) == part.names


def test_max_residual_is_the_largest_residual():
    """The compiled check Newton's results are held to: the largest |residual| at random
    points of every system of the example, and infinite at a point with a NaN."""
    model = example("planar_2dof")
    rng = np.random.default_rng(2)
    for spec in (CONFIG, FORWARD, INVERSE, tests_spec.spec("T8")):
        system = build_system(model, spec)
        for _ in range(20):
            x = system.lo + rng.random(system.n_x) * (system.hi - system.lo)
            assert system.max_residual(x) == pytest.approx(np.max(np.abs(system.residual(x))),
                                                           rel=1e-12, abs=1e-12)
        x[-1] = np.nan
        assert system.max_residual(x) == np.inf
