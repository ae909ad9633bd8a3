"""The planar manipulator's configuration space: configurations found by solving
the loop equations at random inputs all lie in solution boxes."""

import json
from pathlib import Path

import numpy as np

from jobs.pipeline import solve
from solver.io import boxes_containing
from solver.model import Model, compile_mechanism, load_mechanism

EXAMPLE = Path(__file__).parent.parent / "examples" / "planar_2dof.json"
TOL = 1e-7
INPUT_WINDOW = {"tA": [0.4, 1.0], "tE": [2.4, 3.0]}


def configurations(model: Model, count: int, seed: int = 0) -> np.ndarray:
    """q of ``count`` assembled configurations: Newton on the loop equations from random
    starts (inputs held at their random values), keeping the converged ones in range."""
    rng = np.random.default_rng(seed)
    variables = model.mechanism.variables
    bounds = np.array([v.bounds for v in variables])
    moving = [k for k, v in enumerate(variables) if v.role != "input"]
    columns = [model.columns.index(variables[k].name) for k in moving]
    u = rng.uniform(bounds[:, 0], bounds[:, 1], size=(40 * count, len(variables)))
    for _ in range(60):
        q = model.q_of(u)
        F = model.phi_at(q)[:, : model.N]
        J = model.L_at(q)[:, :, columns]
        JT = J.transpose(0, 2, 1)
        step = np.linalg.solve(JT @ J + 1e-12 * np.eye(len(moving)), JT @ F[..., None])
        u[:, moving] -= step[..., 0]
    q = model.q_of(u)
    converged = np.max(np.abs(model.phi_at(q)), axis=1) < 1e-12
    in_range = np.all((bounds[:, 0] <= u) | (bounds[:, 0] == -np.pi), axis=1)
    in_range &= np.all((u <= bounds[:, 1]) | (bounds[:, 1] == np.pi), axis=1)
    found = q[converged & in_range]
    assert len(found) >= count, f"only {len(found)} configurations found"
    return found[:count]


def windowed_mechanism(window: dict[str, list[float]]) -> dict:
    """The planar manipulator's JSON with its inputs restricted to ``window`` (joint limits)."""
    mechanism = json.loads(EXAMPLE.read_text())
    for variable in mechanism["variables"]:
        if variable["name"] in window:
            variable["range"] = window[variable["name"]]
    return mechanism


def windowed(window: dict[str, list[float]]) -> Model:
    """The planar manipulator with its inputs restricted to ``window``, compiled."""
    return compile_mechanism(load_mechanism(windowed_mechanism(window)))


def assert_covered(model: Model, sigma: float, points: np.ndarray) -> None:
    """Every point lies in a solution box of the configuration space at ``sigma``."""
    records, stats = solve(model, "config", sigma)
    assert stats["complete"]
    found = boxes_containing(model, records, points, tol=TOL)
    assert (found >= 0).all(), f"{np.sum(found < 0)} of {len(points)} configurations missed"


def test_configurations_at_inputs_in_a_window_lie_in_boxes():
    model = windowed(INPUT_WINDOW)
    assert_covered(model, 0.2, configurations(model, 500))


def test_configuration_space_covers_random_configurations():
    """The whole configuration space (no joint limits) at sigma 0.2: a few minutes on 2 cores."""
    model = compile_mechanism(load_mechanism(EXAMPLE))
    assert_covered(model, 0.2, configurations(model, 500))
