"""The spatial (``3d``) and spherical (``sphere``) derivation.

Binary links are cut first: a body with exactly two joints, both spherical (3d), becomes the
distance between its joint points, one equation (its idle spin about the line between them
leaves the count); on a sphere a body with two revolute joints becomes the angle between
their axes. A spanning tree of the other joints from the ground, spherical joints taken
last, gives every body its rotation and origin: a revolute joint turns the child by its angle
about its axis (Rodrigues, linear in cos and sin), a prismatic joint slides it, a cylindrical
joint does both along one axis, a universal joint turns it about two axes, a spherical joint
gives the child its own roll, pitch and yaw. Each spherical joint left out of the tree
closes a loop with three position equations.

Legs (``S-P-S``, ``U-P-S``, ``R-P-S``) are never in the tree: each is one distance equation
``|A - B|^2 = r^2`` between its two end points (an ``R-P-S`` leg also stays perpendicular to
its revolute axis, a second equation). A body that the tree cannot reach but that legs hold
(a Gough–Stewart platform) is *free*: its position and roll, pitch, yaw are variables.
"""

from __future__ import annotations

import math

from solver.model.linkage import spatial as sp
from solver.model.linkage.base import OUTPUT_PAD, Derivation
from solver.model.linkage.graph import Edge, cycle_of, spanning_tree
from solver.model.linkage.schema import GROUND, LEGS, Linkage
from solver.model.mechanism import MechanismError

CONSTRAINTS = {"R": 5, "P": 5, "S": 3, "U": 4, "C": 4, "S-P-S": 0, "U-P-S": 0, "R-P-S": 1}
"""6 - f of each joint; a leg counts as the chain it stands for with its length free (U-P-S:
f = 2 + 1 + 3; S-P-S: 3 + 1 + 3 less its spin about its own axis; R-P-S: 1 + 1 + 3)."""
PITCH_LIMIT = math.radians(80.0)
RPY = ("roll", "pitch", "yaw")


