"""Sparse real polynomials and their fast (vectorised, interval) evaluation.

A :class:`Poly` maps a monomial -- a sorted tuple of ``(variable index, power)`` pairs, ``()``
for the constant -- to a float coefficient.  A :class:`PolyArray` precompiles many polynomials
(the entries of a matrix) into term arrays that compiled loops evaluate, at points or over
boxes, one point or box at a time (so a box's enclosure never depends on its batch mates).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numba
import numpy as np

from solver.interval import pad, pred, succ

Monomial = tuple[tuple[int, int], ...]


def mono_mul(a: Monomial, b: Monomial) -> Monomial:
    """The product of two monomials."""
    powers = dict(a)
    for var, p in b:
        powers[var] = powers.get(var, 0) + p
    return tuple(sorted(powers.items()))


def mono_degree(m: Monomial) -> int:
    """Total degree of a monomial."""
    return sum(p for _, p in m)


class Poly:
    """A sparse polynomial with float coefficients (exact zeros are dropped)."""

    __slots__ = ("terms",)

    def __init__(self, terms: Mapping[Monomial, float] | None = None):
        """A polynomial from ``{monomial: coefficient}``."""
        self.terms: dict[Monomial, float] = {
            m: float(c) for m, c in (terms or {}).items() if c != 0.0
        }

    @classmethod
    def const(cls, value: float) -> Poly:
        """The constant polynomial ``value``."""
        return cls({(): value})

    @classmethod
    def var(cls, index: int) -> Poly:
        """The polynomial ``x_index``."""
        return cls({((index, 1),): 1.0})

    def __len__(self) -> int:
        """Number of terms."""
        return len(self.terms)

    def __repr__(self) -> str:
        """The terms, for debugging."""
        return f"Poly({self.terms!r})"

    @property
    def degree(self) -> int:
        """Total degree (0 for constants and for the zero polynomial)."""
        return max((mono_degree(m) for m in self.terms), default=0)

    def is_constant(self) -> bool:
        """Whether the polynomial has no variable."""
        return all(m == () for m in self.terms)

    def constant_value(self) -> float:
        """The constant term."""
        return self.terms.get((), 0.0)

    def __add__(self, other: Poly | float) -> Poly:
        """Sum."""
        other = _as_poly(other)
        terms = dict(self.terms)
        for m, c in other.terms.items():
            terms[m] = terms.get(m, 0.0) + c
        return Poly(terms)

    __radd__ = __add__

    def __neg__(self) -> Poly:
        """Negation."""
        return Poly({m: -c for m, c in self.terms.items()})

    def __sub__(self, other: Poly | float) -> Poly:
        """Difference."""
        return self + (-_as_poly(other))

    def __rsub__(self, other: float) -> Poly:
        """Difference with a number on the left."""
        return _as_poly(other) - self

    def __mul__(self, other: Poly | float) -> Poly:
        """Product (expanded)."""
        other = _as_poly(other)
        terms: dict[Monomial, float] = {}
        for ma, ca in self.terms.items():
            for mb, cb in other.terms.items():
                m = mono_mul(ma, mb)
                terms[m] = terms.get(m, 0.0) + ca * cb
        return Poly(terms)

    __rmul__ = __mul__

    def __pow__(self, k: int) -> Poly:
        """Power with a non-negative integer exponent."""
        result = Poly.const(1.0)
        for _ in range(k):
            result = result * self
        return result

    def diff(self, var: int) -> Poly:
        """Partial derivative with respect to ``x_var``."""
        terms: dict[Monomial, float] = {}
        for m, c in self.terms.items():
            powers = dict(m)
            p = powers.get(var, 0)
            if p == 0:
                continue
            if p == 1:
                del powers[var]
            else:
                powers[var] = p - 1
            key = tuple(sorted(powers.items()))
            terms[key] = terms.get(key, 0.0) + c * p
        return Poly(terms)

    def substitute(self, values: Mapping[int, float]) -> Poly:
        """The polynomial with ``x_var = values[var]`` for each fixed variable (coefficients
        multiplied out once, in float)."""
        terms: dict[Monomial, float] = {}
        for m, c in self.terms.items():
            kept = []
            for var, p in m:
                if var in values:
                    c *= values[var] ** p
                else:
                    kept.append((var, p))
            key = tuple(kept)
            terms[key] = terms.get(key, 0.0) + c
        return Poly(terms)

    def __call__(self, x: np.ndarray) -> np.ndarray | float:
        """Value at a point ``x`` (or at points ``x[..., :]``)."""
        x = np.asarray(x, dtype=float)
        total = np.zeros(x.shape[:-1])
        for m, c in self.terms.items():
            term = np.full(x.shape[:-1], c)
            for var, p in m:
                term = term * x[..., var] ** p
            total = total + term
        return total if total.ndim else float(total)


def _as_poly(value: Poly | float) -> Poly:
    """Coerce a number to a constant polynomial."""
    return value if isinstance(value, Poly) else Poly.const(float(value))


@numba.njit(cache=True)
def _power(lo: float, hi: float, p: int) -> tuple[float, float]:
    """Enclosure of ``[lo, hi] ** p`` for an integer ``p >= 1`` (not rounded outward)."""
    if p == 1:
        return lo, hi
    a, b = lo**p, hi**p
    if p % 2:
        return a, b
    return (0.0 if lo < 0.0 < hi else min(a, b)), max(a, b)


@numba.njit(cache=True)
def _evaluate(coef, fvar, fpow, entry, n_entries, x):
    """Values of every entry at each point ``x[k]``."""
    out = np.zeros((x.shape[0], n_entries))
    for k in range(x.shape[0]):
        for t in range(len(coef)):
            term = coef[t]
            for f in range(fvar.shape[1]):
                if fvar[t, f] >= 0:
                    term *= x[k, fvar[t, f]] ** fpow[t, f]
            out[k, entry[t]] += term
    return out


@numba.njit(cache=True)
def _enclose(coef, fvar, fpow, entry, n_entries, n_ops, lo, hi):
    """Outward-rounded enclosures of every entry over each box ``[lo[k], hi[k]]``: each term's
    factors multiplied as intervals, the terms summed, the sum widened by the rounding-error
    bound of ``n_ops`` operations on its terms' magnitudes and one more ulp."""
    out_lo = np.empty((lo.shape[0], n_entries))
    out_hi = np.empty((lo.shape[0], n_entries))
    s_lo, s_hi, magnitude = np.empty(n_entries), np.empty(n_entries), np.empty(n_entries)
    for k in range(lo.shape[0]):
        s_lo[:] = 0.0
        s_hi[:] = 0.0
        magnitude[:] = 0.0
        for t in range(len(coef)):
            t_lo, t_hi = 1.0, 1.0
            for f in range(fvar.shape[1]):
                v = fvar[t, f]
                if v < 0:
                    continue
                f_lo, f_hi = _power(lo[k, v], hi[k, v], fpow[t, f])
                p1, p2, p3, p4 = t_lo * f_lo, t_lo * f_hi, t_hi * f_lo, t_hi * f_hi
                t_lo, t_hi = min(min(p1, p2), min(p3, p4)), max(max(p1, p2), max(p3, p4))
            a, b = coef[t] * t_lo, coef[t] * t_hi
            c_lo, c_hi = min(a, b), max(a, b)
            e = entry[t]
            s_lo[e] += c_lo
            s_hi[e] += c_hi
            magnitude[e] += max(abs(c_lo), abs(c_hi))
        for e in range(n_entries):
            slack = pad(magnitude[e], n_ops)
            out_lo[k, e] = pred(s_lo[e] - slack)
            out_hi[k, e] = succ(s_hi[e] + slack)
    return out_lo, out_hi


