"""Spatial kinematics in symbols: polynomials in named factors (``cos(t)``, ``sin(t)``,
lengths), 3-vectors and 3x3 matrices of them, Rodrigues and roll-pitch-yaw rotations."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

Mono = tuple[tuple[str, int], ...]
"""A monomial: ``((factor, power), ...)`` sorted by factor; ``()`` is 1."""
SPoly = dict[Mono, float]
Vec3 = list[SPoly]
Mat3 = list[list[SPoly]]

ZERO = 1e-12


def const(c: float) -> SPoly:
    """The constant ``c``."""
    return {(): float(c)} if abs(c) > ZERO else {}


def var(factor: str) -> SPoly:
    """The factor ``factor`` (``cos(t)``, ``sin(t)`` or a length name)."""
    return {((factor, 1),): 1.0}


def add(*polys: SPoly, sign: int = 1) -> SPoly:
    """The first polynomial plus ``sign`` times each of the others."""
    total = dict(polys[0])
    for p in polys[1:]:
        for mono, c in p.items():
            total[mono] = total.get(mono, 0.0) + sign * c
    return {mono: c for mono, c in total.items() if abs(c) > ZERO}


def mul(a: SPoly, b: SPoly) -> SPoly:
    """The product of two polynomials."""
    total: SPoly = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            powers = dict(ma)
            for factor, k in mb:
                powers[factor] = powers.get(factor, 0) + k
            mono = tuple(sorted(powers.items()))
            total[mono] = total.get(mono, 0.0) + ca * cb
    return {mono: c for mono, c in total.items() if abs(c) > ZERO}


def vector(v: Sequence[float]) -> Vec3:
    """A constant 3-vector."""
    return [const(x) for x in v]


def vadd(u: Vec3, v: Vec3, sign: int = 1) -> Vec3:
    """``u + sign * v``."""
    return [add(a, b, sign=sign) for a, b in zip(u, v, strict=True)]


def scaled(p: SPoly, v: Vec3) -> Vec3:
    """``p * v``."""
    return [mul(p, x) for x in v]


def dot(u: Vec3, v: Vec3) -> SPoly:
    """``u . v``."""
    return add({}, *(mul(a, b) for a, b in zip(u, v, strict=True)))


def matvec(m: Mat3, v: Vec3) -> Vec3:
    """``m @ v``."""
    return [dot(row, v) for row in m]


def matmul(a: Mat3, b: Mat3) -> Mat3:
    """``a @ b``."""
    columns = [[b[i][j] for i in range(3)] for j in range(3)]
    return [[dot(row, col) for col in columns] for row in a]


def transpose(m: Mat3) -> Mat3:
    """``m^T``."""
    return [[m[j][i] for j in range(3)] for i in range(3)]


def identity() -> Mat3:
    """The 3x3 identity."""
    return [[const(float(i == j)) for j in range(3)] for i in range(3)]


def rodrigues(axis: Sequence[float], angle: str) -> Mat3:
    """The rotation by variable ``angle`` about the unit ``axis``:
    ``cos t (I - u u^T) + sin t [u]x + u u^T``."""
    u = axis
    c, s = var(f"cos({angle})"), var(f"sin({angle})")
    cross = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    return [[add(mul(const(float(i == j) - u[i] * u[j]), c), mul(const(cross[i][j]), s),
                 const(u[i] * u[j])) for j in range(3)] for i in range(3)]


def rpy(roll: str, pitch: str, yaw: str) -> Mat3:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (roll, pitch, yaw about the fixed x, y, z axes)."""
    rx = rodrigues((1.0, 0.0, 0.0), roll)
    ry = rodrigues((0.0, 1.0, 0.0), pitch)
    rz = rodrigues((0.0, 0.0, 1.0), yaw)
    return matmul(rz, matmul(ry, rx))


def reduced(p: SPoly) -> SPoly:
    """``p`` with every ``sin(t)**2`` replaced by ``1 - cos(t)**2`` (equal on the circle), so
    that ``cos(t)**2 + sin(t)**2`` terms cancel and the degree stays low."""
    total: SPoly = {}
    for mono, c in p.items():
        square = next((f for f, k in mono if f.startswith("sin(") and k >= 2), None)
        if square is None:
            total = add(total, {mono: c})
            continue
        rest = {f: k for f, k in mono}
        rest[square] -= 2
        base = {tuple(sorted((f, k) for f, k in rest.items() if k)): c}
        cosine = var(f"cos({square[4:]}")
        total = add(total, reduced(add(base, mul(base, mul(cosine, cosine)), sign=-1)))
    return total


def is_constant(p: SPoly) -> bool:
    """True if ``p`` has no factor."""
    return all(not mono for mono in p)


def text(p: SPoly) -> str:
    """A polynomial as expression text: ``0.5*cos(t)*d - sin(u)**2 + 1``."""
    out = ""
    for mono, c in sorted(p.items(), key=lambda item: (not item[0], item[0])):
        factor = "*".join(f if k == 1 else f"{f}**{k}" for f, k in mono)
        mag = f"{abs(c):.15g}"
        body = factor if mag == "1" and factor else (f"{mag}*{factor}" if factor else mag)
        out += (f"-{body}" if c < 0 else body) if not out else (
            f" {'-' if c < 0 else '+'} {body}")
    return out or "0"


def bound(p: SPoly, lengths: Mapping[str, float]) -> tuple[float, float]:
    """The constant of ``p`` and a bound of the rest (``|p - constant| <= bound``), with
    ``|cos|, |sin| <= 1`` and ``lengths[d] = max |d|`` for each length ``d``."""
    rest = 0.0
    for mono, c in p.items():
        if mono:
            size = abs(c)
            for factor, k in mono:
                size *= lengths.get(factor, 1.0) ** k
            rest += size
    return p.get((), 0.0), rest
