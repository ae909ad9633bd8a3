"""Whitelist parser: equation text -> :class:`Poly` over the model coordinates.

The text is parsed by Python's ``ast`` and only the nodes below are accepted (never ``eval``):
numbers, ``pi``, variable names, ``+ - *``, division by a constant, ``**`` (or ``^``, read
as ``**``) with a constant integer exponent in ``[0, MAX_POWER]`` (any real exponent if the
base is a constant too), parentheses, unary ``+``/``-``, and ``cos``/``sin`` of an integer
combination of angle variables plus a constant, expanded by angle addition:
``e^{i(k t + c)} = e^{ic} (c_t + i s_t)^k`` (the conjugate for ``k < 0``).
"""

from __future__ import annotations

import ast
import keyword
import math
from collections.abc import Mapping
from dataclasses import dataclass

from solver.model.poly import Poly

MAX_TEXT = 2000
MAX_DEPTH = 32
MAX_LEAVES = 400
MAX_TERMS = 2000
MAX_POWER = 6
MAX_DEGREE = 12

FUNCTIONS = ("cos", "sin")
RESERVED = frozenset(FUNCTIONS) | {"pi"} | frozenset(keyword.kwlist)

_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name, ast.Call,
          ast.Load, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)


class ExprError(ValueError):
    """An expression that is not in the accepted grammar (message for the user)."""


@dataclass(frozen=True)
class Symbols:
    """Where each variable lives in q: a real's index, an angle's (cos, sin) indices."""

    reals: Mapping[str, int]
    angles: Mapping[str, tuple[int, int]]


def parse_equation(text: str, symbols: Symbols) -> Poly:
    """``lhs = rhs`` as ``lhs - rhs``, or ``expr`` (meaning ``expr = 0``), as a polynomial."""
    if any(op in text for op in ("==", "<", ">", "!")):
        raise ExprError("comparisons are not supported; write 'expr' or 'lhs = rhs'")
    sides = text.split("=")
    if len(sides) > 2:
        raise ExprError("more than one '=' in an equation")
    poly = parse_expression(sides[0], symbols)
    if len(sides) == 2:
        poly = poly - parse_expression(sides[1], symbols)
    if poly.is_constant():
        raise ExprError("the equation does not depend on any variable")
    return poly


def parse_expression(text: str, symbols: Symbols) -> Poly:
    """An expression (no ``=``) as a polynomial in the coordinates of ``symbols``."""
    if len(text) > MAX_TEXT:
        raise ExprError(f"text too long ({len(text)} characters, at most {MAX_TEXT})")
    if not text.strip():
        raise ExprError("empty expression")
    try:
        tree = ast.parse(text.strip().replace("^", "**"), mode="eval")
    except SyntaxError as err:
        raise ExprError(f"invalid syntax at column {err.offset}: {err.msg}") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExprError("expression too complex") from None
    _check_nodes(tree)
    poly = _Builder(symbols).poly(tree.body)
    if not all(math.isfinite(c) for c in poly.terms.values()):
        raise ExprError("a coefficient overflows (is not finite)")
    if poly.degree > MAX_DEGREE:
        raise ExprError(f"degree {poly.degree} too high (at most {MAX_DEGREE})")
    return poly


def _check_nodes(tree: ast.AST) -> None:
    """Reject unsupported nodes, too many leaves and too deep nesting (iteratively)."""
    leaves = 0
    stack: list[tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, _NODES):
            raise ExprError(f"unsupported syntax: {type(node).__name__}")
        if isinstance(node, ast.Constant) and (
            isinstance(node.value, bool) or not isinstance(node.value, int | float)
        ):
            raise ExprError(f"unsupported constant {node.value!r}")
        if isinstance(node, ast.Call):
            _check_call(node)
        leaves += isinstance(node, ast.Constant | ast.Name)
        if leaves > MAX_LEAVES:
            raise ExprError(f"too many terms (more than {MAX_LEAVES} numbers and names)")
        for child in ast.iter_child_nodes(node):
            # A chain of + - (or of *) is one level: a long sum is not deep nesting.
            same_chain = (
                isinstance(node, ast.BinOp) and isinstance(child, ast.BinOp)
                and _chain(node.op) == _chain(child.op) is not None
            )
            child_depth = depth if same_chain else depth + 1
            if child_depth > MAX_DEPTH:
                raise ExprError(f"nesting too deep (more than {MAX_DEPTH} levels)")
            stack.append((child, child_depth))


