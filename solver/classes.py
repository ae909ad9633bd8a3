"""Zlatanov's six singularity types and the 21 classes, derived from the rank conditions.

docs/theory.md §2-3: with ``r = rank L``, ``rI = rank L_I``, ``rO = rank L_O``,
``rP = rank L_P`` the types are rank inequalities; a *class* is the set of types holding at a
configuration, written as a tuple of type names in ``TYPES`` order.  The classes are not typed
in: they are the type sets of all feasible rank tuples.

Feasible rank tuples.  Let ``P``, ``A``, ``B`` be the column spaces of the passive, output and
input columns of ``L`` (``N - n``, ``n`` and ``n`` columns).  Then ``rP = dim P``,
``rI = dim(A + P)``, ``rO = dim(B + P)``, ``r = dim(A + B + P)``.  In the quotient ``R^N / P``
(dimension ``N - rP``) the images of ``A`` and ``B`` are arbitrary subspaces of dimensions
``a = rI - rP <= n`` and ``b = rO - rP <= n`` whose sum has any dimension ``k`` with
``max(a, b) <= k <= min(a + b, N - rP)``; every such configuration is realised by some matrix.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from solver.svd import singular_values

TYPES = ("RI", "RO", "RPM", "II", "IO", "IIM")
R_PART = ("RI", "RO", "RPM")
I_PART = ("IO", "II", "IIM")
GENERIC_SIZE = (6, 3)

Ranks = tuple[int, int, int, int]
Class = tuple[str, ...]


def types_of_ranks(N: int, n: int, r: int, rI: int, rO: int, rP: int) -> frozenset[str]:
    """The singularity types holding at a configuration with the given ranks (docs/theory.md §2)."""
    holds = {
        "RI": rO < rP + n,
        "RO": rI < rP + n,
        "RPM": rP < N - n,
        "II": rI < r,
        "IO": rO < r,
        "IIM": r < N,
    }
    return frozenset(t for t, h in holds.items() if h)


def as_class(types: frozenset[str] | set[str]) -> Class:
    """A type set written as a class: the type names in ``TYPES`` order."""
    return tuple(t for t in TYPES if t in types)


@functools.cache
def class_of_ranks(N: int, n: int, r: int, rI: int, rO: int, rP: int) -> Class:
    """The class of a configuration with the given ranks (empty tuple: nonsingular)."""
    return as_class(types_of_ranks(N, n, r, rI, rO, rP))


def feasible_ranks(N: int, n: int) -> list[Ranks]:
    """All realisable rank tuples ``(r, rI, rO, rP)`` of an ``N x (N + n)`` matrix ``L``."""
    tuples = []
    for rP in range(N - n + 1):
        room = N - rP
        for a in range(min(n, room) + 1):
            for b in range(min(n, room) + 1):
                for k in range(max(a, b), min(a + b, room) + 1):
                    tuples.append((rP + k, rP + a, rP + b, rP))
    return tuples


def table_position(cls: Class) -> tuple[int, int]:
    """Row and column (1-based) of a class in the table of docs/theory.md §3: bit masks of its
    R and I parts."""
    row = sum(1 << i for i, t in enumerate(R_PART) if t in cls)
    col = sum(1 << i for i, t in enumerate(I_PART) if t in cls)
    return row, col


def classes_for(N: int, n: int) -> tuple[Class, ...]:
    """The singular classes realisable for ``N`` loop equations and mobility ``n``, table order."""
    found = {class_of_ranks(N, n, *ranks) for ranks in feasible_ranks(N, n)}
    found.discard(())
    return tuple(sorted(found, key=table_position))


CLASSES: tuple[Class, ...] = classes_for(*GENERIC_SIZE)


@numba.njit(cache=True)
def _block_values(L: np.ndarray, blocks: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The singular values of the column blocks of ``L``, concatenated (largest first per
    block), and where each block's values end."""
    ends = np.zeros(len(blocks) + 1, np.int64)
    for k, cols in enumerate(blocks):
        ends[k + 1] = ends[k] + min(L.shape[0], len(cols))
    values = np.zeros(ends[-1])
    for k, cols in enumerate(blocks):
        values[ends[k]:ends[k + 1]] = singular_values(L[:, cols])
    return values, ends


def class_of_matrix(
    L: np.ndarray,
    cols_I: np.ndarray,
    cols_O: np.ndarray,
    cols_P: np.ndarray,
    tol: float = 1e-7,
) -> tuple[Class, dict]:
    """The class of a velocity matrix ``L`` by numerical ranks, with singular values and gap.

    A singular value counts as zero when below ``tol * max(1, ||L||_2)``.  ``gap`` is the ratio
    of the smallest singular value counted as non-zero to the largest counted as zero (over
    ``L, L_I, L_O, L_P``): how clearly the numerical ranks are separated.
    """
    N, n = L.shape[0], L.shape[1] - L.shape[0]
    every, ends = _block_values(np.asarray(L, dtype=float),
                                (np.arange(L.shape[1]), *(np.asarray(c, np.int64)
                                                          for c in (cols_I, cols_O, cols_P))))
    scale = max(1.0, float(every[0]) if ends[1] else 0.0)
    threshold = tol * scale
    names = ("L", "L_I", "L_O", "L_P")
    svs = {name: every[ends[k]:ends[k + 1]] for k, name in enumerate(names)}
    ranks = {name: int(np.count_nonzero(s > threshold)) for name, s in svs.items()}
    zero, nonzero = every[every <= threshold], every[every > threshold]
    largest_zero = max(float(zero.max()) if len(zero) else 0.0, 1e-16 * scale)
    smallest_nonzero = float(nonzero.min()) if len(nonzero) else threshold
    cls = class_of_ranks(N, n, ranks["L"], ranks["L_I"], ranks["L_O"], ranks["L_P"])
    report = {
        "singular_values": {name: s.tolist() for name, s in svs.items()},
        "ranks": ranks,
        "threshold": threshold,
        "gap": smallest_nonzero / largest_zero,
    }
    return cls, report
