"""Projections of a result's boxes onto two or three variables, coloured by class (Fig. 4)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

MAX_SOLIDS = 3000
CUBE_FACES = np.array(
    [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
)
CUBE_CORNERS = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])


def class_label(cls: list[str]) -> str:
    """A class written as in the paper, e.g. ``(RI, IO)``."""
    return "(" + ", ".join(cls) + ")"


def axis_names(document: dict) -> list[str]:
    """The names a plot axis may take: the user's variables, then the cos/sin coordinates."""
    first = document["boxes"][0]
    return [*first["intervals"], *first["cs"]]


def box_group(record: dict) -> tuple[str, bool]:
    """Legend label of a box and whether its classes are confirmed (unclassified: by source)."""
    if "candidates" not in record:
        return record["source"], True
    if record["confirmed"]:
        return " + ".join(class_label(c) for c in record["confirmed"]), True
    if record["candidates"]:
        return " or ".join(class_label(c) for c in record["candidates"]) + " (possible)", False
    return "no class left", False


def box_ranges(records: list[dict], axes: list[str]) -> np.ndarray:
    """The boxes' ranges on the plot axes, ``(k, 2, len(axes))``."""
    return np.array(
        [[({**r["intervals"], **r["cs"]})[name] for name in axes] for r in records]
    ).transpose(0, 2, 1)


def plot_result(document: dict, axes: list[str], output: str | Path) -> None:
    """Draw the boxes of a solve or classify document projected on ``axes`` into ``output``."""
    groups: dict[tuple[str, bool], list[dict]] = defaultdict(list)
    for record in document["boxes"]:
        groups[box_group(record)].append(record)
    order = sorted(groups, key=lambda g: (-len(groups[g]), g))
    figure = Figure(figsize=(15, 7), layout="constrained")
    FigureCanvasAgg(figure)
    plot = figure.add_subplot(projection="3d" if len(axes) == 3 else None)
    colours = matplotlib.colormaps["tab10" if len(order) <= 10 else "tab20"]
    draw = _draw_boxes if len(axes) == 2 or len(document["boxes"]) <= MAX_SOLIDS else _draw_centres
    handles = []
    for k, (label, confirmed) in enumerate(order):
        colour = colours(k % colours.N)
        draw(plot, box_ranges(groups[label, confirmed], axes), colour, confirmed)
        text = f"{label}: {len(groups[label, confirmed])} boxes"
        handles.append(Patch(label=text, **_style(colour, confirmed)))
    every = box_ranges(document["boxes"], axes)
    for i, name in enumerate(axes):
        getattr(plot, f"set_{'xyz'[i]}lim")(every[:, 0, i].min(), every[:, 1, i].max())
        getattr(plot, f"set_{'xyz'[i]}label")(name)
    plot.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    boxes = len(document["boxes"])
    plot.set_title(f"{document['mechanism']}: {boxes} boxes, sigma {document['sigma']}")
    figure.savefig(output, dpi=120)


def _style(colour: tuple, confirmed: bool) -> dict:
    """Patch style of a group: solid when confirmed, faint and hatched when only possible."""
    style = {"facecolor": colour, "edgecolor": colour, "linewidth": 0.3}
    return style | ({"alpha": 0.7} if confirmed else {"alpha": 0.2, "hatch": "///"})


def _draw_boxes(plot: Axes, ranges: np.ndarray, colour: tuple, confirmed: bool) -> None:
    """Draw boxes as rectangles (2-D) or cuboids (3-D); possible-only ones hatched and faint."""
    style = _style(colour, confirmed)
    lo, width = ranges[:, 0], ranges[:, 1] - ranges[:, 0]
    if ranges.shape[2] == 2:
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
        plot.add_collection(PolyCollection(lo[:, None] + corners * width[:, None], **style))
        return
    vertices = lo[:, None] + CUBE_CORNERS * width[:, None]
    plot.add_collection3d(Poly3DCollection(vertices[:, CUBE_FACES].reshape(-1, 4, 3), **style))


def _draw_centres(plot: Axes, ranges: np.ndarray, colour: tuple, confirmed: bool) -> None:
    """Draw box centres as points (many 3-D boxes); possible-only ones as hollow markers."""
    centres = ranges.mean(axis=1).T
    if confirmed:
        plot.scatter(*centres, s=2, color=colour, depthshade=False)
    else:
        plot.scatter(*centres, s=6, facecolors="none", edgecolors=colour, depthshade=False)
