"""Compiled models: coordinates, L against finite differences, enclosures, joint limits."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from solver.model import Model, compile_mechanism, load_mechanism


def example(name: str) -> Model:
    """A compiled example."""
    return compile_mechanism(load_mechanism(f"examples/{name}.json"))


def solve_config(model: Model, seed: int, extra=None) -> np.ndarray:
    """User values u on the configuration manifold (plus ``extra(u) = 0``), by least squares;
    fixed variables keep their value."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([v.bounds for v in model.mechanism.variables]).T
    free = lo < hi

    def full(w):
        """User values with the free ones set to w."""
        u = lo.copy()
        u[free] = w
        return u

    def f(w):
        """Loop residuals (and extra) at free values w."""
        u = full(w)
        r = model.phi_at(model.q_of(u))[: model.N]
        return r if extra is None else np.append(r, extra(u))

    for _ in range(50):
        sol = least_squares(f, rng.uniform(lo[free], hi[free]), xtol=1e-15, ftol=1e-15,
                            gtol=1e-15)
        u = full(sol.x)
        if np.abs(f(sol.x)).max() < 1e-11 and np.all(np.abs(u) <= np.maximum(-lo, hi)):
            return u
    raise AssertionError("no configuration found")


def test_planar_shapes_and_column_order():
    model = example("planar_2dof")
    assert (model.N, model.n) == (6, 2)
    assert model.columns == ("x", "y", "tA", "tE", "tB", "tC", "tD", "tG")
    assert model.qnames[:4] == ("x", "y", "cos(tA)", "sin(tA)")
    assert len(model.qnames) == 14
    q = model.q_of(np.zeros(8))
    assert model.L_at(q).shape == (6, 8)
    L = model.L_at(q)
    np.testing.assert_array_equal(model.submatrix("L_I", L), L[:, [0, 1, 4, 5, 6, 7]])
    np.testing.assert_array_equal(model.submatrix("L_O", L), L[:, 2:])
    np.testing.assert_array_equal(model.submatrix("L_P", L), L[:, 4:])
    assert model.submatrix("L", L) is not L and np.array_equal(model.submatrix("L", L), L)


@pytest.mark.parametrize("name", ["planar_2dof", "planar_2dof_printed", "fourbar"])
def test_L_is_the_derivative_of_phi(name):
    model = example(name)
    index = {v.name: i for i, v in enumerate(model.mechanism.variables)}
    for seed in range(3):
        u = solve_config(model, seed)
        L = model.L_at(model.q_of(u))
        h = 1e-6
        for j, col in enumerate(model.columns):
            e = np.zeros(len(u))
            e[index[col]] = h
            fd = (model.phi_at(model.q_of(u + e)) - model.phi_at(model.q_of(u - e))) / (2 * h)
            np.testing.assert_allclose(L[:, j], fd[: model.N], atol=1e-8)


def test_q_of_user_values():
    model = example("fourbar")
    u = np.array([[0.1, 0.2, 0.3], [1.0, -2.0, 3.0]])
    q = model.q_of(u)
    assert q.shape == (2, 6)
    np.testing.assert_array_equal(q[1], [np.cos(1), np.sin(1), np.cos(-2), np.sin(-2),
                                         np.cos(3), np.sin(3)])


def test_L_at_is_vectorised():
    model = example("planar_2dof")
    rng = np.random.default_rng(0)
    qs = np.stack([model.q_of(rng.uniform(-3, 3, 8)) for _ in range(5)])
    batch = model.L_at(qs)
    assert batch.shape == (5, 6, 8)
    for k in range(5):
        np.testing.assert_array_equal(batch[k], model.L_at(qs[k]))


@pytest.mark.parametrize("name", ["planar_2dof", "fourbar"])
def test_L_interval_encloses_L_at(name):
    model = example(name)
    rng = np.random.default_rng(3)
    for _ in range(100):
        a = rng.uniform(model.q_lo, model.q_hi)
        b = rng.uniform(model.q_lo, model.q_hi)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        Llo, Lhi = model.L_interval(lo, hi)
        L = model.L_at(rng.uniform(lo, hi, (100, model.n_q)))
        assert np.all(L >= Llo) and np.all(L <= Lhi)
        corners = model.L_at(np.stack([lo, hi]))
        assert np.all(corners >= Llo) and np.all(corners <= Lhi)


def test_explicit_velocity_is_reordered():
    d = json.load(open("examples/fourbar.json"))
    d["velocity"] = {"columns": ["t1", "t2", "t3"],
                     "rows": [["-2*sin(t1)", "-4*sin(t2)", "3*sin(t3)"],
                              ["2*cos(t1)", "4*cos(t2)", "-3*cos(t3)"]]}
    explicit = compile_mechanism(load_mechanism(d))
    derived = example("fourbar")
    q = derived.q_of(np.array([0.3, -1.2, 2.0]))
    assert explicit.columns == ("t3", "t1", "t2")
    np.testing.assert_allclose(explicit.L_at(q), derived.L_at(q), atol=1e-15)


def test_fourbar_has_two_assembly_modes_at_fixed_crank():
    d = json.load(open("examples/fourbar.json"))
    d["variables"][0]["value"] = 0.7
    model = compile_mechanism(load_mechanism(d))
    modes = {tuple(np.round(solve_config(model, seed)[1:], 6)) for seed in range(12)}
    assert len(modes) == 2
    for t2, t3 in modes:
        q = model.q_of(np.array([0.7, t2, t3]))
        assert np.all(q >= model.q_lo) and np.all(q <= model.q_hi)
        assert np.abs(model.phi_at(q)).max() < 1e-5


def test_joint_limits_bound_cos_sin_and_add_a_chord():
    d = json.load(open("examples/fourbar.json"))
    d["variables"][1]["range"] = [-0.5, 2.0]
    d["variables"][2]["range"] = [2.5, math.pi]
    model = compile_mechanism(load_mechanism(d))
    assert [lim.name for lim in model.limits] == ["t2", "t3"]
    rng = np.random.default_rng(5)
    for lim, (a, b) in zip(model.limits, [(-0.5, 2.0), (2.5, math.pi)], strict=True):
        t = rng.uniform(a, b, 500)
        c, s = np.cos(t), np.sin(t)
        assert np.all(c >= model.q_lo[lim.c]) and np.all(c <= model.q_hi[lim.c])
        assert np.all(s >= model.q_lo[lim.s]) and np.all(s <= model.q_hi[lim.s])
        slack = lim.chord.rhs - (lim.chord.nx * c + lim.chord.ny * s)
        assert np.all(slack >= 0.0) and np.all(slack <= lim.chord.slack_hi)
        out = rng.uniform(b + 1e-6, a + 2 * math.pi - 1e-6, 500)
        slack = lim.chord.rhs - (lim.chord.nx * np.cos(out) + lim.chord.ny * np.sin(out))
        assert np.all(slack < 0.0)
    assert model.q_lo[model.limits[1].c] == -1.0
    assert model.q_hi[model.limits[1].c] == pytest.approx(math.cos(2.5), abs=1e-11)


def test_angle_range_at_pi_is_the_full_circle():
    d = json.load(open("examples/fourbar.json"))
    d["variables"][0]["range"] = [-3.14159265359, 3.14159265359]
    model = compile_mechanism(load_mechanism(d))
    assert model.mechanism.variables[0].bounds == (-math.pi, math.pi)
    assert not model.limits and model.q_lo[0] == -1.0 and model.q_hi[1] == 1.0


def test_unknown_matrix_name():
    with pytest.raises(ValueError, match="unknown matrix"):
        example("fourbar").column_indices("L_X")
