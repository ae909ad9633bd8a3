"""Minimal-norm least squares for the small dense systems of Newton's steps, compiled.

``min_norm_solve`` is what LAPACK's ``dgelsy`` computes — a complete orthogonal decomposition:
Householder QR with column pivoting ``J P = Q R``, the numerical rank ``r`` where the diagonal
of ``R`` falls under ``rcond`` times its first entry, then Householder reflections from the right
that turn the ``r x n`` trapezoid ``[R11 R12]`` into ``[T 0]`` — written out for matrices of a
few dozen rows, where a LAPACK call costs more in its set-up (block-size queries, workspace)
than in its arithmetic.  Its steps only ever propose points (Newton's), never bounds, so nothing
here needs a proven error bound.
"""

from __future__ import annotations

import numba
import numpy as np

RCOND = 1e-13


@numba.njit(cache=True)
def _reflector(x: np.ndarray) -> tuple[float, float]:
    """Turn ``x`` into the Householder vector ``v`` (``v[0] = 1``, in place) with
    ``(I - tau v v^T) x = mu e_1``; returns ``(tau, mu)`` (``tau = 0``: nothing to do)."""
    x0 = x[0]
    tail = 0.0
    for i in range(1, len(x)):
        tail += x[i] * x[i]
    if tail == 0.0:
        x[0] = 1.0
        return 0.0, x0
    mu = np.sqrt(x0 * x0 + tail)
    v0 = x0 - mu if x0 <= 0.0 else -tail / (x0 + mu)
    tau = 2.0 * v0 * v0 / (tail + v0 * v0)
    x[0] = 1.0
    for i in range(1, len(x)):
        x[i] /= v0
    return tau, mu


@numba.njit(cache=True)
def _dot(a: np.ndarray, b: np.ndarray, first: int) -> float:
    """``a[first:] . b[first:]`` in index order (no BLAS call for a handful of entries)."""
    total = 0.0
    for i in range(first, len(a)):
        total += a[i] * b[i]
    return total


@numba.njit(cache=True)
def min_norm_solve(J: np.ndarray, rhs: np.ndarray, rcond: float = RCOND) -> np.ndarray:
    """The ``s`` of least ``|s|`` among those minimising ``|J s - rhs|``, ``J`` taken at its
    numerical rank (``|R_kk| > rcond |R_00|`` in its pivoted QR).  Works on ``J``'s transpose,
    so that every column of ``J`` is a contiguous row."""
    m, n = J.shape
    C = J.T.copy()  # C[j] is column j of J, becoming row j of R^T
    c = rhs.copy()
    piv = np.arange(n)
    norms = np.empty(n)
    for j in range(n):
        norms[j] = _dot(C[j], C[j], 0)
    rank = 0
    top = 0.0
    for k in range(min(m, n)):
        p = k
        for j in range(k + 1, n):
            if norms[j] > norms[p]:
                p = j
        if p != k:
            for i in range(m):
                C[k, i], C[p, i] = C[p, i], C[k, i]
            piv[k], piv[p] = piv[p], piv[k]
            norms[k], norms[p] = norms[p], norms[k]
        w = C[k, k:]
        tau, mu = _reflector(w)
        if k == 0:
            top = abs(mu)
        if top == 0.0 or abs(mu) <= rcond * top:
            break
        rank = k + 1
        for j in range(k + 1, n):
            row = C[j, k:]
            dot = tau * _dot(w, row, 0)
            for i in range(m - k):
                row[i] -= dot * w[i]
            norms[j] = _dot(row, row, 1)
        tail = c[k:]
        dot = tau * _dot(w, tail, 0)
        for i in range(m - k):
            tail[i] -= dot * w[i]
        w[0] = mu
    r = rank
    z = np.zeros(n)
    if r == 0:
        return z
    # R[i, j] = C[j, i] for i <= j: the trapezoid's rows are C's columns
    extra = n - r
    U = np.zeros((r, extra + 1))
    taus = np.zeros(r)
    if extra:
        for k in range(r - 1, -1, -1):
            u = U[k]
            u[0] = C[k, k]
            for t in range(extra):
                u[1 + t] = C[r + t, k]
            tau, mu = _reflector(u)
            taus[k] = tau
            C[k, k] = mu
            for i in range(k):
                dot = C[k, i]
                for t in range(extra):
                    dot += u[1 + t] * C[r + t, i]
                dot *= tau
                C[k, i] -= dot
                for t in range(extra):
                    C[r + t, i] -= dot * u[1 + t]
    for k in range(r - 1, -1, -1):
        total = c[k]
        for j in range(k + 1, r):
            total -= C[j, k] * z[j]
        z[k] = total / C[k, k]
    if extra:
        for k in range(r):
            u = U[k]
            dot = z[k]
            for t in range(extra):
                dot += u[1 + t] * z[r + t]
            dot *= taus[k]
            z[k] -= dot
            for t in range(extra):
                z[r + t] -= dot * u[1 + t]
    s = np.empty(n)
    for j in range(n):
        s[piv[j]] = z[j]
    return s
