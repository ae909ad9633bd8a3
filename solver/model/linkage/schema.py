"""The linkage JSON format (``"format": "linkage"``): pydantic models and their checks."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from solver.model.expr import ExprError, Symbols, parse_expression
from solver.model.mechanism import ANGLE_TOLERANCE, MechanismError

GROUND = "ground"
COORDINATES = ("x", "y", "phi")
NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"


def _number(value: object) -> float:
    """A number given as a JSON number or as a constant expression such as ``"pi/2"``."""
    if isinstance(value, bool):
        raise ValueError("a number, not a boolean")
    if isinstance(value, int | float):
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


Number = Annotated[float, BeforeValidator(_number)]
Vector = tuple[Number, Number]
Name = Annotated[str, Field(pattern=NAME, max_length=28)]
PointRef = Name | Vector


class Body(BaseModel):
    """A rigid body: a name and named points in its own frame."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Name
    points: dict[Name, Vector] = Field(default_factory=dict, max_length=64)


class Joint(BaseModel):
    """A joint between two bodies: revolute ``R`` or prismatic ``P``.

    ``at`` gives the joint's point on each body (a point name or coordinates in that body's
    frame). A ``P`` joint slides along ``axis`` (in the first body's frame) and keeps the two
    frames parallel; its variable is the distance along the unit axis.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Name
    type: Literal["R", "P"]
    bodies: tuple[Name, Name]
    at: tuple[PointRef, PointRef] = ((0.0, 0.0), (0.0, 0.0))
    axis: Vector | None = None
    actuated: bool = False
    range: tuple[Number, Number] | None = None
    value: Number | None = None
    unit: Literal["rad", "deg"] = "rad"

    @model_validator(mode="after")
    def _check(self) -> Joint:
        """Axis only on P (and non-zero), degrees only on R, angles inside [-pi, pi]."""
        if self.type == "P":
            if self.axis is None:
                raise MechanismError("axis", "a prismatic joint needs an axis")
            if math.hypot(*self.axis) < 1e-12:
                raise MechanismError("axis", "the axis has zero length")
            if self.unit == "deg":
                raise MechanismError("unit", "a prismatic joint's variable is a length")
            if self.range is None and self.value is None:
                raise MechanismError("range", "a prismatic joint needs a range (its lengths) "
                                              "or a value")
        elif self.axis is not None:
            raise MechanismError("axis", "only a prismatic joint has an axis")
        if self.range is not None and self.value is not None:
            raise MechanismError("value", "give either a range or a value, not both")
        _check_range("range", self.range)
        if self.type == "R":
            _check_angles("range", self.range or (), self.unit)
            _check_angles("value", () if self.value is None else (self.value,), self.unit)
        return self

    def radians(self, value: float) -> float:
        """A range bound or value of this joint in the model's unit (radians for degrees)."""
        return math.radians(value) if self.unit == "deg" else value


