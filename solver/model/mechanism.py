"""The mechanism JSON format: pydantic v2 models, validation, and ``load_mechanism``."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from solver.model.expr import RESERVED, ExprError, Symbols, parse_equation, parse_expression

MAX_FILE_BYTES = 1_000_000
ANGLE_TOLERANCE = 1e-9
TWO_PI = 2.0 * math.pi
MAX_REAL = 1e6  # |bound| of a real variable: beyond it the LP relaxations lose their precision
ROLES = ("output", "input", "passive")
BRANCH = "|"  # a pydantic loc part starting with it is a union's branch tag, not a field


def constant(value: object) -> float:
    """A finite number given as a JSON number or as a constant expression such as ``"pi/2"``;
    ValueError for anything else (NaN, ±Infinity, an integer too large for a float)."""
    if isinstance(value, bool):
        raise ValueError("a number, not a boolean")
    if isinstance(value, int | float):
        if not abs(value) <= sys.float_info.max:  # NaN, ±Infinity, or an int beyond the floats
            raise ValueError("the number must be finite (not NaN, ±Infinity or beyond "
                             "±1.8e308)")
        return float(value)
    if not isinstance(value, str):
        raise ValueError("a number or a constant expression such as \"pi/2\"")
    try:
        poly = parse_expression(value, Symbols({}, {}))
    except ExprError as err:
        raise ValueError(f"{value!r}: {err}") from None
    if not poly.is_constant():
        raise ValueError(f"{value!r} is not a constant")
    return poly.constant_value()


Number = Annotated[float, BeforeValidator(constant)]
"""A float given as a JSON number or a constant expression (``"pi/2"``, ``"3**0.5/2"``)."""


class MechanismError(ValueError):
    """A user error in a mechanism: ``field`` is its path, ``message`` says what is wrong."""

    def __init__(self, field: str, message: str):
        """An error in ``field`` saying ``message``."""
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message

    def __reduce__(self):
        """Pickle by (field, message), so the error crosses process boundaries intact."""
        return type(self), (self.field, self.message)


class Variable(BaseModel):
    """One coordinate: a real with a finite range, or an angle (full circle or a joint limit).

    ``value`` fixes the variable (a degenerate ``range`` is rejected as empty).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=32)
    kind: Literal["real", "angle"]
    range: tuple[Number, Number] | None = None
    role: Literal["input", "output", "passive"] | None = None
    value: Number | None = None

    @field_validator("name")
    @classmethod
    def _not_reserved(cls, name: str) -> str:
        """Names of functions, constants and keywords are not variable names."""
        if name in RESERVED:
            raise ValueError(f"'{name}' is reserved")
        return name

    @model_validator(mode="after")
    def _check_range(self) -> Variable:
        """Non-empty ranges (numbers are finite already); angle ranges at most one turn; reals
        bounded."""
        if self.value is not None:
            if self.range is not None:
                raise MechanismError("value", "give either a range or a value, not both")
            if self.kind == "angle" and abs(self.value) > math.pi + ANGLE_TOLERANCE:
                raise MechanismError("value", "an angle value must be in [-pi, pi]")
            if abs(self.value) > MAX_REAL:
                raise MechanismError("value", f"|value| is at most {MAX_REAL:g}")
            return self
        if self.range is None:
            if self.kind == "real":
                raise MechanismError("range", "a real variable needs a finite range [lo, hi]")
            return self
        lo, hi = self.range
        if lo > hi:
            raise MechanismError("range", f"inverted range [{lo:g}, {hi:g}]")
        if max(abs(lo), abs(hi)) > MAX_REAL:
            raise MechanismError("range", f"range [{lo:g}, {hi:g}]: |bound| is at most "
                                          f"{MAX_REAL:g}")
        if lo == hi:
            raise MechanismError("range", f"empty range [{lo:g}, {hi:g}]; to fix a variable "
                                          "give \"value\" instead")
        if self.kind == "angle" and (lo < -TWO_PI - ANGLE_TOLERANCE
                                     or hi > TWO_PI + ANGLE_TOLERANCE
                                     or hi - lo > TWO_PI + ANGLE_TOLERANCE):
            raise MechanismError("range", "an angle range is at most one turn (hi - lo <= "
                                          "2 pi) inside [-2 pi, 2 pi], e.g. [2.5, 3.8] across pi")
        return self

    @property
    def bounds(self) -> tuple[float, float]:
        """The range of the variable: [-pi, pi] for a free angle; an angle range inside
        [-pi, pi] up to the tolerance is clipped to it, one across ±pi kept as given."""
        if self.value is not None:
            return self.value, self.value
        if self.range is None:
            return -math.pi, math.pi
        lo, hi = self.range
        if self.kind == "angle" and lo >= -math.pi - ANGLE_TOLERANCE and (
                hi <= math.pi + ANGLE_TOLERANCE):
            return max(lo, -math.pi), min(hi, math.pi)
        return lo, hi


