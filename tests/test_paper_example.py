"""The paper's example end to end: the seven kinds of boxes of its Table 3, with
the paper's test outcomes, and the classes it reports, confirmed by witnesses.

The whole singularity set takes long to classify, so the test classifies windows of
``examples/planar_2dof.json`` (ranges on tA, tD, x and y) around the special configurations of
docs/paper-example.md, each window holding the curves that meet there (docs/paper-example.md):

* ``crossing`` - where a forward (green) and an inverse (red) curve cross at tD != pi;
* ``cyan`` - the cyan curve on the red surface: tD = pi (C on A), tA = 0, y != 0;
* ``yellow`` - the yellow dot at tD = pi, tA = 0, y = 0;
* ``purple`` - a purple curve on the surface: tD = pi, with G, F and E aligned.
"""

import json
from math import pi
from pathlib import Path

import pytest

from jobs.pipeline import classify
from solver.model import Model, compile_mechanism, load_mechanism

EXAMPLE = Path(__file__).parent.parent / "examples" / "planar_2dof.json"
FOLD = [pi - 0.03, pi]
WINDOWS = {
    "crossing": ({"tA": [0.95, 1.15], "tD": [2.0, 2.2], "x": [0.3, 0.6], "y": [2.0, 2.25]}, 0.05),
    "cyan": ({"tA": [-0.03, 0.09], "tD": FOLD, "x": [-0.65, -0.52], "y": [0.45, 0.55]}, 0.05),
    "yellow": ({"tA": [-0.01, 0.01], "tD": [pi - 0.01, pi], "x": [-0.52, -0.48],
                "y": [-0.02, 0.02]}, 0.2),
    "purple": ({"tA": [1.92, 2.04], "tD": FOLD, "x": [-1.2, -1.05], "y": [1.15, 1.3]}, 0.05),
}
RO_II, RI_IO = ("RO", "II"), ("RI", "IO")
RI_RO_II_IO, RI_RO_IIM = ("RI", "RO", "II", "IO"), ("RI", "RO", "IIM")
RI_RPM_IO_IIM = ("RI", "RPM", "IO", "IIM")
B7_CANDIDATES = {
    RO_II, RI_IO, RI_RO_II_IO, RI_RO_IIM, ("RI", "RO", "IO", "IIM"), ("RPM", "II", "IO"),
    ("RPM", "IIM"), ("RI", "RPM", "II", "IO"), RI_RPM_IO_IIM,
}
NO_RPM_IIM = {"T1": "E", "T2": "E"}
# Table 3, kind by kind: the window it lies in, whether it lies on the fold (tD = pi), the
# tests answered as in the paper (those our schedule runs), the candidates left, and the
# classes present (framed in the paper, confirmed by a witness here).
KINDS = {
    "B1": ("crossing", False, {**NO_RPM_IIM, "T7": "E", "T8": "NE"}, {RO_II}, {RO_II}),
    "B2": ("crossing", False, {**NO_RPM_IIM, "T7": "NE", "T8": "E"}, {RI_IO}, {RI_IO}),
    "B3": ("cyan", True, {**NO_RPM_IIM, "T7": "NE", "T8": "E"}, {RI_IO}, {RI_IO}),
    "B4": (
        "crossing", False, {**NO_RPM_IIM, "T7": "NE", "T8": "NE", "T7+T8": "NE"},
        {RO_II, RI_IO, RI_RO_II_IO}, {RO_II, RI_IO, RI_RO_II_IO},
    ),
    "B5": (
        "purple", True, {**NO_RPM_IIM, "T7": "NE", "T8": "NE", "T7+T8": "NE"},
        {RO_II, RI_IO, RI_RO_II_IO}, {RI_IO, RI_RO_II_IO},
    ),
    "B6": (
        "cyan", True,
        {"T1": "E", "T2": "NE", "T6": "E", "T5": "E", "T7": "NE", "T8": "NE", "T7+T8": "NE"},
        {RO_II, RI_IO, RI_RO_II_IO, RI_RO_IIM}, {RI_IO, RI_RO_IIM},
    ),
    "B7": (
        "yellow", True,
        {"T1": "NE", "T2": "NE", "T6": "NE", "T5": "E", "T3": "NE", "T4": "E", "T1+T2": "NE",
         "T3+T6": "NE"},
        B7_CANDIDATES, {RI_IO, RI_RO_IIM, RI_RPM_IO_IIM},
    ),
}


def window(name: str) -> Model:
    """The paper's manipulator restricted to one window."""
    mechanism = json.loads(EXAMPLE.read_text())
    ranges = WINDOWS[name][0]
    for variable in mechanism["variables"]:
        if variable["name"] in ranges:
            variable["range"] = ranges[variable["name"]]
    return compile_mechanism(load_mechanism(mechanism))


@pytest.fixture(scope="module")
def boxes():
    """The classified boxes of every window, computed once."""
    return {name: classify(window(name), sigma)["boxes"] for name, (_, sigma) in WINDOWS.items()}


def on_fold(box: dict) -> bool:
    """Whether a box reaches tD = +-pi."""
    lo, hi = box["intervals"]["tD"]
    return hi >= pi - 1e-9 or lo <= -pi + 1e-9


def of_kind(box: dict, kind: str) -> bool:
    """Whether a box is of a kind of Table 3: its place, test outcomes and candidates."""
    _, folded, tests, candidates, _ = KINDS[kind]
    answered = all(box["tests"].get(test) == answer for test, answer in tests.items())
    return on_fold(box) == folded and answered and set(map(tuple, box["candidates"])) == candidates


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_of_box_of_table_3_with_the_classes_the_paper_frames(boxes, kind):
    where, *_, present = KINDS[kind]
    found = [box for box in boxes[where] if of_kind(box, kind)]
    assert found, f"no box of kind {kind}"
    confirmed = {tuple(c) for box in found for c in box["confirmed"]}
    assert confirmed == present


def test_the_classes_the_paper_reports_are_all_confirmed(boxes):
    confirmed = {tuple(c) for window in boxes.values() for box in window for c in box["confirmed"]}
    assert {RO_II, RI_IO, RI_RO_II_IO, RI_RO_IIM, RI_RPM_IO_IIM} <= confirmed


def test_every_witness_is_a_candidate_with_the_class_it_confirms(boxes):
    for window in boxes.values():
        for box in window:
            assert [w["class"] for w in box["witnesses"]] == box["confirmed"]
            assert set(map(tuple, box["confirmed"])) <= set(map(tuple, box["candidates"]))
