"""The 3-RPR example against the closed form of its singularities.

A planar 3-RPR is forward singular exactly where its three leg lines meet in one point or are
parallel: the lines' homogeneous coordinates are then linearly dependent.  Its inverse
singularities need a leg of length zero, outside the ranges r_i >= 0.2, so its inverse system
has no solution at all.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from test_model_compile import example

from jobs.pipeline import solve
from solver.model import FORWARD, INVERSE, build_system
from solver.paver import solve_paver
from solver.witness import witness

BASE = np.array([[0.0, 0.0], [1.5, 0.0], [0.4, 1.2]])
PLATFORM = np.array([[0.0, 0.0], [0.6, 0.0], [0.25, 0.45]])
SIGMA = 0.1


def legs(x: float, y: float, phi: float) -> np.ndarray:
    """The vectors from each base joint to its platform point at pose ``(x, y, phi)``."""
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    return np.array([x, y]) + PLATFORM @ rot.T - BASE


def concurrency(x: float, y: float, phi: float) -> float:
    """Determinant of the three leg lines' homogeneous coordinates (zero: forward singular)."""
    v = legs(x, y, phi)
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    moment = BASE[:, 0] * v[:, 1] - BASE[:, 1] * v[:, 0]
    return float(np.linalg.det(np.column_stack([v, moment])))


def user_values(x: float, y: float, phi: float) -> np.ndarray:
    """The example's variables (x, y, phi, r1..r3, t1..t3) at a pose, by inverse kinematics."""
    v = legs(x, y, phi)
    return np.concatenate([[x, y, phi], np.linalg.norm(v, axis=1), np.arctan2(v[:, 1], v[:, 0])])


def forward_singular_poses(count: int, seed: int = 5) -> list[np.ndarray]:
    """Poses with concurrent leg lines and leg lengths inside [0.2, 2.5], by a sign change of
    the closed-form determinant along phi at random (x, y)."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < count:
        x, y = rng.uniform(-0.5, 2.0, 2)
        phis = np.linspace(-np.pi, np.pi, 721)
        f = np.array([concurrency(x, y, p) for p in phis])
        for k in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0):
            phi = brentq(lambda p, x=x, y=y: concurrency(x, y, p), phis[k], phis[k + 1],
                         xtol=1e-14)
            u = user_values(x, y, phi)
            if np.all((u[3:6] > 0.25) & (u[3:6] < 2.45)):
                poses.append(u)
                break
    return poses


def test_closed_form_singular_poses_are_singular_by_ranks() -> None:
    """The independent closed form and the model's own L agree: L_I loses rank there."""
    model = example("3rpr")
    for u in forward_singular_poses(4):
        q = model.q_of(u)
        assert np.abs(model.phi_at(q)).max() < 1e-12
        cls, record = witness(model, q)
        assert "II" in cls or "RO" in cls, record
        L_I = model.submatrix("L_I", model.L_at(q))
        assert np.linalg.svd(L_I, compute_uv=False)[-1] < 1e-9


@pytest.mark.parametrize("sigma", [SIGMA, 0.3])
def test_forward_system_covers_every_closed_form_singularity(sigma: float) -> None:
    """The solve's paver (with the Weyl contractor) keeps every closed-form singular pose in a
    solution box, from an off-centre box around it; at sigma 0.3 through full LP shrinks down
    to sigma, single rounds under twice sigma."""
    model = example("3rpr")
    system = build_system(model, FORWARD)
    paver = solve_paver(system, model)
    rng = np.random.default_rng(11)
    for u in forward_singular_poses(3):
        q = model.q_of(u)
        shift = rng.uniform(-0.5, 0.5, system.n_q) * 2 * sigma
        box = system.box_from_q(np.minimum(q - 2 * sigma + shift, q),
                                np.maximum(q + 2 * sigma + shift, q))
        result = paver.run(sigma, boxes=box[None])
        assert result.complete
        sols = result.solutions[:, :, : system.n_q]
        assert np.any(np.all((sols[:, 0] <= q) & (q <= sols[:, 1]), axis=1)), u


def test_regular_pose_box_holds_no_forward_singularity() -> None:
    """Around a pose far from concurrency the forward system is proven empty."""
    model = example("3rpr")
    system = build_system(model, FORWARD)
    u = user_values(0.5, 0.5, -1.0)
    assert abs(concurrency(0.5, 0.5, -1.0)) > 0.5
    q = model.q_of(u)
    result = solve_paver(system, model).run(SIGMA, boxes=system.box_from_q(q - 0.02,
                                                                            q + 0.02)[None])
    assert result.complete and len(result.solutions) == 0


def test_inverse_system_is_empty_over_the_whole_workspace() -> None:
    """No leg can reach length zero, so the whole inverse system is proven empty."""
    model = example("3rpr")
    assert len(build_system(model, INVERSE).names) > 0
    records, stats = solve(model, "inverse", sigma=0.3, processes=1)
    assert stats["complete"]
    assert records == []
