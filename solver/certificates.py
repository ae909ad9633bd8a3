"""Weyl certificates: proofs that a matrix keeps full rank over a whole box (docs/theory.md §7).

For ``q`` in a box with centre ``q0``, ``sigma_d(M(q)) >= sigma_d(M(q0)) - ||M(q) - M(q0)||_2``
(Weyl), and ``||M(q) - M(q0)||_2 <= ||D||_2 <= ||D||_F`` for the entrywise bound
``D = max(|hi - M(q0)|, |M(q0) - lo|)`` of the interval enclosure ``[lo, hi]`` of ``M`` over the
box (the spectral norm is monotone on non-negative matrices and ``||A||_2 <= || |A| ||_2``); we
use ``||D||_2``, which certifies about a quarter more boxes than ``||D||_F`` on the planar example.
If the bound is positive for the ``d``-th singular value, where ``d`` is the number of columns
(right kernel) or of rows (left kernel), the kernel is ``{0}`` everywhere in the box and any test
with that kernel condition is empty.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.svd import singular_values

MATRICES = ("L", "L_I", "L_O", "L_P")
SIDES = ("left", "right")
RELATIVE_MARGIN = 1e-9


@numba.njit(cache=True)
def _spectra(M0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """The singular values of ``M0`` and the raised ``||D||_2`` of its box (``inf`` if ``D`` is
    not finite); shared by both kernel sides of a matrix."""
    D = np.maximum(hi - M0, M0 - lo)
    if M0.size == 0 or not np.all(np.isfinite(D)):
        return np.zeros(0), np.inf
    return singular_values(M0), singular_values(D)[0] * (1.0 + RELATIVE_MARGIN)


@numba.njit(cache=True)
def _side_margin(shape: tuple[int, int], sv: np.ndarray, perturbation: float,
                 right: bool) -> float:
    """The margin of one kernel side from :func:`_spectra`'s figures."""
    d = shape[1] if right else shape[0]
    if d == 0:
        return np.inf
    if d > min(shape[0], shape[1]) or not np.isfinite(perturbation):
        return -np.inf
    return sv[d - 1] - perturbation - RELATIVE_MARGIN * max(1.0, sv[0])


def weyl_margin(M0: np.ndarray, lo: np.ndarray, hi: np.ndarray, side: str) -> float:
    """A lower bound, over the box, of the singular value whose vanishing opens the kernel.

    Positive means the ``side`` kernel of every matrix in ``[lo, hi]`` is trivial.  The bound
    is lowered by ``RELATIVE_MARGIN * ||M0||`` (and ``||D||_2`` raised by that fraction) to cover
    the rounding of the SVDs.
    """
    M0, lo, hi = (np.asarray(a, dtype=float) for a in (M0, lo, hi))
    sv, perturbation = _spectra(M0, lo, hi)
    return float(_side_margin(M0.shape, sv, perturbation, side == "right"))


@numba.njit(cache=True)
def _margins(L0, L_lo, L_hi, columns):
    """The margins of every ``(matrix, side)`` of :data:`MATRICES` x :data:`SIDES`, the
    matrices given by their ``columns`` of L (two SVDs per matrix, for both sides)."""
    out = np.empty(2 * len(columns))
    for m in range(len(columns)):
        cols = columns[m]
        M0 = L0[:, cols]
        sv, perturbation = _spectra(M0, L_lo[:, cols], L_hi[:, cols])
        out[2 * m] = _side_margin(M0.shape, sv, perturbation, False)
        out[2 * m + 1] = _side_margin(M0.shape, sv, perturbation, True)
    return out


def box_margins(model, q_lo: np.ndarray, q_hi: np.ndarray) -> dict[tuple[str, str], float]:
    """Weyl margins of ``L, L_I, L_O, L_P`` (each kernel side) over a box of coordinates."""
    q0 = 0.5 * (np.asarray(q_lo, float) + np.asarray(q_hi, float))
    L_lo, L_hi = model.L_interval(q_lo, q_hi)
    columns = tuple(np.asarray(model.column_indices(name), np.int64) for name in MATRICES)
    values = _margins(model.L_at(q0), L_lo, L_hi, columns)
    keys = [(name, side) for name in MATRICES for side in SIDES]
    return dict(zip(keys, values.tolist(), strict=True))


def certified_empty(kernels, margins: dict[tuple[str, str], float]) -> bool:
    """Whether some kernel condition of a test is proved unsatisfiable on the box."""
    return any(margins[(k.matrix, k.side)] > 0 for k in kernels)
