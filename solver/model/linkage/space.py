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
"""

from __future__ import annotations

import math

from solver.model.linkage import spatial as sp
from solver.model.linkage.base import Derivation
from solver.model.linkage.graph import Edge, cycle_of, spanning_tree
from solver.model.linkage.schema import GROUND, Linkage
from solver.model.mechanism import MechanismError

CONSTRAINTS = {"R": 5, "P": 5, "S": 3, "U": 4, "C": 4}
PITCH_LIMIT = math.radians(80.0)
RPY = ("roll", "pitch", "yaw")


class SpatialDerivation(Derivation):
    """The variables and equations of a 3d or spherical linkage (built on construction)."""

    def __init__(self, link: Linkage) -> None:
        """Cut binary links, build the tree, close the loops, add the output equations."""
        super().__init__(link)
        self.sphere = link.space == "sphere"
        self.links = self._binary_links()
        cut = {j for _, *pair in self.links for j in pair}
        self._check_counts(*self._grubler())
        edges = [Edge(i, *j.bodies) for i, j in enumerate(link.joints) if i not in cut]
        self.tree = spanning_tree(GROUND, edges, [e for e in edges
                                                  if link.joints[e.index].type != "S"])
        removed = {body for body, _, _ in self.links}
        for i, body in enumerate(link.bodies):
            if body.name not in self.tree.reached and body.name not in removed:
                raise MechanismError(f"bodies[{i}]", f"body '{body.name}' is not connected "
                                                     "to the ground by any chain of joints")
        self.rotation: dict[str, sp.Mat3] = {GROUND: sp.identity()}
        self.origin: dict[str, sp.Vec3] = {GROUND: sp.vector((0.0, 0.0, 0.0))}
        self._place_bodies()
        self._close_loops()
        self._close_links()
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
        """Roll, pitch, yaw variables of a body placed by a spherical joint (named ``roll``...
        for the output body, whose chosen ones are outputs)."""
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

    def _output(self) -> None:
        """Output variables x, y, z (equations); roll, pitch, yaw checked to be the body's."""
        out = self.link.output
        if out.body is None:
            return
        chosen = out.chosen()
        where = self._world(out.body, self.link.point(out.body, out.point, "output.point"))
        for axis, name in enumerate("xyz"):
            if name in chosen:
                poly = sp.reduced(where[axis])
                self._position_output(name, *sp.bound(poly, self._lengths()), sp.text(poly))
        names = {v["name"] for v in self.variables}
        if any(a in chosen for a in RPY) and "roll" not in names:
            raise MechanismError("output.coordinates", f"roll, pitch and yaw are the angles of "
                                 f"a body placed by a spherical joint; body '{out.body}' is "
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