class SpatialDerivation(Derivation):
    """The variables and equations of a 3d or spherical linkage (built on construction)."""

    def __init__(self, link: Linkage) -> None:
        """Cut binary links and legs, give the free bodies their poses, build the tree, close
        the loops, links and legs, add the output equations."""
        super().__init__(link)
        self.sphere = link.space == "sphere"
        self.links = self._binary_links()
        cut = {j for _, *pair in self.links for j in pair}
        self.legs = [i for i, j in enumerate(link.joints) if j.type in LEGS]
        self._check_counts(*self._grubler())
        edges = [Edge(i, *j.bodies) for i, j in enumerate(link.joints)
                 if i not in cut and j.type not in LEGS]
        removed = {body for body, _, _ in self.links}
        held = spanning_tree(GROUND, edges + [Edge(i, *link.joints[i].bodies)
                                              for i in self.legs]).reached
        for i, body in enumerate(link.bodies):
            if body.name not in held and body.name not in removed:
                raise MechanismError(f"bodies[{i}]", f"body '{body.name}' is not connected "
                                                     "to the ground by any chain of joints")
        self.free = self._free_bodies(edges, removed)
        roots = [Edge(len(link.joints) + k, GROUND, body) for k, body in enumerate(self.free)]
        self.tree = spanning_tree(GROUND, edges + roots, [e for e in edges + roots
                                                          if e in roots or
                                                          link.joints[e.index].type != "S"])
        self.rotation: dict[str, sp.Mat3] = {GROUND: sp.identity()}
        self.origin: dict[str, sp.Vec3] = {GROUND: sp.vector((0.0, 0.0, 0.0))}
        self.free_positions: dict[str, list[int]] = {}
        self._place_bodies()
        self._bound_free_bodies()
        self._close_loops()
        self._close_links()
        self._close_legs()
        self._output()
        self._check_names()

    def _binary_links(self) -> list[tuple[str, int, int]]:
        """Bodies cut as links: ``(body, joint, joint)`` for bodies with exactly two joints,
        both S (3d) or both R (sphere), neither of them with a variable of its own (actuated,
        an output, a range or a value), the body neither the ground nor the output; taken in
        order while the other bodies stay connected to the ground."""
        kind = "R" if self.sphere else "S"
        joints, out = self.link.joints, self.link.output
        found: list[tuple[str, int, int]] = []
        for body in self.link.bodies:
            at = [i for i, j in enumerate(joints) if body.name in j.bodies]
            if (body.name in (GROUND, out.body) or len(at) != 2
                    or any(joints[i].type != kind or joints[i].actuated
                           or joints[i].name in out.joints or joints[i].range is not None
                           or joints[i].value is not None for i in at)):
                continue
            cut = {i for _, *pair in found for i in pair} | set(at)
            edges = [Edge(i, *j.bodies) for i, j in enumerate(joints) if i not in cut]
            reached = spanning_tree(GROUND, edges).reached
            kept = {b.name for b in self.link.bodies} - {b for b, *_ in found} - {body.name}
            if kept <= reached:
                found.append((body.name, at[0], at[1]))
        return found

    def _free_bodies(self, edges: list[Edge], removed: set[str]) -> list[str]:
        """The bodies placed by their own pose variables: of each set of bodies that joints
        (not legs) join to each other but not to the ground, one that holds a leg to a body
        joined to the ground (that leg's reach bounds its position): the output body if it
        does, else the first in the file."""
        names = [b.name for b in self.link.bodies]
        grounded = self.grounded = spanning_tree(GROUND, edges).reached
        out = self.link.output.body
        free: list[str] = []
        placed = set(grounded) | removed
        for body in names:
            if body in placed:
                continue
            component = spanning_tree(body, edges).reached
            placed |= component
            anchored = [b for b in sorted(component, key=lambda b: (b != out, names.index(b)))
                        if any(b in self.link.joints[i].bodies
                               and set(self.link.joints[i].bodies) - {b} <= grounded
                               for i in self.legs)]
            if not anchored:
                raise MechanismError(f"bodies[{names.index(body)}]", f"body '{body}' is held "
                                     "by legs but has no leg to a body that joints join to the "
                                     "ground (its position is bounded by such a leg's reach)")
            free.append(anchored[0])
        return free

    def _grubler(self) -> tuple[int, str]:
        """The Grübler–Kutzbach mobility and its formula (3d: less one idle spin per S-S
        link)."""
        nb, joints = len(self.link.bodies), self.link.joints
        if self.sphere:
            return 3 * (nb - 1) - 2 * len(joints), f"3*({nb} - 1) - 2*{len(joints)}"
        taken = sum(CONSTRAINTS[j.type] for j in joints)
        idle = len(self.links)
        formula = f"6*({nb} - 1) - {taken}" + (f" - {idle} idle spin(s)" if idle else "")
        return 6 * (nb - 1) - taken - idle, formula

    def _point(self, i: int, k: int) -> tuple[float, ...]:
        """Joint ``i``'s point on its body ``k`` (0 or 1), in that body's frame."""
        joint = self.link.joints[i]
        return self.link.point(joint.bodies[k], (joint.at or (None, None))[k],
                               f"joints[{i}].at[{k}]")

    def _world(self, body: str, point: tuple[float, ...]) -> sp.Vec3:
        """A point of ``body`` (its frame's coordinates) in the ground frame."""
        return sp.vadd(self.origin[body], sp.matvec(self.rotation[body], sp.vector(point)))

    def _gap(self, i: int) -> sp.Vec3:
        """Joint ``i``'s point on its first body (slid along the axis for P) minus its point on
        the second body: zero when the joint is assembled."""
        joint = self.link.joints[i]
        b0, b1 = joint.bodies
        gap = sp.vadd(self._world(b0, self._point(i, 0)), self._world(b1, self._point(i, 1)),
                      sign=-1)
        if joint.type in ("P", "C"):
            length = joint.name if joint.type == "P" else f"{joint.name}_d"
            slide = sp.scaled(sp.var(length), sp.vector(_unit(joint.axis)))
            gap = sp.vadd(gap, sp.matvec(self.rotation[b0], slide))
        return gap

    def _place_bodies(self) -> None:
        """Rotation and origin of every body along the tree, with the joint variables."""
        for edge, parent, child in self.tree.order:
            if edge.index >= len(self.link.joints):
                self._place_free(child)
                continue
            i, joint = edge.index, self.link.joints[edge.index]
            if joint.type == "S":
                self.rotation[child] = sp.rpy(*self._rpy_variables(child))
            else:
                turn = self._turn(i)  # R_1 = R_0 turn, so R_0 = R_1 turn^T
                self.rotation[child] = sp.matmul(self.rotation[parent], turn if child ==
                                                 joint.bodies[1] else sp.transpose(turn))
            self.origin[child] = sp.vector((0.0, 0.0, 0.0))  # the gap without the origin
            if not self.sphere:
                gap = self._gap(i)
                self.origin[child] = gap if child == joint.bodies[1] else sp.vadd(
                    sp.vector((0.0, 0.0, 0.0)), gap, sign=-1)

    def _place_free(self, body: str) -> None:
        """A free body: its roll, pitch, yaw and the position of its reference point (the
        output point of the output body, else its origin), ``x, y, z`` for the output body
        (outputs if chosen) and ``x_<body>``... otherwise; their ranges are set once every
        other body is placed (``_bound_free_bodies``)."""
        out = self.link.output
        self.rotation[body] = sp.rpy(*self._rpy_variables(body))
        position = []
        for axis in "xyz":
            if body == out.body:
                role = "output" if axis in out.chosen() else "passive"
                value = out.values.get(axis)
                origin = self.output_origin(axis)
                name = axis
            else:
                role, value, origin, name = "passive", None, None, f"{axis}_{body}"
            self.free_positions.setdefault(body, []).append(len(self.variables))
            self._variable(name, "real", role, (0.0, 0.0), value, origin)
            position.append(sp.var(name))
        offset = sp.matvec(self.rotation[body], sp.vector(self._reference(body)))
        self.origin[body] = sp.vadd(position, offset, sign=-1)

    def _reference(self, body: str) -> tuple[float, ...]:
        """The point of a free body whose position is its variables (body frame)."""
        out = self.link.output
        if body == out.body:
            return self.link.point(body, out.point, "output.point")
        return (0.0, 0.0, 0.0)

    def _bound_free_bodies(self) -> None:
        """The ranges of the free bodies' positions: the user's (output ``ranges``), else the
        box that every leg between the body and a body placed from the ground can reach (the
        leg's far end by its own bound, plus the leg's longest length, plus the distance of
        the leg's point from the reference point), padded."""
        out = self.link.output
        for body, indices in self.free_positions.items():
            ref = self._reference(body)
            lo, hi = [-math.inf] * 3, [math.inf] * 3
            reaching = []
            for i in self.legs:
                joint = self.link.joints[i]
                if body not in joint.bodies:
                    continue
                side = joint.bodies.index(body)
                other = joint.bodies[1 - side]
                if other not in self.grounded:
                    continue
                reaching.append(i)
                far = self._world(other, self._point(i, 1 - side))
                near = self._point(i, side)
                arm = math.dist(near, ref) + max(map(abs, joint.range or (joint.value,) * 2))
                for axis in range(3):
                    centre, reach = sp.bound(sp.reduced(far[axis]), self._lengths())
                    lo[axis] = max(lo[axis], centre - reach - arm)
                    hi[axis] = min(hi[axis], centre + reach + arm)
            for axis, k in enumerate(indices):
                name = "xyz"[axis]
                var = self.variables[k]
                if body == out.body and name in out.ranges:
                    var["range"] = list(out.ranges[name])
                elif "range" in var:
                    if lo[axis] > hi[axis]:
                        names = ", ".join(self.link.joints[i].name for i in reaching)
                        raise MechanismError(f"joints[{reaching[0]}]", f"the legs {names} of "
                                             f"body '{body}' cannot all reach it (their "
                                             f"lengths' reach along {name} does not overlap)")
                    pad = OUTPUT_PAD * (1.0 + hi[axis] - lo[axis])
                    var["range"] = [lo[axis] - pad, hi[axis] + pad]

    def _lengths(self) -> dict[str, float]:
        """The largest ``|d|`` of every length variable and of every free body's position
        coordinate (over its range or value)."""
        lengths = super()._lengths()
        for indices in self.free_positions.values():
            for k in indices:
                var = self.variables[k]
                lengths[var["name"]] = max(map(abs, var.get("range") or [var["value"]]))
        return lengths

    def _turn(self, i: int) -> sp.Mat3:
        """The rotation of joint ``i`` (second body's frame in the first's), declaring its
        variables: the angle of R, the length of P, angle ``<name>_t`` and length
        ``<name>_d`` of C, angles ``<name>_1`` (about ``axis``) and ``<name>_2`` (about
        ``axis2``) of U."""
        joint = self.link.joints[i]
        role, value = self._role(i), joint.value
        bounds = joint.range and tuple(joint.radians(v) for v in joint.range)
        if joint.type in ("R", "P"):
            self._variable(joint.name, "angle" if joint.type == "R" else "real", role, bounds,
                           None if value is None else joint.radians(value), self.joint_origin(i))
            return sp.rodrigues(_unit(joint.axis), joint.name) if joint.type == "R" else (
                sp.identity())
        if joint.type == "C":
            self._variable(f"{joint.name}_t", "angle", "passive", None, None)
            self._variable(f"{joint.name}_d", "real", role, bounds, value, self.joint_origin(i))
            return sp.rodrigues(_unit(joint.axis), f"{joint.name}_t")
        first, second = f"{joint.name}_1", f"{joint.name}_2"
        self._variable(first, "angle", "passive", None, None)
        self._variable(second, "angle", "passive", None, None)
        return sp.matmul(sp.rodrigues(_unit(joint.axis), first),
                         sp.rodrigues(_unit(joint.axis2), second))

    def _rpy_variables(self, body: str) -> tuple[str, str, str]:
        """Roll, pitch, yaw variables of a body placed by a spherical joint or free (named
        ``roll``... for the output body, whose chosen ones are outputs)."""
        out = self.link.output
        names = RPY if body == out.body else tuple(f"{a}_{body}" for a in RPY)
        for axis, name in zip(RPY, names, strict=True):
            bounds = (-PITCH_LIMIT, PITCH_LIMIT) if axis == "pitch" else None
            value = None
            role = "passive"
            if body == out.body:
                if axis in out.ranges:
                    bounds = tuple(map(out.radians, out.ranges[axis]))
                if axis in out.values:
                    value = out.radians(out.values[axis])
                if axis in out.chosen():
                    role = "output"
            self._variable(name, "angle", role, bounds, value,
                           self.output_origin(axis) if body == out.body else None)
        return names

    def _close_loops(self) -> None:
        """Three position equations per spherical joint left out of the tree; other closing
        joints are refused (their orientation equations are not derived)."""
        for edge in self.tree.closing:
            joint = self.link.joints[edge.index]
            if joint.type != "S":
                names = ", ".join(self.link.joints[k].name for k in cycle_of(edge, self.tree))
                where = ("a binary link (a body with two revolute joints without variables)"
                         if self.sphere else "an S joint or an S-S link")
                raise MechanismError(f"joints[{edge.index}]", f"the loop {names} has no "
                                     "spherical joint or binary link to close it (the "
                                     "orientation equations of R, P, U or C closures are not "
                                     f"derived); close {self.link.space} loops at {where}")
            for axis, poly in zip("xyz", self._gap(edge.index), strict=True):
                self._equation(_nonconstant(poly, f"joints[{edge.index}]", axis),
                               joint.name)
            self.closing.append(f"joint {joint.name}")

    def _close_links(self) -> None:
        """One equation per cut link: the distance of its S joints (3d) or the angle of its
        R axes (sphere)."""
        joints = self.link.joints
        for body, i, k in self.links:
            ends = []
            for j in (i, k):
                side = joints[j].bodies.index(body)
                other = joints[j].bodies[1 - side]
                ends.append((other, self._point(j, 1 - side), self._point(j, side),
                             joints[j].axis))
            (a, pa, la, ua), (b, pb, lb, ub) = ends
            if self.sphere:
                wa = sp.matvec(self.rotation[a], sp.vector(_unit(ua)))
                wb = sp.matvec(self.rotation[b], sp.vector(_unit(ub)))
                target = sum(x * y for x, y in zip(_unit(ua), _unit(ub), strict=True))
                poly = sp.add(sp.dot(wa, wb), sp.const(target), sign=-1)
            else:
                d = sp.vadd(self._world(a, pa), self._world(b, pb), sign=-1)
                target = sum((x - y) ** 2 for x, y in zip(la, lb, strict=True))
                poly = sp.add(sp.dot(d, d), sp.const(target), sign=-1)
            self._equation(_nonconstant(poly, f"joints[{i}]", "link"), f"link {body}")
            self.closing.append(f"link {body}")

    def _close_legs(self) -> None:
        """One distance equation per leg, ``|A - B|^2 - r^2`` with ``r`` its length; an R-P-S
        leg also ``n . (B - A) = 0`` with ``n`` its revolute axis (turned with the first
        body)."""
        for i in self.legs:
            joint = self.link.joints[i]
            bounds, value = joint.range, joint.value
            self._variable(joint.name, "real", self._role(i), bounds, value,
                           self.joint_origin(i))
            b0, b1 = joint.bodies
            d = sp.vadd(self._world(b1, self._point(i, 1)), self._world(b0, self._point(i, 0)),
                        sign=-1)
            length = sp.var(joint.name)
            poly = sp.add(sp.dot(d, d), sp.mul(length, length), sign=-1)
            self._equation(_nonconstant(poly, f"joints[{i}]", "leg"), joint.name)
            if joint.type == "R-P-S":
                normal = sp.matvec(self.rotation[b0], sp.vector(_unit(joint.axis)))
                self._equation(_nonconstant(sp.dot(normal, d), f"joints[{i}]", "leg plane"),
                               joint.name)
            self.closing.append(f"leg {joint.name}")

    def _output(self) -> None:
        """Output variables x, y, z (equations); roll, pitch, yaw checked to be the body's."""
        out = self.link.output
        if out.body is None:
            return
        chosen = out.chosen()
        where = self._world(out.body, self.link.point(out.body, out.point, "output.point"))
        for axis, name in enumerate("xyz"):
            if name in chosen and out.body not in self.free:
                poly = sp.reduced(where[axis])
                self._position_output(name, *sp.bound(poly, self._lengths()), sp.text(poly))
        names = {v["name"] for v in self.variables}
        if any(a in chosen for a in RPY) and "roll" not in names:
            raise MechanismError("output.coordinates", f"roll, pitch and yaw are the angles of "
                                 "a body placed by a spherical joint or held free by legs; "
                                 f"body '{out.body}' is "
                                 "placed by revolute or prismatic joints: name one of them in "
                                 "output.joints instead")


def _unit(v: tuple[float, ...]) -> tuple[float, ...]:
    """``v`` scaled to length 1."""
    norm = math.sqrt(sum(x * x for x in v))
    return tuple(x / norm for x in v)


def _nonconstant(poly: sp.SPoly, field: str, what: str) -> str:
    """The text of a closure equation (``sin**2`` reduced); MechanismError if it has no
    variable."""
    poly = sp.reduced(poly)
    if sp.is_constant(poly):
        raise MechanismError(field, f"the {what} equation this closes is constant "
                             f"({sp.text(poly)} = 0): it is redundant or cannot close")
    return sp.text(poly)
