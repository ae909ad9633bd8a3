"""Quadratization and expansion (docs/theory.md §7): polynomials -> ``A x = b`` plus definitions.

Monomials of degree > 2 are reduced greedily: the pair of factors shared by the most such
monomials (preferring pairs that are needed as degree-2 monomials anyway) becomes a product
variable, until every monomial has degree <= 2.  Every degree-2 monomial then becomes a square
or product variable, shared across equations.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from solver.interval import widen
from solver.model.poly import Poly

Factors = tuple[int, ...]


def _factors(monomial: tuple[tuple[int, int], ...]) -> Factors:
    """A monomial as the sorted multiset of its variable indices."""
    return tuple(v for v, p in monomial for _ in range(p))


def _pairs(f: Factors) -> set[tuple[int, int]]:
    """The distinct pairs ``(a <= b)`` of factors of a multiset."""
    counts = Counter(f)
    keys = sorted(counts)
    return {(a, b) for i, a in enumerate(keys) for b in keys[i:] if a != b or counts[a] > 1}


def _replace(f: Factors, pair: tuple[int, int], var: int) -> Factors:
    """Replace every occurrence of the pair ``a*b`` in ``f`` by ``var``."""
    rest = list(f)
    found = 0
    a, b = pair
    while a in rest and b in rest and (a != b or rest.count(a) > 1):
        rest.remove(a)
        rest.remove(b)
        found += 1
    return tuple(sorted(rest + [var] * found))


class _Variables:
    """Variables with bounds, and the product/square variables created on demand."""

    def __init__(self, names: list[str], lo: np.ndarray, hi: np.ndarray):
        """The given variables; products are appended."""
        self.names = list(names)
        self.lo = list(lo)
        self.hi = list(hi)
        self.of_pair: dict[tuple[int, int], int] = {}

    def product(self, a: int, b: int) -> int:
        """The variable ``x_a * x_b`` (a square if ``a == b``), created if new."""
        a, b = min(a, b), max(a, b)
        if (a, b) in self.of_pair:
            return self.of_pair[(a, b)]
        la, ha, lb, hb = self.lo[a], self.hi[a], self.lo[b], self.hi[b]
        with np.errstate(over="ignore", invalid="ignore"):  # ExpandedSystem rejects an inf
            low, high, name = self._bounds(a, b, la, ha, lb, hb)
        low, high = widen(np.float64(low), np.float64(high))
        if a == b:
            low = max(low, 0.0)
        self.names.append(name)
        self.lo.append(float(low))
        self.hi.append(float(high))
        self.of_pair[(a, b)] = len(self.names) - 1
        return len(self.names) - 1

    def _bounds(self, a: int, b: int, la, ha, lb, hb) -> tuple[float, float, str]:
        """The bounds (not rounded outward) and the name of ``x_a * x_b``."""
        if a == b:
            low = 0.0 if la <= 0.0 <= ha else min(la * la, ha * ha)
            high = max(la * la, ha * ha)
            base = self.names[a]
            name = f"({base})^2" if "^" in base or "*" in base else f"{base}^2"
        else:
            corners = (la * lb, la * hb, ha * lb, ha * hb)
            low, high = min(corners), max(corners)
            name = f"{self.names[a]}*{self.names[b]}"
        return low, high, name


def _reduce(polys: list[dict[Factors, float]], variables: _Variables) -> list[dict]:
    """Rewrite every monomial to degree <= 2 by introducing product variables greedily."""
    high = {f for p in polys for f in p if len(f) > 2}
    needed = {f for p in polys for f in p if len(f) == 2}
    rewritten = {f: f for f in high}
    while True:
        open_monos = [g for g in rewritten.values() if len(g) > 2]
        if not open_monos:
            break
        count: Counter = Counter()
        for g in set(open_monos):
            count.update(_pairs(g))
        best = max(sorted(count), key=lambda pr: count[pr] + (pr in needed
                                                             or pr in variables.of_pair))
        var = variables.product(*best)
        rewritten = {f: _replace(g, best, var) if len(g) > 2 else g
                     for f, g in rewritten.items()}
    return [{rewritten.get(f, f): c for f, c in p.items()} for p in polys]


def expand(equations: list[Poly], names: list[str], lo: np.ndarray, hi: np.ndarray) -> dict:
    """``equations = 0`` over variables ``names`` in ``[lo, hi]`` as an expanded linear form:
    the ``names, lo, hi, A, b, squares, products`` fields of an ExpandedSystem."""
    variables = _Variables(names, lo, hi)
    polys = []
    for eq in equations:
        terms: dict[Factors, float] = {}
        for m, c in eq.terms.items():
            f = _factors(m)
            terms[f] = terms.get(f, 0.0) + c
        polys.append(terms)
    rows = []
    for p in _reduce(polys, variables):
        row: dict[int, float] = {}
        const = 0.0
        for f, c in p.items():
            if not f:
                const += c
                continue
            var = f[0] if len(f) == 1 else variables.product(*f)
            row[var] = row.get(var, 0.0) + c
        rows.append((row, const))
    n_x = len(variables.names)
    A = np.zeros((len(rows), n_x))
    b = np.zeros(len(rows))
    for r, (row, const) in enumerate(rows):
        for var, c in row.items():
            A[r, var] = c
        b[r] = -const
    keep = np.any(A != 0.0, axis=1) | (b != 0.0)
    squares = [(k, a) for (a, bb), k in variables.of_pair.items() if a == bb]
    products = [(k, a, bb) for (a, bb), k in variables.of_pair.items() if a != bb]
    return dict(
        names=tuple(variables.names),
        lo=np.array(variables.lo),
        hi=np.array(variables.hi),
        A=A[keep],
        b=b[keep],
        squares=np.array(squares, dtype=np.intp).reshape(-1, 2),
        products=np.array(products, dtype=np.intp).reshape(-1, 3),
    )
