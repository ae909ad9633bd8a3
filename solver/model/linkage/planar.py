"""Planar kinematics in symbols: body angles as sums of angle variables, points as sums of
rotated constant vectors (times a prismatic length), written as equation text."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

Angle = tuple[tuple[str, int], ...]
"""An angle: ``((variable, coefficient), ...)`` sorted by name; ``()`` is the angle 0."""

Key = tuple[Angle, str | None]
Vec = dict[Key, tuple[float, float]]
"""A planar vector: sum over ``(angle, length)`` of ``length * R(angle) @ v``; the key
``((), None)`` holds the constant part."""

ZERO = 1e-12


def angle_sum(a: Angle, b: Angle, sign: int = 1) -> Angle:
    """The angle ``a + sign * b``."""
    terms = dict(a)
    for name, k in b:
        terms[name] = terms.get(name, 0) + sign * k
    return tuple(sorted((name, k) for name, k in terms.items() if k))


def rotated(angle: Angle, v: tuple[float, float], length: str | None = None) -> Vec:
    """``length * R(angle) v`` (``length`` a real variable or None for 1)."""
    return {(angle, length): (float(v[0]), float(v[1]))}


def add(*vectors: Vec, sign: int = 1) -> Vec:
    """The first vector plus ``sign`` times each of the others."""
    total: Vec = dict(vectors[0])
    for vec in vectors[1:]:
        for key, (x, y) in vec.items():
            ox, oy = total.get(key, (0.0, 0.0))
            total[key] = (ox + sign * x, oy + sign * y)
    return {key: v for key, v in total.items() if abs(v[0]) > ZERO or abs(v[1]) > ZERO}


def angle_text(angle: Angle) -> str:
    """An angle as expression text: ``th_a + 2*t - u``."""
    text = ""
    for name, k in angle:
        sign = "-" if k < 0 else "+"
        factor = f"{abs(k)}*" if abs(k) != 1 else ""
        text += f" {sign} {factor}{name}" if text else f"{'-' if k < 0 else ''}{factor}{name}"
    return text


class Term(NamedTuple):
    """``coef * length * func(angle)``; ``length`` None for 1, ``func`` None for 1."""

    coef: float
    length: str | None
    func: str | None
    angle: Angle

    def factor(self) -> str:
        """The term without its coefficient, as text (``""`` for the constant)."""
        trig = f"{self.func}({angle_text(self.angle)})" if self.func else ""
        return "*".join(f for f in (self.length, trig) if f)


def component(vec: Vec, axis: int) -> list[Term]:
    """The x (``axis`` 0) or y (1) component of a vector as terms, like terms merged."""
    terms: dict[tuple, float] = {}
    for (angle, length), (x, y) in vec.items():
        if angle:
            parts = ((x, "cos"), (-y, "sin")) if axis == 0 else ((x, "sin"), (y, "cos"))
        else:
            parts = ((x if axis == 0 else y, None),)
        for coef, func in parts:
            key = (length, func, angle if func else ())
            terms[key] = terms.get(key, 0.0) + coef
    return [Term(c, *key) for key, c in terms.items() if abs(c) > ZERO]


def text(terms: list[Term]) -> str:
    """Terms as expression text: ``2*cos(A) - x + 4``."""
    out = ""
    for term in terms:
        mag, factor = f"{abs(term.coef):.15g}", term.factor()
        body = factor if mag == "1" and factor else (f"{mag}*{factor}" if factor else mag)
        if not out:
            out = f"-{body}" if term.coef < 0 else body
        else:
            out += f" {'-' if term.coef < 0 else '+'} {body}"
    return out or "0"


def bound(terms: list[Term], lengths: Mapping[str, float]) -> tuple[float, float]:
    """The constant of a component and a bound of the rest (``|value - constant| <= bound``),
    with ``lengths[d] = max |d|`` over the range of each prismatic length ``d``."""
    constant = sum(t.coef for t in terms if not t.factor())
    rest = sum(abs(t.coef) * (lengths[t.length] if t.length else 1.0)
               for t in terms if t.factor())
    return constant, rest
