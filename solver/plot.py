"""Projections of a result's boxes onto two or three variables, coloured by class (Fig. 4)."""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.colors import LightSource, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from solver.io import ResultError
from solver.legend import TYPE_MEANINGS
from solver.palette import box_category, category_name, category_order

CUBE_FACES = np.array(
    [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
)
CUBE_CORNERS = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])
SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
LIGHT = LightSource(azdeg=225, altdeg=45)
FORMATS = ("png", "pdf", "svg")


def check_format(output: str | Path) -> None:
    """Refuse an output whose extension is not an image format singmap writes (``-``: PNG)."""
    if str(output) == "-":
        return
    suffix = Path(output).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ResultError(f"--output: unknown image format {suffix or '(none)'!r} of {output}; "
                          f"use one of {', '.join(FORMATS)}")


def axis_names(document: dict) -> list[str]:
    """The names a plot axis may take: the user's variables, then the cos/sin coordinates."""
    first = document["boxes"][0]
    return [*first["intervals"], *first["cs"]]


def default_axes(document: dict) -> list[str]:
    """The mechanism's first three variables (two if it has only two)."""
    return [var["name"] for var in document["mechanism"]["variables"]][:3]


def axis_label(document: dict, name: str) -> str:
    """An axis label with its unit: angles in radians, cos/sin without unit."""
    kinds = {var["name"]: var["kind"] for var in document["mechanism"]["variables"]}
    return f"{name} (rad)" if kinds.get(name) == "angle" else name


def box_ranges(records: list[dict], axes: list[str]) -> np.ndarray:
    """The boxes' ranges on the plot axes, ``(k, 2, len(axes))``."""
    return np.array(
        [[({**r["intervals"], **r["cs"]})[name] for name in axes] for r in records]
    ).reshape(len(records), len(axes), 2).transpose(0, 2, 1)


def plot_result(document: dict, boxes: list[dict], axes: list[str], output: str | Path) -> None:
    """Draw ``boxes`` of a result projected on ``axes`` into ``output`` (``-``: PNG on stdout):
    one fixed colour per class, hatched when not confirmed, a legend outside the axes."""
    groups: dict[tuple[str, str, bool], list[dict]] = defaultdict(list)
    for record in boxes:
        groups[box_category(record)].append(record)
    figure = Figure(figsize=(11, 7), layout="constrained")
    FigureCanvasAgg(figure)
    plot = figure.add_subplot(projection="3d" if len(axes) == 3 else None)
    handles = []
    for category in sorted(groups, key=category_order):
        _, colour, confirmed = category
        _draw_boxes(plot, box_ranges(groups[category], axes), colour, confirmed)
        text = f"{category_name(category)}: {len(groups[category])}"
        handles.append(Patch(label=text, **_style(colour, confirmed)))
    every = box_ranges(boxes, axes)
    for i, name in enumerate(axes):
        lo, hi = every[:, 0, i].min(), every[:, 1, i].max()
        pad = 0.02 * max(hi - lo, 1e-9)
        getattr(plot, f"set_{'xyz'[i]}lim")(lo - pad, hi + pad)
        getattr(plot, f"set_{'xyz'[i]}label")(axis_label(document, name))
    figure.legend(handles=handles, loc="outside right upper", fontsize="small",
                  title="class: boxes", title_fontsize="small", frameon=False)
    figure.text(0.99, 0.01, _types_note(boxes), ha="right", va="bottom", fontsize="x-small")
    name = document["mechanism"]["name"]
    plot.set_title(f"{name}: {len(boxes)} boxes, sigma {document['sigma']}", fontsize="medium")
    if str(output) == "-":
        figure.savefig(sys.stdout.buffer, dpi=120, format="png")
    else:
        figure.savefig(output, dpi=120)


def _types_note(boxes: list[dict]) -> str:
    """The types of the drawn classes spelled out, one per line."""
    present = {t for r in boxes for c in r.get("candidates", ()) for t in c}
    return "\n".join(f"{t}: {TYPE_MEANINGS[t].split(' — ')[0]}" for t in TYPE_MEANINGS
                     if t in present)


def _style(colour: str, confirmed: bool) -> dict:
    """Patch style of a group: solid when confirmed, hatched over a light fill when not."""
    rgb = np.array(to_rgb(colour))
    if confirmed:
        return {"facecolor": colour, "edgecolor": tuple(rgb * 0.6), "linewidth": 0.3}
    light = tuple(1 - 0.45 * (1 - rgb))
    return {"facecolor": light, "edgecolor": tuple(rgb * 0.7), "linewidth": 0.3, "hatch": "///"}


def _draw_boxes(plot: Axes, ranges: np.ndarray, colour: str, confirmed: bool) -> None:
    """Draw boxes as outlined rectangles (2-D) or shaded cuboids (3-D)."""
    style = _style(colour, confirmed)
    lo, width = ranges[:, 0], ranges[:, 1] - ranges[:, 0]
    if ranges.shape[2] == 2:
        plot.add_collection(PolyCollection(lo[:, None] + SQUARE * width[:, None], **style))
        return
    vertices = lo[:, None] + CUBE_CORNERS * width[:, None]
    faces = vertices[:, CUBE_FACES].reshape(-1, 4, 3)
    style.pop("edgecolor")  # thousands of dark outlines would hide the faces' colour
    face = style.pop("facecolor")
    colours = {"facecolors": face, "edgecolors": face}
    plot.add_collection3d(
        Poly3DCollection(faces, shade=True, lightsource=LIGHT, **colours, **style)
    )
