"""The fixed colour of each of the 21 classes, the same in every plot and viewer page.

The classes that occur together in practice (those of the paper's example: (RI, IO), (RO, II),
(RI, RO, II, IO), (RI, RO, IIM), (RI, RPM, IO, IIM)) get the Okabe–Ito colours, which stay
apart under the common colour-vision deficiencies; the other classes get Paul Tol's muted and
light colours.  Grey marks boxes with several possible classes, black boxes with none left.
"""

from __future__ import annotations

from solver.classes import CLASSES, Class
from solver.legend import class_label

CLASS_COLOURS: dict[Class, str] = {
    ("RI", "IO"): "#D55E00",
    ("RO", "II"): "#009E73",
    ("RI", "RO", "II", "IO"): "#E69F00",
    ("RI", "RO", "IIM"): "#56B4E9",
    ("RI", "RPM", "IO", "IIM"): "#F0E442",
    ("RI", "RO", "IO", "IIM"): "#0072B2",
    ("RI", "RO", "II", "IIM"): "#CC79A7",
    ("RI", "RO", "II", "IO", "IIM"): "#332288",
    ("RPM", "II", "IO"): "#117733",
    ("RPM", "IIM"): "#44AA99",
    ("RPM", "II", "IO", "IIM"): "#88CCEE",
    ("RI", "RPM", "II", "IO"): "#999933",
    ("RI", "RPM", "II", "IO", "IIM"): "#DDCC77",
    ("RO", "RPM", "II", "IO"): "#CC6677",
    ("RO", "RPM", "II", "IIM"): "#882255",
    ("RO", "RPM", "II", "IO", "IIM"): "#AA4499",
    ("RI", "RO", "RPM", "II", "IO"): "#77AADD",
    ("RI", "RO", "RPM", "IIM"): "#EE8866",
    ("RI", "RO", "RPM", "IO", "IIM"): "#FFAABB",
    ("RI", "RO", "RPM", "II", "IIM"): "#BBCC33",
    ("RI", "RO", "RPM", "II", "IO", "IIM"): "#664400",
}
SEVERAL = "#BBBBBB"
NONE_LEFT = "#000000"
SOURCE_COLOURS = {"config": "#4B4B4B", "forward": "#3A5BA0", "inverse": "#A03A5B"}
CLASS_PLACES = {class_label(c): k for k, c in enumerate(CLASSES)}


def box_category(record: dict) -> tuple[str, str, bool]:
    """How a box is drawn: legend label, colour, and whether its class is confirmed.

    A box with one candidate class has that class's colour (confirmed or only possible); one
    with several candidates is grey; one with none is black; an unclassified box (a ``solve``
    output) has its system's colour.
    """
    if "candidates" not in record:
        return record["source"], SOURCE_COLOURS[record["source"]], True
    candidates = [tuple(c) for c in record["candidates"]]
    if len(candidates) == 1:
        cls = candidates[0]
        return class_label(cls), CLASS_COLOURS[cls], list(cls) in record["confirmed"]
    if candidates:
        return "several classes possible", SEVERAL, False
    return "no class left", NONE_LEFT, False


def category_order(category: tuple[str, str, bool]) -> tuple[int, str, bool]:
    """Legend order of a box category: classes in table order, then the rest by label."""
    label, _, confirmed = category
    return CLASS_PLACES.get(label, len(CLASS_PLACES)), label, not confirmed


def category_name(category: tuple[str, str, bool]) -> str:
    """The legend text of a box category: its label, marked when a single class is unconfirmed."""
    label, _, confirmed = category
    return label if confirmed or label not in CLASS_PLACES else f"{label}, not confirmed"
