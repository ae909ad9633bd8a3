"""The compiled successor and predecessor are the neighbouring floats, as ``nextafter`` is."""

from __future__ import annotations

import numpy as np

from solver.interval import pred, succ


def test_succ_and_pred_are_nextafter_on_every_kind_of_float() -> None:
    """Random bit patterns (every exponent), powers of two and their neighbours, subnormals,
    zeros, the largest floats and infinities."""
    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**62, 200_000, dtype=np.int64) * rng.choice([1, -1], 200_000)
    powers = 2.0 ** np.arange(-1074, 1024)
    values = np.r_[bits.view(np.float64), powers, -powers, np.nextafter(powers, 0.0),
                   np.nextafter(powers, np.inf), 0.0, -0.0, 5e-324, np.finfo(float).max,
                   -np.finfo(float).max, np.inf, -np.inf, rng.standard_normal(10_000)]
    values = values[~np.isnan(values)]
    with np.errstate(over="ignore"):
        assert all(succ(v) == np.nextafter(v, np.inf) for v in values)
        assert all(pred(v) == np.nextafter(v, -np.inf) for v in values)
