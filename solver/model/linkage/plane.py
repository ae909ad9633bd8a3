"""The planar derivation.

Bodies kept parallel by prismatic joints share one orientation (a *group*). The groups are
joined by revolute joints; a spanning tree of that graph gives every group its angle: the
joint's own variable plus the parent's angle when the joint has one (actuated, a range, a
value or an output), else a fresh absolute angle ``th_<body>``. A spanning tree of the joint
graph from the ground places every body; each joint left out closes one loop and gives its
two position equations (the orientation equation of a planar loop holds by construction).
"""

from __future__ import annotations

import math

from solver.model.linkage.base import Derivation
from solver.model.linkage.graph import Edge, Tree, UnionFind, cycle_of, spanning_tree
from solver.model.linkage.mobility import grubler
from solver.model.linkage.planar import Angle, Vec, add, angle_sum, bound, component, rotated, text
from solver.model.linkage.schema import GROUND, Joint, Linkage
from solver.model.mechanism import MechanismError


class PlanarDerivation(Derivation):
    """The variables and equations of a planar linkage (built on construction)."""

    def __init__(self, link: Linkage) -> None:
        """Derive angles, positions, loop and output equations; MechanismError on a bad one."""
        super().__init__(link)
        self.index = {b.name: i for i, b in enumerate(link.bodies)}
        self.body_tree = self._body_tree()
        self.explicit = self._explicit()
        self.groups = UnionFind(self.index)
        for joint in link.joints:
            if joint.type == "P":
                self.groups.union(*joint.bodies)
        self.angles: dict[str, Angle] = {}
        self._joint_variables()
        self._group_angles()
        self._check_counts(grubler(len(link.bodies), len(link.joints)),
                           f"3*({len(link.bodies)} - 1) - 2*{len(link.joints)}")
        self.origins: dict[str, Vec] = {GROUND: {}}
        self._place_bodies()
        self._output()
        self._check_names()

    def _body_tree(self) -> Tree:
        """The spanning tree of the joint graph from the ground; every body must be on it."""
        edges = [Edge(i, *j.bodies) for i, j in enumerate(self.link.joints)]
        tree = spanning_tree(GROUND, edges)
        for i, body in enumerate(self.link.bodies):
            if body.name not in tree.reached:
                raise MechanismError(f"bodies[{i}]", f"body '{body.name}' is not connected "
                                                     "to the ground by any chain of joints")
        return tree

    def _explicit(self) -> set[int]:
        """Indices of the joints that carry their own variable."""
        outputs = set(self.link.output.joints)
        return {i for i, j in enumerate(self.link.joints)
                if j.type == "P" or j.actuated or j.range is not None or j.value is not None
                or j.name in outputs}

    def _joint_variables(self) -> None:
        """One variable per explicit joint: an angle (R) or a length (P), with its role."""
        for i in sorted(self.explicit):
            joint = self.link.joints[i]
            self._variable(joint.name, "angle" if joint.type == "R" else "real", self._role(i),
                           joint.range and tuple(joint.radians(v) for v in joint.range),
                           None if joint.value is None else joint.radians(joint.value),
                           self.joint_origin(i))

    def _group_angles(self) -> None:
        """Every group's angle, by a spanning tree of the revolute joints between groups."""
        joints = self.link.joints
        edges = []
        for i, joint in enumerate(joints):
            if joint.type != "R":
                continue
            a, b = (self.groups.find(body) for body in joint.bodies)
            if a == b:
                raise MechanismError(f"joints[{i}]", "prismatic joints keep these two bodies "
                                     "parallel, so this revolute joint cannot turn")
            edges.append(Edge(i, a, b))
        first = [e for e in edges if e.index in self.explicit]
        tree = spanning_tree(self.groups.find(GROUND), edges, first)
        for edge in tree.closing:
            if edge.index in self.explicit:
                names = [joints[k].name for k in cycle_of(edge, tree)]
                raise MechanismError(f"joints[{edge.index}]", f"every revolute joint of the "
                                     f"loop {', '.join(names)} has a variable (actuated, a "
                                     "range, a value or an output); leave one of them free")
        self.angles[self.groups.find(GROUND)] = ()
        out = self.link.output
        eff = self.groups.find(out.body) if out.body and "phi" in out.chosen() else None
        for edge, parent, child in tree.order:
            joint = joints[edge.index]
            if edge.index in self.explicit:
                sign = 1 if parent == self.groups.find(joint.bodies[0]) else -1
                self.angles[child] = angle_sum(self.angles[parent], ((joint.name, 1),), sign)
                continue
            first_body = next(b.name for b in self.link.bodies
                              if self.groups.find(b.name) == child)
            if child == eff:
                phi = out.values.get("phi")
                self._variable("phi", "angle", "output",
                               out.ranges.get("phi") and tuple(map(out.radians, out.ranges["phi"])),
                               None if phi is None else out.radians(phi),
                               self.output_origin("phi"))
                self.angles[child] = (("phi", 1),)
            else:
                self._variable(f"th_{first_body}", "angle", "passive", None, None)
                self.angles[child] = ((f"th_{first_body}", 1),)

    def _world(self, body: str, point: tuple[float, float]) -> Vec:
        """A point of ``body`` (its frame's coordinates) in the ground frame."""
        return add(self.origins[body], rotated(self.angles[self.groups.find(body)], point))

    def _gap(self, i: int, joint: Joint) -> Vec:
        """Joint ``i``'s point on its first body (slid along the axis for P) minus its point on
        the second body: zero when the joint is assembled."""
        b0, b1 = joint.bodies
        at = joint.at or (None, None)
        p0 = self.link.point(b0, at[0], f"joints[{i}].at[0]")
        p1 = self.link.point(b1, at[1], f"joints[{i}].at[1]")
        gap = add(self._world(b0, p0), self._world(b1, p1), sign=-1)
        if joint.type == "P":
            norm = math.hypot(*joint.axis)
            axis = (joint.axis[0] / norm, joint.axis[1] / norm)
            gap = add(gap, rotated(self.angles[self.groups.find(b0)], axis, joint.name))
        return gap

    def _place_bodies(self) -> None:
        """Body origins along the tree; two loop equations per closing joint."""
        joints = self.link.joints
        for edge, _, child in self.body_tree.order:
            self.origins[child] = {}  # the gap without the child's origin
            gap = self._gap(edge.index, joints[edge.index])
            self.origins[child] = gap if child == joints[edge.index].bodies[1] else add({}, gap,
                                                                                        sign=-1)
        for edge in self.body_tree.closing:
            gap = self._gap(edge.index, joints[edge.index])
            for axis in (0, 1):
                terms = component(gap, axis)
                if not any(t.factor() for t in terms):
                    raise MechanismError(f"joints[{edge.index}]", "the loop this joint closes "
                                         f"gives a constant {'xy'[axis]} equation "
                                         f"({text(terms)} = 0): it is redundant or cannot close")
                self._equation(text(terms), joints[edge.index].name)
            self.closing.append(f"joint {joints[edge.index].name}")

    def _output(self) -> None:
        """Output variables x, y (equations) and phi (checked to be the body's own angle)."""
        out = self.link.output
        if out.body is None:
            return
        point = self.link.point(out.body, out.point, "output.point")
        where = self._world(out.body, point)
        for axis, name in enumerate(("x", "y")):
            if name in out.chosen():
                terms = component(where, axis)
                self._position_output(name, *bound(terms, self._lengths()), text(terms))
        if "phi" in out.chosen() and self.angles[self.groups.find(out.body)] != (("phi", 1),):
            angle = " + ".join(name for name, _ in self.angles[self.groups.find(out.body)])
            raise MechanismError("output.coordinates", f"the orientation of body '{out.body}' "
                                 f"is set by joint(s) {angle or 'none (it cannot turn)'}; "
                                 "name such a joint in output.joints instead of phi")