def _chain(op: ast.operator) -> str | None:
    """The associative chain an operator belongs to (``+``/``-`` or ``*``)."""
    if isinstance(op, ast.Add | ast.Sub):
        return "sum"
    return "product" if isinstance(op, ast.Mult) else None


def _check_call(node: ast.Call) -> None:
    """A call must be ``cos(arg)`` or ``sin(arg)``."""
    if not isinstance(node.func, ast.Name):
        raise ExprError("unsupported function call")
    if node.func.id not in FUNCTIONS:
        raise ExprError(f"unsupported function '{node.func.id}' (only cos and sin)")
    if node.keywords or len(node.args) != 1:
        raise ExprError(f"{node.func.id}() takes exactly one argument")


def _number(value: float) -> float:
    """A finite float, or an error."""
    try:
        value = float(value)
    except OverflowError:
        raise ExprError("number too large") from None
    if not math.isfinite(value):
        raise ExprError("number is not finite")
    return value


def _snap(value: float) -> float:
    """cos/sin of a constant with -1, 0, 1 made exact (so sin(t + pi/2) is cos(t))."""
    for exact in (-1.0, 0.0, 1.0):
        if abs(value - exact) < 1e-15:
            return exact
    return value


def _mul(a: Poly, b: Poly) -> Poly:
    """Product with the term limit enforced before and after expanding."""
    if len(a) * len(b) > 50 * MAX_TERMS:
        raise ExprError(f"too many terms after expansion (more than {MAX_TERMS})")
    result = a * b
    if len(result) > MAX_TERMS:
        raise ExprError(f"too many terms after expansion (more than {MAX_TERMS})")
    return result


