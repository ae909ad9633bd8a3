"""The paver on the planar manipulator's singularity systems loses no known singular point."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_compile import example, solve_config
from test_model_systems import unit_null_vector

from solver.model import FORWARD, INVERSE, build_system, lift
from solver.paver import SPLIT_WIDTH, Paver, PaveStats, solve_paver

SIGMA = 0.1
TOL = 1e-12  # the points come from Newton and an SVD: exact to about 1e-15, not to the bit


def singular_points(model, block: str, count: int) -> list[np.ndarray]:
    """Configurations where ``block`` is singular, as full x vectors of its system."""
    system = build_system(model, FORWARD if block == "L_I" else INVERSE)

    def det(u):
        """det of the block at user values u."""
        return np.linalg.det(model.submatrix(block, model.L_at(model.q_of(u))))

    points = []
    for seed in range(count):
        q = model.q_of(solve_config(model, seed, extra=det))
        xi = unit_null_vector(model.submatrix(block, model.L_at(q)), system.kernels[0].side)
        points.append(lift(system, np.concatenate([q, xi])))
    return points


PAVERS = {
    "full LPs": lambda system, model: Paver(system, lp_factor=0.0),
    "default": lambda system, model: Paver(system),
    "solve": solve_paver,
}


@pytest.mark.parametrize("sigma", [SIGMA, 0.3])
@pytest.mark.parametrize("paver_of", PAVERS.values(), ids=PAVERS.keys())
@pytest.mark.parametrize("block", ["L_I", "L_O"])
def test_known_singular_points_lie_in_solution_boxes(block: str, paver_of, sigma: float) -> None:
    """With full LP shrinks on every box, with the default policy and with the solve's paver
    (sigma on q only); at sigma 0.3 the full shrinks of boxes under twice sigma are single
    rounds over the variables still wider than sigma."""
    model = example("planar_2dof")
    system = build_system(model, FORWARD if block == "L_I" else INVERSE)
    paver = paver_of(system, model)
    rng = np.random.default_rng(3)
    for x in singular_points(model, block, 4):
        # A box of the q coordinates around the point (off-centre), xi free in [-1, 1].
        shift = rng.uniform(-0.5, 0.5, system.n_q) * 4 * sigma
        q_lo = x[: system.n_q] - 2 * sigma + shift
        q_hi = x[: system.n_q] + 2 * sigma + shift
        box = system.box_from_q(np.minimum(q_lo, x[: system.n_q]),
                                np.maximum(q_hi, x[: system.n_q]))
        result = paver.run(sigma, boxes=box[None])
        assert result.complete
        sols = result.solutions[:, :, : system.n_y]
        # A component of xi that is structurally 0 is enclosed by [-TINY, TINY], the float
        # point's is a rounding error away: hence the tolerance.
        y = x[: system.n_y]
        inside = np.all((sols[:, 0] - TOL <= y) & (y <= sols[:, 1] + TOL), axis=1)
        assert inside.any(), "a singular configuration was lost"
        widths = sols[:, 1, : paver.n_split] - sols[:, 0, : paver.n_split]
        assert widths.max() < sigma


@pytest.mark.parametrize("block", ["L_I", "L_O"])
def test_split_shrinks_keep_known_singular_points(block: str) -> None:
    """Boxes at least SPLIT_WIDTH wide get split LP shrinks in the solve's paver (the model
    part's LP on q, the system's own on the kernel vector): on boxes from that width to
    2.5 around singular configurations, off-centre, every shrink keeps the point."""
    model = example("planar_2dof")
    system = build_system(model, FORWARD if block == "L_I" else INVERSE)
    paver = solve_paver(system, model)
    rng = np.random.default_rng(11)
    n_q = system.n_q
    for x in singular_points(model, block, 4):
        for width in (SPLIT_WIDTH, 1.0, 2.5):
            offset = rng.uniform(0.0, width, n_q)
            box = system.box_from_q(x[:n_q] - offset, x[:n_q] - offset + width)
            stats, model_lps = PaveStats(), paver.model_lp.lps
            shrunk = paver._contract_lp(box[0], box[1], SIGMA, stats)
            assert paver.model_lp.lps > model_lps and stats.lps > 0
            assert shrunk is not None, "a box around a singular configuration was emptied"
            y, lo, hi = x[: system.n_y], shrunk[0][: system.n_y], shrunk[1][: system.n_y]
            assert np.all((lo - TOL <= y) & (y <= hi + TOL)), "a singular configuration was lost"