class Output(BaseModel):
    """What the mechanism outputs: coordinates of a body's pose (or of a point on it), or
    the variables of named joints.

    ``coordinates`` defaults to ``x, y`` for a point and ``x, y, phi`` for a body's frame;
    ``ranges`` and ``values`` (a section) may be given per coordinate, ``unit`` is phi's.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    body: Name | None = None
    point: PointRef | None = None
    coordinates: list[Literal["x", "y", "phi"]] | None = None
    joints: list[Name] = Field(default_factory=list, max_length=16)
    ranges: dict[Literal["x", "y", "phi"], tuple[Number, Number]] = Field(default_factory=dict)
    values: dict[Literal["x", "y", "phi"], Number] = Field(default_factory=dict)
    unit: Literal["rad", "deg"] = "rad"

    @model_validator(mode="after")
    def _check(self) -> Output:
        """Either a body or joints; coordinates unique; phi in [-pi, pi]."""
        if (self.body is None) == (not self.joints):
            raise MechanismError("body", "name either a body (its pose or a point on it) or "
                                         "output joints")
        if self.body is None and (self.point or self.coordinates or self.ranges or self.values):
            raise MechanismError("joints", "point, coordinates, ranges and values belong to "
                                           "a body output")
        coordinates = self.chosen()
        if len(set(coordinates)) != len(coordinates) or not coordinates and self.body:
            raise MechanismError("coordinates", "give distinct coordinates, at least one")
        for name in (*self.ranges, *self.values):
            if name not in coordinates:
                raise MechanismError(f"{'ranges' if name in self.ranges else 'values'}.{name}",
                                     f"'{name}' is not an output coordinate")
            if name in self.ranges and name in self.values:
                raise MechanismError(f"values.{name}", "give either a range or a value")
        for name, bounds in self.ranges.items():
            _check_range(f"ranges.{name}", bounds)
        _check_angles("ranges.phi", self.ranges.get("phi", ()), self.unit)
        _check_angles("values.phi", () if "phi" not in self.values else (self.values["phi"],),
                      self.unit)
        return self

    def chosen(self) -> tuple[str, ...]:
        """The output coordinates of a body output, in x, y, phi order."""
        if self.body is None:
            return ()
        if self.coordinates is not None:
            return tuple(self.coordinates)
        return ("x", "y") if self.point is not None else COORDINATES

    def radians(self, value: float) -> float:
        """An angle of phi in radians."""
        return math.radians(value) if self.unit == "deg" else value


class Linkage(BaseModel):
    """A planar linkage: bodies (one named ``ground``), joints, actuators and the output."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: Literal["linkage"]
    name: str = Field(default="linkage", max_length=200)
    description: str = Field(default="", max_length=5000)
    space: Literal["plane"] = "plane"
    bodies: list[Body] = Field(min_length=2, max_length=32)
    joints: list[Joint] = Field(min_length=1, max_length=48)
    output: Output

    @model_validator(mode="after")
    def _check(self) -> Linkage:
        """Unique names, a ground, joints between known bodies and points, known outputs."""
        bodies = _unique("bodies", [b.name for b in self.bodies])
        if GROUND not in bodies:
            raise MechanismError("bodies", f"one body must be named '{GROUND}' (the fixed one)")
        joints = _unique("joints", [j.name for j in self.joints])
        for i, joint in enumerate(self.joints):
            for k, body in enumerate(joint.bodies):
                if body not in bodies:
                    raise MechanismError(f"joints[{i}].bodies[{k}]", f"unknown body '{body}'")
            if joint.bodies[0] == joint.bodies[1]:
                raise MechanismError(f"joints[{i}].bodies", "a joint needs two different bodies")
            for k, ref in enumerate(joint.at):
                self.point(joint.bodies[k], ref, f"joints[{i}].at[{k}]")
        out = self.output
        if out.body is not None:
            if out.body not in bodies:
                raise MechanismError("output.body", f"unknown body '{out.body}'")
            if out.body == GROUND:
                raise MechanismError("output.body", "the ground does not move")
            if out.point is not None:
                self.point(out.body, out.point, "output.point")
        for k, name in enumerate(out.joints):
            if name not in joints:
                raise MechanismError(f"output.joints[{k}]", f"unknown joint '{name}'")
            if self.joints[joints[name]].actuated:
                raise MechanismError(f"output.joints[{k}]", f"joint '{name}' is actuated "
                                     "(an input); an output is a different joint")
        return self

    def point(self, body: str, ref: str | tuple[float, float], field: str) -> tuple[float, float]:
        """Coordinates (in ``body``'s frame) of a point reference; MechanismError if unknown."""
        if not isinstance(ref, str):
            return ref
        points = next(b.points for b in self.bodies if b.name == body)
        if ref not in points:
            raise MechanismError(field, f"body '{body}' has no point '{ref}' "
                                        f"(its points: {', '.join(points) or 'none'})")
        return points[ref]


def _unique(field: str, names: list[str]) -> dict[str, int]:
    """Index of each name; MechanismError naming the second use of a name."""
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise MechanismError(f"{field}[{i}].name", f"duplicate name '{name}' "
                                                       f"(also {field}[{seen[name]}])")
        seen[name] = i
    return seen


def _check_range(field: str, bounds: tuple[float, float] | None) -> None:
    """A range ``[lo, hi]`` with ``lo < hi`` (a fixed variable takes ``value``)."""
    if bounds is not None and not bounds[0] < bounds[1]:
        raise MechanismError(field, f"need lo < hi, got [{bounds[0]:g}, {bounds[1]:g}] (to fix "
                                    "a variable give \"value\")")


def _check_angles(field: str, values: tuple[float, ...], unit: str) -> None:
    """Angles (in ``unit``) inside [-pi, pi], a range not inverted or empty."""
    rad = [math.radians(v) if unit == "deg" else v for v in values]
    if any(abs(v) > math.pi + ANGLE_TOLERANCE for v in rad):
        raise MechanismError(field, "an angle must lie inside [-pi, pi] (-180 to 180 degrees)")