class _Builder:
    """Turns a checked AST into a polynomial."""

    def __init__(self, symbols: Symbols):
        """A builder over the coordinates of ``symbols``."""
        self.symbols = symbols

    def poly(self, node: ast.expr) -> Poly:
        """The polynomial of a node."""
        if isinstance(node, ast.Constant):
            return Poly.const(_number(node.value))
        if isinstance(node, ast.Name):
            return self._name(node.id)
        if isinstance(node, ast.UnaryOp):
            inner = self.poly(node.operand)
            return -inner if isinstance(node.op, ast.USub) else inner
        if isinstance(node, ast.Call):
            cos, sin = self._trig(node.args[0])
            return cos if node.func.id == "cos" else sin
        return self._binop(node)

    def _name(self, name: str) -> Poly:
        """A variable name (a real) or the constant pi."""
        if name == "pi":
            return Poly.const(math.pi)
        if name in self.symbols.reals:
            return Poly.var(self.symbols.reals[name])
        if name in self.symbols.angles:
            raise ExprError(f"angle '{name}' may only appear inside cos() or sin()")
        if name in FUNCTIONS:
            raise ExprError(f"'{name}' is a function: write {name}(...)")
        raise ExprError(f"unknown name '{name}'")

    def _binop(self, node: ast.BinOp) -> Poly:
        """``+ - * / **`` on polynomials."""
        if isinstance(node.op, ast.Pow):
            return self._pow(node)
        left, right = self.poly(node.left), self.poly(node.right)
        if isinstance(node.op, ast.Add):
            return left + right
        if isinstance(node.op, ast.Sub):
            return left - right
        if isinstance(node.op, ast.Mult):
            return _mul(left, right)
        if not right.is_constant():
            raise ExprError("division by a non-constant expression")
        if right.constant_value() == 0.0:
            raise ExprError("division by zero")
        return left * (1.0 / right.constant_value())

    def _pow(self, node: ast.BinOp) -> Poly:
        """``base ** exponent``: small integer exponents, or a constant base."""
        base, exponent = self.poly(node.left), self.poly(node.right)
        if not exponent.is_constant():
            raise ExprError("the exponent must be a constant")
        e = exponent.constant_value()
        if base.is_constant():
            try:
                value = base.constant_value() ** e
            except (OverflowError, ZeroDivisionError):
                raise ExprError("constant power out of range") from None
            if isinstance(value, complex):
                raise ExprError("constant power is not real")
            return Poly.const(_number(value))
        if e != int(e) or not 0 <= e <= MAX_POWER:
            raise ExprError(f"exponent must be an integer in [0, {MAX_POWER}], got {e:g}")
        result = Poly.const(1.0)
        for _ in range(int(e)):
            result = _mul(result, base)
        return result

    def _trig(self, arg: ast.expr) -> tuple[Poly, Poly]:
        """(cos, sin) of ``sum_t k_t t + c`` as polynomials in the (cos, sin) coordinates."""
        coeffs, const = self._angle_form(arg)
        re, im = Poly.const(_snap(math.cos(const))), Poly.const(_snap(math.sin(const)))
        for name, k in coeffs.items():
            if k != int(k):
                raise ExprError(f"coefficient of angle '{name}' must be an integer, got {k:g}")
            if abs(k) > MAX_POWER:
                raise ExprError(f"multiple of angle '{name}' too large (|{k:g}| > {MAX_POWER})")
            ci, si = self.symbols.angles[name]
            c, s = Poly.var(ci), Poly.var(si) * (1.0 if k > 0 else -1.0)
            for _ in range(abs(int(k))):
                re, im = _mul(re, c) - _mul(im, s), _mul(re, s) + _mul(im, c)
        return re, im

    def _angle_form(self, node: ast.expr) -> tuple[dict[str, float], float]:
        """An affine combination of angles: ({angle: coefficient}, constant)."""
        if isinstance(node, ast.Name) and node.id in self.symbols.angles:
            return {node.id: 1.0}, 0.0
        if isinstance(node, ast.Name) and node.id in self.symbols.reals:
            raise ExprError(f"cos/sin of a non-angle variable '{node.id}'")
        if isinstance(node, ast.UnaryOp):
            coeffs, const = self._angle_form(node.operand)
            sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
            return {t: sign * k for t, k in coeffs.items()}, sign * const
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub):
            lc, lk = self._angle_form(node.left)
            rc, rk = self._angle_form(node.right)
            sign = -1.0 if isinstance(node.op, ast.Sub) else 1.0
            coeffs = dict(lc)
            for t, k in rc.items():
                coeffs[t] = coeffs.get(t, 0.0) + sign * k
            return {t: k for t, k in coeffs.items() if k != 0.0}, lk + sign * rk
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult | ast.Div):
            lc, lk = self._angle_form(node.left)
            rc, rk = self._angle_form(node.right)
            if isinstance(node.op, ast.Div):
                if rc:
                    raise ExprError("division by a non-constant expression")
                if rk == 0.0:
                    raise ExprError("division by zero")
                rk = 1.0 / rk
            if lc and rc:
                raise ExprError("product of angles inside cos/sin")
            coeffs, factor = (lc, rk) if lc else (rc, lk)
            return {t: k * factor for t, k in coeffs.items() if k * factor != 0.0}, lk * rk
        if isinstance(node, ast.Call):
            raise ExprError("cos/sin inside cos/sin is not supported")
        value = self.poly(node)
        if not value.is_constant():
            raise ExprError("the argument of cos/sin must be an integer combination of angles "
                            "plus a constant")
        return {}, value.constant_value()
