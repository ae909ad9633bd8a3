"""``compile_mechanism``: a validated mechanism -> :class:`Model` (q, Phi, L and its blocks)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.model.angles import PAD, Chord, arc_box, joint_limit_chord
from solver.model.expr import Symbols, parse_equation, parse_expression
from solver.model.mechanism import ROLES, Mechanism
from solver.model.poly import Poly, PolyArray

FIXED_ANGLE_PAD = 1e-12


@dataclass(frozen=True)
class JointLimit:
    """A joint limit of angle ``name`` on coordinates ``q[c], q[s]``."""

    name: str
    c: int
    s: int
    chord: Chord


@dataclass(frozen=True, eq=False)
class Model:
    """Coordinates q with global bounds, loop equations Phi, circles, joint limits and L.

    ``L_poly`` is the ``(N, N + n)`` object array of polynomials of L in q, columns in
    ``columns`` order (outputs | inputs | passives).
    """

    mechanism: Mechanism
    qnames: tuple[str, ...]
    q_lo: np.ndarray
    q_hi: np.ndarray
    N: int
    n: int
    columns: tuple[str, ...]
    cols_I: np.ndarray
    cols_O: np.ndarray
    cols_P: np.ndarray
    has_roles: bool
    phi: tuple[Poly, ...]
    circles: tuple[Poly, ...]
    limits: tuple[JointLimit, ...]
    L_poly: np.ndarray
    _phi_eval: PolyArray
    _L_eval: PolyArray

    @property
    def n_q(self) -> int:
        """Number of coordinates."""
        return len(self.qnames)

    def q_of(self, u: np.ndarray) -> np.ndarray:
        """Coordinates q of user values ``u`` (variables in declaration order; angles in
        radians), or of points ``u[..., :]``."""
        u = np.asarray(u, dtype=float)
        parts = []
        for k, var in enumerate(self.mechanism.variables):
            t = u[..., k]
            parts += [t] if var.kind == "real" else [np.cos(t), np.sin(t)]
        return np.stack(parts, axis=-1)

    def phi_at(self, q: np.ndarray) -> np.ndarray:
        """Loop residuals then circle residuals ``c^2 + s^2 - 1`` at q (or at points q[..., :])."""
        return self._phi_eval(q)

    def L_at(self, q: np.ndarray) -> np.ndarray:
        """L at q, shape ``(N, N + n)`` (or ``q.shape[:-1] + (N, N + n)``)."""
        return self._L_eval(q)

    def L_interval(self, q_lo: np.ndarray, q_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Entrywise outward-rounded enclosure ``(lo, hi)`` of L over the box [q_lo, q_hi]."""
        return self._L_eval.interval(q_lo, q_hi)

    def column_indices(self, name: str) -> np.ndarray:
        """Indices into ``columns`` of the columns kept by ``"L" | "L_I" | "L_O" | "L_P"``."""
        blocks = {"L": np.arange(len(self.columns)), "L_I": self.cols_I, "L_O": self.cols_O,
                  "L_P": self.cols_P}
        if name not in blocks:
            raise ValueError(f"unknown matrix {name!r} (one of {sorted(blocks)})")
        return blocks[name]

    def submatrix(self, name: str, L: np.ndarray) -> np.ndarray:
        """The columns of ``name`` taken from L (numeric, interval bound or ``L_poly``)."""
        return L[..., self.column_indices(name)]


