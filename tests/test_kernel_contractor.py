"""The kernel contractor never removes a true kernel vector, and does narrow xi near a kernel."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_compile import example, solve_config
from test_paver_singular import singular_points

from solver.contractors import KernelContractor
from solver.model import FORWARD, INVERSE, build_system


@pytest.mark.parametrize("block", ["L_I", "L_O"])
def test_true_kernel_vectors_stay_in_the_contracted_boxes(block: str) -> None:
    """Boxes of every width from 1e-9 to 0.5 around singular points (the point on a face, at a
    corner or inside): the point, with the sign of xi its system keeps, is never cut off."""
    model = example("planar_2dof")
    system = build_system(model, FORWARD if block == "L_I" else INVERSE)
    contractor = KernelContractor(model, system)
    (xi_index,) = system.xi_index.values()
    rng = np.random.default_rng(2)
    boxes, points, widths = [], [], []
    for x in singular_points(model, block, 6):
        for width in (1e-9, 1e-4, 0.01, 0.1, 0.5):
            for place in ("inside", "face", "corner"):
                u = {"inside": rng.uniform(0.1, 0.9, system.n_x),
                     "face": np.r_[0.0, rng.uniform(0, 1, system.n_x - 1)],
                     "corner": rng.integers(0, 2, system.n_x).astype(float)}[place]
                lo = np.maximum(system.lo, x - u * width)
                hi = np.minimum(system.hi, x + (1 - u) * width)
                lo[xi_index], hi[xi_index] = -1.0, 1.0
                boxes.append((lo, hi))
                points.append(x)
                widths.append(width)
    lo, hi = (np.array(b) for b in zip(*boxes, strict=True))
    c_lo, c_hi, empty = contractor(lo, hi)
    for k in range(0, len(lo), 7):  # a box's contraction does not depend on its batch mates
        one = contractor(lo[k : k + 1], hi[k : k + 1])
        assert np.array_equal(one[0][0], c_lo[k]) and np.array_equal(one[1][0], c_hi[k])
    points = np.array(points)
    assert not empty.any()
    inside = np.all((c_lo[:, :system.n_y] <= points[:, :system.n_y])
                    & (points[:, :system.n_y] <= c_hi[:, :system.n_y]), axis=1)
    assert inside.all()
    narrow = (c_hi - c_lo)[:, xi_index].max(axis=1)
    assert narrow[np.array(widths) == 1e-9].max() < 1e-6  # xi is pinned down


def test_regular_boxes_are_emptied() -> None:
    """Far from every singularity (L_I well conditioned) a small box holds no forward solution."""
    model = example("planar_2dof")
    system = build_system(model, FORWARD)
    contractor = KernelContractor(model, system)
    found = 0
    for seed in range(20):
        q = model.q_of(solve_config(model, seed))
        if np.linalg.svd(model.submatrix("L_I", model.L_at(q)), compute_uv=False)[-1] < 0.2:
            continue
        box = system.box_from_q(q - 1e-3, q + 1e-3)
        found += 1
        assert contractor(box[0][None], box[1][None])[2][0]
    assert found >= 3