class VelocitySpec(BaseModel):
    """An explicit velocity matrix: ``rows[i][j]`` is the entry of column ``columns[j]``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    columns: list[str] = Field(max_length=128)
    rows: list[list[str]] = Field(max_length=128)


class Mechanism(BaseModel):
    """A mechanism: variables, loop equations, and optionally an explicit velocity matrix."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(default="mechanism", max_length=200)
    description: str = Field(default="", max_length=5000)
    variables: list[Variable] = Field(max_length=64)
    equations: list[str] = Field(max_length=64)
    velocity: VelocitySpec | None = None

    @field_validator("variables", "equations")
    @classmethod
    def _not_empty(cls, items: list) -> list:
        """At least one variable and one equation."""
        if not items:
            raise ValueError("the list is empty")
        return items

    @model_validator(mode="after")
    def _check(self) -> Mechanism:
        """Unique names, roles that add up, parseable equations and velocity entries."""
        seen: dict[str, int] = {}
        for i, var in enumerate(self.variables):
            if var.name in seen:
                raise MechanismError(f"variables[{i}].name", f"duplicate name '{var.name}' "
                                     f"(also variables[{seen[var.name]}])")
            seen[var.name] = i
        self._check_roles()
        symbols = self.symbols()
        for i, text in enumerate(self.equations):
            _parse(f"equations[{i}]", parse_equation, text, symbols)
        if self.velocity is not None:
            self._check_velocity(symbols)
        return self

    def _check_roles(self) -> None:
        """#inputs = #outputs = n >= 1 and N + n role-carrying variables, or no roles at all."""
        counts = {role: sum(v.role == role for v in self.variables) for role in ROLES}
        if not any(counts.values()):
            return
        n_in, n_out = counts["input"], counts["output"]
        if n_in != n_out or n_in == 0:
            raise MechanismError("variables", f"roles do not add up: {n_in} inputs and {n_out} "
                                 "outputs (need equal numbers, at least one)")
        N, n = len(self.equations), n_in
        carrying = sum(counts.values())
        if carrying != N + n:
            raise MechanismError("variables", f"roles do not add up: N = {N} equations and "
                                 f"n = {n} need N + n = {N + n} variables with a role, "
                                 f"got {carrying} (outputs + inputs + {N - n} passives)")

    def _check_velocity(self, symbols: Symbols) -> None:
        """The explicit velocity matrix is N x (N + n) over exactly the role-carrying variables."""
        vel = self.velocity
        carrying = [v.name for v in self.variables if v.role is not None]
        if not carrying:
            raise MechanismError("velocity", "an explicit velocity matrix needs roles")
        if len(set(vel.columns)) != len(vel.columns) or set(vel.columns) != set(carrying):
            raise MechanismError("velocity.columns", "the columns must be exactly the variables "
                                 f"with a role, once each: {sorted(carrying)}")
        if len(vel.rows) != len(self.equations):
            raise MechanismError("velocity.rows", f"{len(vel.rows)} rows, need one per equation "
                                 f"({len(self.equations)})")
        for i, row in enumerate(vel.rows):
            if len(row) != len(vel.columns):
                raise MechanismError(f"velocity.rows[{i}]", f"{len(row)} entries, need "
                                     f"{len(vel.columns)} (one per column)")
            for j, text in enumerate(row):
                _parse(f"velocity.rows[{i}][{j}]", parse_expression, text, symbols)

    def qnames(self) -> tuple[str, ...]:
        """Coordinate names in q order: a real by name, an angle t as cos(t), sin(t)."""
        names: list[str] = []
        for var in self.variables:
            names += [var.name] if var.kind == "real" else [f"cos({var.name})", f"sin({var.name})"]
        return tuple(names)

    def symbols(self) -> Symbols:
        """Where each variable sits in q (for the expression parser)."""
        reals: dict[str, int] = {}
        angles: dict[str, tuple[int, int]] = {}
        k = 0
        for var in self.variables:
            if var.kind == "real":
                reals[var.name] = k
                k += 1
            else:
                angles[var.name] = (k, k + 1)
                k += 2
        return Symbols(reals, angles)