def compile_mechanism(mech: Mechanism) -> Model:
    """Compile a validated mechanism into a :class:`Model`."""
    symbols = mech.symbols()
    qnames = mech.qnames()
    q_lo, q_hi, limits = _bounds(mech)
    raw_phi = tuple(parse_equation(text, symbols) for text in mech.equations)
    circles = tuple(Poly.var(c) ** 2 + Poly.var(s) ** 2 - 1.0 for c, s in symbols.angles.values())
    columns = tuple(v.name for role in ROLES for v in mech.variables if v.role == role)
    n = sum(v.role == "input" for v in mech.variables)
    N = len(raw_phi)
    fixed = _fixed_coordinates(mech, symbols)
    phi = tuple(eq.substitute(fixed) for eq in raw_phi)
    L_poly = _velocity_matrix(mech, raw_phi, columns)
    L_poly.flat[:] = [entry.substitute(fixed) for entry in L_poly.flat]
    cols_P = np.arange(2 * n, len(columns))
    return Model(
        mechanism=mech,
        qnames=qnames,
        q_lo=q_lo,
        q_hi=q_hi,
        N=N,
        n=n,
        columns=columns,
        cols_I=np.concatenate([np.arange(n), cols_P]),
        cols_O=np.arange(n, len(columns)),
        cols_P=cols_P,
        has_roles=bool(columns),
        phi=phi,
        circles=circles,
        limits=limits,
        L_poly=L_poly,
        _phi_eval=PolyArray(phi + circles, (N + len(circles),)),
        _L_eval=PolyArray(L_poly.ravel(), L_poly.shape),
    )


def _fixed_coordinates(mech: Mechanism, symbols: Symbols) -> dict[int, float]:
    """The q coordinates of the variables given a ``value`` (``symbols``: the mechanism's
    coordinate indices): a real's value, an angle's cosine and sine -- substituted into Phi and
    L, so the relaxations never carry them as factors."""
    fixed: dict[int, float] = {}
    for var in mech.variables:
        if var.value is None:
            continue
        if var.kind == "real":
            fixed[symbols.reals[var.name]] = float(var.value)
        else:
            c, s = symbols.angles[var.name]
            fixed[c], fixed[s] = math.cos(var.value), math.sin(var.value)
    return fixed


def _bounds(mech: Mechanism) -> tuple[np.ndarray, np.ndarray, tuple[JointLimit, ...]]:
    """Global bounds of q (ranges; arc boxes of angles) and the joint-limit chords."""
    lo: list[float] = []
    hi: list[float] = []
    limits: list[JointLimit] = []
    for var in mech.variables:
        a, b = var.bounds
        if var.kind == "real":
            lo.append(a)
            hi.append(b)
            continue
        c_lo, c_hi, s_lo, s_hi = arc_box(a, b)
        if var.value is not None:
            c_lo, c_hi = c_lo - FIXED_ANGLE_PAD, c_hi + FIXED_ANGLE_PAD
            s_lo, s_hi = s_lo - FIXED_ANGLE_PAD, s_hi + FIXED_ANGLE_PAD
        elif b - a < 2 * np.pi - PAD:
            limits.append(JointLimit(var.name, len(lo), len(lo) + 1, joint_limit_chord(a, b)))
        lo += [max(c_lo, -1.0), max(s_lo, -1.0)]
        hi += [min(c_hi, 1.0), min(s_hi, 1.0)]
    return np.array(lo), np.array(hi), tuple(limits)


def _velocity_matrix(mech: Mechanism, phi: tuple[Poly, ...], columns: tuple[str, ...]):
    """L as polynomials: the explicit ``velocity`` reordered, or dPhi/d(velocity variables)."""
    L = np.empty((len(phi), len(columns)), dtype=object)
    symbols = mech.symbols()
    if mech.velocity is not None:
        order = [mech.velocity.columns.index(name) for name in columns]
        for i, row in enumerate(mech.velocity.rows):
            for j, k in enumerate(order):
                L[i, j] = parse_expression(row[k], symbols)
        return L
    for j, name in enumerate(columns):
        if name in symbols.reals:
            x = symbols.reals[name]
            L[:, j] = [eq.diff(x) for eq in phi]
        else:
            c, s = symbols.angles[name]
            L[:, j] = [eq.diff(s) * Poly.var(c) - eq.diff(c) * Poly.var(s) for eq in phi]
    return L
