"""What every derivation (plane, 3d, sphere) shares: the variables and equations it makes."""

from __future__ import annotations

import re
from typing import Any

from solver.model.linkage.schema import Linkage
from solver.model.mechanism import MechanismError

OUTPUT_PAD = 1e-9
DERIVED_FIELD = re.compile(r"variables\[(\d+)\]\.(range|value)(.*)")


class Derivation:
    """Variables (equation-format dicts), equations, and what each equation closes."""

    def __init__(self, link: Linkage) -> None:
        """An empty derivation of ``link``."""
        self.link = link
        self.variables: list[dict[str, Any]] = []
        self.equations: list[str] = []
        self.sources: list[str] = []
        self.provenance: list[dict[str, str]] = []  # per variable: its range's and value's field
        self.closing: list[str] = []

    def _variable(self, name: str, kind: str, role: str, bounds: tuple | None,
                  value: float | None, origin: dict[str, str] | None = None) -> None:
        """Append a variable of the equation format; ``origin`` names the linkage fields its
        ``range`` and ``value`` come from (for errors)."""
        var: dict[str, Any] = {"name": name, "kind": kind, "role": role}
        if value is not None:
            var["value"] = value
        elif bounds is not None:
            var["range"] = list(bounds)
        self.variables.append(var)
        self.provenance.append(origin or {})

    def located(self, err: MechanismError) -> MechanismError:
        """An error of the derived document at a variable's range or value, moved to the
        linkage field that range or value comes from (others unchanged)."""
        found = DERIVED_FIELD.fullmatch(err.field)
        origin = found and self.provenance[int(found[1])].get(found[2])
        return MechanismError(origin + found[3], err.message) if origin else err

    @staticmethod
    def joint_origin(i: int) -> dict[str, str]:
        """The fields of joint ``i``'s range and value."""
        return {"range": f"joints[{i}].range", "value": f"joints[{i}].value"}

    def output_origin(self, name: str) -> dict[str, str]:
        """The fields of output coordinate ``name``'s range (the whole output when the range
        is derived, not given) and value."""
        given = name in self.link.output.ranges
        return {"range": f"output.ranges.{name}" if given else "output",
                "value": f"output.values.{name}"}

    def _equation(self, text: str, source: str) -> None:
        """Append an equation and the joint (or output) it comes from."""
        self.equations.append(text)
        self.sources.append(source)

    def _lengths(self) -> dict[str, float]:
        """The largest ``|d|`` of every length variable (a P joint's, a C joint's
        ``<name>_d``) over its range or value."""
        return {j.name if j.type == "P" else f"{j.name}_d":
                max(map(abs, j.range or (j.value, j.value)))
                for j in self.link.joints if j.type in ("P", "C")}

    def _position_output(self, name: str, centre: float, reach: float, expr: str) -> None:
        """Output coordinate ``name = expr``; its range is the user's, or ``centre +- reach``
        (``|expr - centre| <= reach`` everywhere), padded."""
        out = self.link.output
        if reach == 0.0:
            raise MechanismError("output", f"output {name} does not move")
        pad = OUTPUT_PAD * (1.0 + reach)
        self._variable(name, "real", "output",
                       out.ranges.get(name, (centre - reach - pad, centre + reach + pad)),
                       out.values.get(name), self.output_origin(name))
        self._equation(f"{name} = {expr}", f"output {name}")

    def _role(self, i: int) -> str:
        """The role of joint ``i``'s variable."""
        joint = self.link.joints[i]
        return "input" if joint.actuated else (
            "output" if joint.name in self.link.output.joints else "passive")

    def _check_counts(self, mobility: int, formula: str) -> None:
        """Grübler–Kutzbach mobility = actuated joints = outputs."""
        link = self.link
        actuated = [j.name for j in link.joints if j.actuated]
        if mobility != len(actuated):
            raise MechanismError("joints", f"Grübler–Kutzbach mobility {formula} = {mobility}, "
                                 f"but {len(actuated)} joint(s) are actuated "
                                 f"({', '.join(actuated) or 'none'})")
        outputs = len(link.output.chosen()) + len(link.output.joints)
        if outputs != mobility:
            raise MechanismError("output", f"{outputs} output coordinate(s) for {mobility} "
                                 f"actuated joint(s) ({', '.join(actuated)}): give as many")

    def _check_names(self) -> None:
        """The derived variable names are unique (a joint may not be called x or th_<body>)."""
        joints = {j.name: i for i, j in enumerate(self.link.joints)}
        seen: set[str] = set()
        for var in self.variables:
            name = var["name"]
            if name in seen:
                raise MechanismError(f"joints[{joints.get(name, 0)}].name", f"'{name}' is "
                                     "also the name of a derived variable; rename the joint")
            seen.add(name)

    def description(self) -> str:
        """The user's description and how the equations were derived."""
        note = (f"Derived by singmap from a linkage: loops closed at "
                f"{', '.join(self.closing) or 'none'}.")
        return f"{self.link.description} {note}".strip()
