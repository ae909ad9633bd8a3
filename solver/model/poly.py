"""Sparse real polynomials and their fast (vectorised, interval) evaluation.

A :class:`Poly` maps a monomial -- a sorted tuple of ``(variable index, power)`` pairs, ``()``
for the constant -- to a float coefficient.  A :class:`PolyArray` precompiles many polynomials
(the entries of a matrix) into numpy arrays so that point and interval evaluation cost a few
array operations, whatever the number of entries.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from solver.interval import pad, widen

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


def interval_pow(lo: np.ndarray, hi: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise enclosure of ``[lo, hi] ** p`` for integer ``p >= 0`` (not rounded outward)."""
    a, b = lo**p, hi**p
    even = p % 2 == 0
    straddles = (lo < 0.0) & (hi > 0.0) & (p > 0)
    low = np.where(even, np.where(straddles, 0.0, np.minimum(a, b)), a)
    high = np.where(even, np.maximum(a, b), b)
    return low, high


def interval_mul(
    alo: np.ndarray, ahi: np.ndarray, blo: np.ndarray, bhi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise enclosure of ``[alo, ahi] * [blo, bhi]`` (not rounded outward)."""
    p1, p2, p3, p4 = alo * blo, alo * bhi, ahi * blo, ahi * bhi
    low = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
    high = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    return low, high


class PolyArray:
    """Polynomials ``P[e]`` (flattened entries of an array of shape ``shape``), precompiled.

    Every term ``t`` is stored as ``coef[t] * prod_f x[fvar[t, f]] ** fpow[t, f]`` and summed
    into its entry by the 0/1 matrix ``S`` (terms x entries).  Missing factors point at a
    sentinel variable that is always 1 (index -1 of ``x`` extended by a 1).
    """

    def __init__(self, polys: Iterable[Poly], shape: tuple[int, ...]):
        """Precompile ``polys`` (row-major entries of an array of ``shape``)."""
        polys = list(polys)
        self.shape = tuple(shape)
        entries, coefs, monos = [], [], []
        for e, poly in enumerate(polys):
            for m, c in poly.terms.items():
                entries.append(e)
                coefs.append(c)
                monos.append(m)
        n_f = max((len(m) for m in monos), default=0)
        self.coef = np.array(coefs, dtype=float)
        self.fvar = np.full((len(monos), n_f), -1, dtype=np.intp)
        self.fpow = np.ones((len(monos), n_f), dtype=np.intp)
        for t, m in enumerate(monos):
            for f, (var, p) in enumerate(m):
                self.fvar[t, f] = var
                self.fpow[t, f] = p
        self._powered = [np.flatnonzero(self.fpow[:, f] > 1) for f in range(n_f)]
        self.S = np.zeros((len(monos), len(polys)))
        self.S[np.arange(len(monos)), entries] = 1.0
        # Rounded operations behind an entry's bound (solver.interval.pad): a term costs its
        # powers (a power p, at most 1 ulp = 2 u, counts p >= 2 operations) and n_f products,
        # the coefficient one more, and a sum of k terms k additions.
        per_entry = int(self.S.sum(axis=0).max(initial=0.0))
        max_pow = int(self.fpow.sum(axis=1).max(initial=0))
        self._ops = max_pow + n_f + per_entry + 2

    @staticmethod
    def _extend(x: np.ndarray) -> np.ndarray:
        """``x`` with the sentinel 1 appended along the last axis."""
        x = np.asarray(x, dtype=float)
        return np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Values at a point ``x`` (or points ``x[..., :]``), shape ``x.shape[:-1] + shape``."""
        x = self._extend(x)
        terms = self.coef * np.prod(x[..., self.fvar] ** self.fpow, axis=-1)
        return (terms @ self.S).reshape(x.shape[:-1] + self.shape)

    def _factor(self, lo: np.ndarray, hi: np.ndarray, f: int) -> tuple[np.ndarray, np.ndarray]:
        """Enclosures of factor ``f`` of every term (powers only where they exceed 1)."""
        flo, fhi = lo[..., self.fvar[:, f]], hi[..., self.fvar[:, f]]
        k = self._powered[f]
        if len(k):
            flo[..., k], fhi[..., k] = interval_pow(flo[..., k], fhi[..., k], self.fpow[k, f])
        return flo, fhi

    def interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outward-rounded enclosures of every entry over the box ``[lo, hi]`` (or boxes)."""
        lo, hi = self._extend(lo), self._extend(hi)
        batch = lo.shape[:-1]
        tlo = thi = np.ones(batch + self.coef.shape)
        for f in range(self.fvar.shape[1]):
            flo, fhi = self._factor(lo, hi, f)
            tlo, thi = (flo, fhi) if f == 0 else interval_mul(tlo, thi, flo, fhi)
        a, b = self.coef * tlo, self.coef * thi
        clo, chi = np.minimum(a, b), np.maximum(a, b)
        magnitude = np.maximum(np.abs(clo), np.abs(chi)) @ self.S
        elo, ehi = widen(clo @ self.S, chi @ self.S, pad(magnitude, self._ops))
        return elo.reshape(batch + self.shape), ehi.reshape(batch + self.shape)