def _parse(field: str, parser, text: str, symbols: Symbols):
    """Run an expression parser, turning its errors into a MechanismError for ``field``."""
    try:
        return parser(text, symbols)
    except ExprError as err:
        raise MechanismError(field, str(err)) from None


def _path(loc: tuple, field: str = "") -> str:
    """A pydantic location plus a sub-field as ``variables[2].range`` (union branch tags
    left out)."""
    path = ""
    for part in (*loc, *([field] if field else [])):
        if str(part).startswith(BRANCH):
            continue
        if isinstance(part, int):
            path += f"[{part}]"
        elif str(part).startswith("["):
            path += str(part)
        else:
            path += f".{part}" if path else str(part)
    return path or "document"


def validation_error(err: ValidationError) -> MechanismError:
    """The first error of a pydantic ValidationError as a MechanismError with its path."""
    errors = err.errors()
    first = errors[0]
    cause = first.get("ctx", {}).get("error")
    if isinstance(cause, MechanismError):
        field, message = _path(first["loc"], cause.field), cause.message
    else:
        field, message = _path(first["loc"]), first["msg"].removeprefix("Value error, ")
    if len(errors) > 1:
        message += f" (and {len(errors) - 1} more error(s))"
    return MechanismError(field, message)


def load_mechanism(source: str | Path | dict[str, Any]) -> Mechanism:
    """Read (a path) or take (a dict) a mechanism and validate it; raises MechanismError.

    A document with ``"format": "linkage"`` is first derived into the equation format.
    """
    if isinstance(source, dict):
        data = source
    else:
        path = Path(source)
        try:
            if path.stat().st_size > MAX_FILE_BYTES:
                raise MechanismError("file", f"{path} is larger than {MAX_FILE_BYTES} bytes")
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise MechanismError("file", f"cannot read {path}: {err}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise MechanismError("json", f"invalid JSON at line {err.lineno} column "
                                 f"{err.colno}: {err.msg}") from None
        except RecursionError:
            raise MechanismError("json", "JSON nested too deeply") from None
    if not isinstance(data, dict):
        raise MechanismError("document", "a mechanism must be a JSON object")
    kind = data.get("format", "equations")
    if kind == "linkage":
        # Imported here: the linkage compiler builds on this module and on compile.py.
        from solver.model.linkage import derive

        data = derive(data)
    elif kind == "equations":
        data = {key: value for key, value in data.items() if key != "format"}
    else:
        raise MechanismError("format", f"unknown format {kind!r} (\"equations\", the default, "
                                       "or \"linkage\")")
    try:
        return Mechanism.model_validate(data)
    except ValidationError as err:
        raise validation_error(err) from None
