"""The linkage JSON format (``"format": "linkage"``): pydantic models and their checks."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    Tag,
    model_validator,
)

from solver.model.mechanism import ANGLE_TOLERANCE, BRANCH, TWO_PI, MechanismError, Number

GROUND = "ground"
PLANE_COORDINATES = ("x", "y", "phi")
SPACE_COORDINATES = ("x", "y", "z", "roll", "pitch", "yaw")
ANGLE_COORDINATES = ("phi", "roll", "pitch", "yaw")
Coordinate = Literal["x", "y", "z", "phi", "roll", "pitch", "yaw"]
DIMENSION = {"plane": 2, "3d": 3, "sphere": 3}
LEGS = ("S-P-S", "U-P-S", "R-P-S")
"""Variable-length legs: one entry for a whole leg, its length the variable (3d only)."""
JOINT_TYPES = {"plane": ("R", "P"), "3d": ("R", "P", "S", "U", "C", *LEGS), "sphere": ("R",)}
NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"


def _vector_kind(value: object) -> str:
    """Which branch of a vector ``value`` is: 2 coordinates, or 3 (also for anything else)."""
    return f"{BRANCH}2" if isinstance(value, list | tuple) and len(value) == 2 else f"{BRANCH}3"


Vector = Annotated[Annotated[tuple[Number, Number], Tag(f"{BRANCH}2")]
                   | Annotated[tuple[Number, Number, Number], Tag(f"{BRANCH}3")],
                   Discriminator(_vector_kind)]
"""Coordinates in the plane or in space (the space's dimension is checked by the Linkage);
errors are located at the coordinate."""
Name = Annotated[str, Field(pattern=NAME, max_length=26)]


def _point_kind(value: object) -> str:
    """Which branch of a point reference ``value`` is: a point's name or coordinates."""
    return f"{BRANCH}name" if isinstance(value, str) else f"{BRANCH}coordinates"


PointRef = Annotated[Annotated[Name, Tag(f"{BRANCH}name")]
                     | Annotated[Vector, Tag(f"{BRANCH}coordinates")], Discriminator(_point_kind)]
"""A point's name on the body, or its coordinates (errors are located at the reference)."""


class Body(BaseModel):
    """A rigid body: a name and named points in its own frame."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Name
    points: dict[Name, Vector] = Field(default_factory=dict, max_length=64)


class Joint(BaseModel):
    """A joint between two bodies: revolute ``R``, prismatic ``P``; in 3d also spherical
    ``S``, universal ``U`` and cylindrical ``C``.

    ``at`` gives the joint's point on each body (a point name or coordinates in that body's
    frame; by default the origins). A ``P`` joint slides along ``axis`` (in the first body's
    frame) and keeps the two frames parallel; its variable is the distance along the unit
    axis. An ``R`` joint turns the second body's frame by its angle about ``axis`` (3d and
    sphere; the plane's normal in the plane): at angle 0 the two frames are parallel. ``C``
    turns and slides along ``axis`` (the range is its length's); ``U`` turns about ``axis``
    (first body's frame), then about ``axis2`` (second body's frame).

    A leg ``S-P-S``, ``U-P-S`` or ``R-P-S`` is a whole chain in one entry: its first joint on
    the first body at ``at[0]``, its ball on the second body at ``at[1]``, its length (the
    distance of the two points, positive) the variable; an ``R-P-S`` leg's ``axis`` is its
    revolute axis (first body's frame), which the leg stays perpendicular to.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Name
    type: Literal["R", "P", "S", "U", "C", "S-P-S", "U-P-S", "R-P-S"]
    bodies: tuple[Name, Name]
    at: tuple[PointRef | None, PointRef | None] | None = None
    axis: Vector | None = None
    axis2: Vector | None = None
    actuated: StrictBool = False  # true or false, not 1 or "yes"
    range: tuple[Number, Number] | None = None
    value: Number | None = None
    unit: Literal["rad", "deg"] = "rad"

    @model_validator(mode="after")
    def _check(self) -> Joint:
        """Axis only on P (and non-zero), degrees only on R, angles inside [-pi, pi]."""
        for name, axis in (("axis", self.axis), ("axis2", self.axis2)):
            if axis is not None and math.hypot(*axis) < 1e-12:
                raise MechanismError(name, "the axis has zero length")
        if (self.axis2 is None) != (self.type != "U"):
            raise MechanismError("axis2", "a universal joint, and only it, has a second axis")
        if self.type in ("P", "C", "U", "R-P-S") and self.axis is None:
            raise MechanismError("axis", f"{_a(self.type)} {self.type} "
                                 f"{'leg' if self.type in LEGS else 'joint'} needs an axis")
        if self.type in ("S-P-S", "U-P-S") and self.axis is not None:
            raise MechanismError("axis", f"{_a(self.type)} {self.type} leg has no axis (its "
                                 "equation is its length's; only an R-P-S leg has one, its "
                                 "revolute axis)")
        if self.type in LEGS:
            self._check_leg()
        if self.type in ("P", "C"):
            if self.unit == "deg":
                raise MechanismError("unit", f"a {self.type} joint's range is a length")
            if self.range is None and self.value is None:
                raise MechanismError("range", f"a {self.type} joint needs a range (its "
                                              "lengths) or a value")
        if self.type == "U" and (self.range or self.value is not None or self.actuated):
            raise MechanismError("type", "a universal joint has no range, value or actuator")
        if self.type == "S" and (self.axis or self.range or self.value is not None
                                 or self.actuated):
            raise MechanismError("type", "a spherical joint has no axis, range, value or "
                                         "actuator (its orientation is the child's roll, "
                                         "pitch, yaw)")
        if self.range is not None and self.value is not None:
            raise MechanismError("value", "give either a range or a value, not both")
        _check_range("range", self.range)
        if self.type == "R":
            _check_angles("range", self.range or (), self.unit)
            _check_angles("value", () if self.value is None else (self.value,), self.unit)
        return self

    def _check_leg(self) -> None:
        """A leg's lengths: a range or a value, positive (at length 0 the direction of the leg,
        hence its joint angles, is not defined)."""
        if self.unit == "deg":
            raise MechanismError("unit", f"{_a(self.type)} {self.type} leg's range is a length")
        if self.range is None and self.value is None:
            raise MechanismError("range", f"{_a(self.type)} {self.type} leg needs a range "
                                          "(its lengths) or a value")
        if self.range is not None and self.value is None and self.range[0] <= 0:
            raise MechanismError("range", f"a leg's length is positive, got [{self.range[0]:g}, "
                                          f"{self.range[1]:g}]: at length 0 its direction is "
                                          "not defined")
        if self.value is not None and self.value <= 0:
            raise MechanismError("value", f"a leg's length is positive, got {self.value:g}")

    def radians(self, value: float) -> float:
        """A range bound or value of this joint in the model's unit (radians for degrees)."""
        return math.radians(value) if self.unit == "deg" else value


class Output(BaseModel):
    """What the mechanism outputs: coordinates of a body's pose (or of a point on it), or
    the variables of named joints.

    In the plane ``coordinates`` defaults to ``x, y`` for a point and ``x, y, phi`` for a
    body's frame; in 3d they are chosen among ``x, y, z, roll, pitch, yaw``. ``ranges`` and
    ``values`` (a section) may be given per coordinate, ``unit`` is that of the angles.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    body: Name | None = None
    point: PointRef | None = None
    coordinates: list[Coordinate] | None = None
    joints: list[Name] = Field(default_factory=list, max_length=16)
    ranges: dict[Coordinate, tuple[Number, Number]] = Field(default_factory=dict)
    values: dict[Coordinate, Number] = Field(default_factory=dict)
    unit: Literal["rad", "deg"] = "rad"

    @model_validator(mode="after")
    def _check(self) -> Output:
        """Either a body or joints; coordinates unique; angles in [-pi, pi]."""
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
        for name in ANGLE_COORDINATES:
            _check_angles(f"ranges.{name}", self.ranges.get(name, ()), self.unit)
            _check_angles(f"values.{name}", () if name not in self.values
                          else (self.values[name],), self.unit)
        return self

    def chosen(self) -> tuple[str, ...]:
        """The output coordinates of a body output, in x, y, phi order."""
        if self.body is None:
            return ()
        if self.coordinates is not None:
            return tuple(self.coordinates)
        return ("x", "y") if self.point is not None else PLANE_COORDINATES

    def radians(self, value: float) -> float:
        """An output angle in radians."""
        return math.radians(value) if self.unit == "deg" else value


class Linkage(BaseModel):
    """A linkage: bodies (one named ``ground``), joints, actuators and the output, in the
    plane, in space (``3d``) or on a sphere (bodies turning about the origin)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: Literal["linkage"]
    name: str = Field(default="linkage", max_length=200)
    description: str = Field(default="", max_length=5000)
    space: Literal["plane", "3d", "sphere"] = "plane"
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
        self._check_space()
        for i, joint in enumerate(self.joints):
            for k, body in enumerate(joint.bodies):
                if body not in bodies:
                    raise MechanismError(f"joints[{i}].bodies[{k}]", f"unknown body '{body}'")
            if joint.bodies[0] == joint.bodies[1]:
                raise MechanismError(f"joints[{i}].bodies", "a joint needs two different bodies")
            for k, ref in enumerate(joint.at or (None, None)):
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
            if self.joints[joints[name]].type in ("S", "U"):
                raise MechanismError(f"output.joints[{k}]", f"joint '{name}' has no single "
                                     "variable (an output joint is R, P, C or a leg)")
            if self.joints[joints[name]].actuated:
                raise MechanismError(f"output.joints[{k}]", f"joint '{name}' is actuated "
                                     "(an input); an output is a different joint")
        return self

    def _check_space(self) -> None:
        """Vectors of the space's dimension; joint types and outputs the space allows."""
        dim = DIMENSION[self.space]
        for i, body in enumerate(self.bodies):
            for name, v in body.points.items():
                _check_dimension(f"bodies[{i}].points.{name}", v, dim)
        for i, joint in enumerate(self.joints):
            if self.space == "sphere" and joint.at is not None:
                raise MechanismError(f"joints[{i}].at", "on a sphere a joint has no points "
                                     "(every axis passes through the origin)")
            for k, ref in enumerate(joint.at or ()):
                if isinstance(ref, tuple):
                    _check_dimension(f"joints[{i}].at[{k}]", ref, dim)
            for name in ("axis", "axis2"):
                if getattr(joint, name) is not None:
                    _check_dimension(f"joints[{i}].{name}", getattr(joint, name), dim)
            allowed = JOINT_TYPES[self.space]
            if joint.type not in allowed:
                raise MechanismError(f"joints[{i}].type", f"a {self.space} linkage has joints "
                                     f"{', '.join(allowed)}")
            if joint.type == "R" and (joint.axis is None) != (self.space == "plane"):
                raise MechanismError(f"joints[{i}].axis", "a revolute joint has an axis in 3d "
                                     "and on a sphere, none in the plane (it is the normal)")
        out = self.output
        if isinstance(out.point, tuple):
            _check_dimension("output.point", out.point, dim)
        names = PLANE_COORDINATES if self.space == "plane" else SPACE_COORDINATES
        if self.space == "sphere" and out.body is not None:
            raise MechanismError("output.body", "on a sphere the output is a list of joints")
        if out.body is not None and self.space == "3d" and out.coordinates is None:
            raise MechanismError("output.coordinates", f"choose the output coordinates among "
                                 f"{', '.join(names)}")
        for k, name in enumerate(out.chosen()):
            if name not in names:
                raise MechanismError(f"output.coordinates[{k}]", f"'{name}' is not a "
                                     f"{self.space} coordinate ({', '.join(names)})")

    def point(self, body: str, ref: str | tuple[float, ...] | None,
              field: str) -> tuple[float, ...]:
        """Coordinates (in ``body``'s frame) of a point reference (None: the frame's origin);
        MechanismError if unknown."""
        if ref is None:
            return (0.0,) * DIMENSION[self.space]
        if not isinstance(ref, str):
            return ref
        points = next(b.points for b in self.bodies if b.name == body)
        if ref not in points:
            raise MechanismError(field, f"body '{body}' has no point '{ref}' "
                                        f"(its points: {', '.join(points) or 'none'})")
        return points[ref]


def _a(name: str) -> str:
    """The article before a joint type's name as it is read out ("an R", "an S", "a U")."""
    return "an" if name[0] in "RS" else "a"


def _unique(field: str, names: list[str]) -> dict[str, int]:
    """Index of each name; MechanismError naming the second use of a name."""
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise MechanismError(f"{field}[{i}].name", f"duplicate name '{name}' "
                                                       f"(also {field}[{seen[name]}])")
        seen[name] = i
    return seen


def _check_dimension(field: str, vector: tuple[float, ...], dim: int) -> None:
    """A vector of ``dim`` coordinates."""
    if len(vector) != dim:
        raise MechanismError(field, f"give {dim} coordinates, got {len(vector)}")


def _check_range(field: str, bounds: tuple[float, float] | None) -> None:
    """A range ``[lo, hi]`` with ``lo < hi`` (a fixed variable takes ``value``)."""
    if bounds is not None and not bounds[0] < bounds[1]:
        raise MechanismError(field, f"need lo < hi, got [{bounds[0]:g}, {bounds[1]:g}] (to fix "
                                    "a variable give \"value\")")


def _check_angles(field: str, values: tuple[float, ...], unit: str) -> None:
    """A value (in ``unit``) inside [-pi, pi]; a range of at most one turn inside
    [-2 pi, 2 pi] (so a joint limit may cross ±pi)."""
    rad = [math.radians(v) if unit == "deg" else v for v in values]
    if len(rad) == 1 and abs(rad[0]) > math.pi + ANGLE_TOLERANCE:
        raise MechanismError(field, "an angle value must lie inside [-pi, pi] (-180 to 180 "
                                    "degrees)")
    if len(rad) == 2 and (min(rad) < -TWO_PI - ANGLE_TOLERANCE or max(rad) > TWO_PI
                          + ANGLE_TOLERANCE or rad[1] - rad[0] > TWO_PI + ANGLE_TOLERANCE):
        raise MechanismError(field, "an angle range is at most one turn inside [-2 pi, 2 pi] "
                                    "(-360 to 360 degrees)")