class PolyArray:
    """Polynomials ``P[e]`` (flattened entries of an array of shape ``shape``), precompiled.

    Every term ``t`` is stored as ``coef[t] * prod_f x[fvar[t, f]] ** fpow[t, f]`` and summed
    into entry ``entry[t]``; missing factors have ``fvar = -1``.
    """

    def __init__(self, polys: Iterable[Poly], shape: tuple[int, ...]):
        """Precompile ``polys`` (row-major entries of an array of ``shape``)."""
        polys = list(polys)
        self.shape = tuple(shape)
        self.n_entries = len(polys)
        entries, coefs, monos = [], [], []
        for e, poly in enumerate(polys):
            for m, c in poly.terms.items():
                entries.append(e)
                coefs.append(c)
                monos.append(m)
        n_f = max((len(m) for m in monos), default=0)
        self.coef = np.array(coefs, dtype=float)
        self.entry = np.array(entries, dtype=np.int64)
        self.fvar = np.full((len(monos), n_f), -1, dtype=np.int64)
        self.fpow = np.ones((len(monos), n_f), dtype=np.int64)
        for t, m in enumerate(monos):
            for f, (var, p) in enumerate(m):
                self.fvar[t, f] = var
                self.fpow[t, f] = p
        # Rounded operations behind an entry's bound (solver.interval.pad): a term costs its
        # powers (a power p, at most 1 ulp = 2 u, counts p >= 2 operations) and n_f products,
        # the coefficient one more, and a sum of k terms k additions.
        per_entry = int(np.bincount(self.entry, minlength=1).max())
        max_pow = int(self.fpow.sum(axis=1).max(initial=0))
        self._ops = max_pow + n_f + per_entry + 2

    def _points(self, x: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        """``x`` as a C-contiguous ``(k, n)`` array of points, and its batch shape."""
        x = np.asarray(x, dtype=float)
        return np.ascontiguousarray(x.reshape(-1, x.shape[-1])), x.shape[:-1]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Values at a point ``x`` (or points ``x[..., :]``), shape ``x.shape[:-1] + shape``."""
        points, batch = self._points(x)
        values = _evaluate(self.coef, self.fvar, self.fpow, self.entry, self.n_entries, points)
        return values.reshape(batch + self.shape)

    def interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outward-rounded enclosures of every entry over the box ``[lo, hi]`` (or boxes)."""
        (lo, batch), (hi, _) = self._points(lo), self._points(hi)
        elo, ehi = _enclose(self.coef, self.fvar, self.fpow, self.entry, self.n_entries,
                            self._ops, lo, hi)
        return elo.reshape(batch + self.shape), ehi.reshape(batch + self.shape)
