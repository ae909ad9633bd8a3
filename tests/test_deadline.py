"""A run's time limit holds inside a box: in HiGHS, in the LP shrink's loop, in a
classification; a box the deadline stops is kept as it was, so nothing is lost or duplicated.

The Gough-Stewart section (tests/data) is the mechanism whose LPs the compiled simplex hands to
HiGHS: its first box alone takes longer than these tests' limits."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest
from service_support import ROOT

from solver.classify import Classifier
from solver.deadline import DeadlineError, after
from solver.io import records_from_boxes
from solver.model import build_system, compile_mechanism, load_mechanism
from solver.paver import Limits, solve_paver
from solver.run import SPECS, classify_until

GOUGH_STEWART = ROOT / "tests" / "data" / "gough_stewart_section.json"
SLACK = 1.0  # seconds a cut may take past its deadline in these in-process tests


@pytest.fixture(scope="module")
def gough_stewart():
    """The Gough-Stewart section's model and the paver of its forward system."""
    model = compile_mechanism(load_mechanism(GOUGH_STEWART))
    return model, solve_paver(build_system(model, SPECS["forward"]), model)


def base_and_platform() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The section's anchors and fixed orientation, the geometry its equations were written
    from (base radius 1, platform radius 0.55)."""
    base = np.array([0.0, 0.3, 2.094, 2.394, 4.189, 4.489])
    plat = np.array([-0.35, 0.35, 1.744, 2.444, 3.839, 4.539])
    a = np.stack([np.cos(base), np.sin(base), np.zeros(6)], axis=1)
    b = 0.55 * np.stack([np.cos(plat), np.sin(plat), np.zeros(6)], axis=1)
    return a, b, np.array([0.1, -0.15, 0.2])


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def forward_det(p: np.ndarray) -> float:
    """det of dPhi/d(x, y, z, roll, pitch, yaw) at position p (central differences in the
    angles): zero on the forward singularities of the section."""
    a, b, angles = base_and_platform()

    def legs(pose: np.ndarray) -> np.ndarray:
        d = pose[:3] + b @ rotation(*pose[3:]).T - a
        return (d * d).sum(axis=1)

    pose, h = np.r_[p, angles], 1e-6
    jac = np.stack([(legs(pose + h * e) - legs(pose - h * e)) / (2 * h) for e in np.eye(6)], 1)
    return float(np.linalg.det(jac))


def forward_singular_points() -> list[np.ndarray]:
    """Positions in the section's ranges where forward_det changes sign along z, to 1e-9."""
    points = []
    for x, y in [(0.3, -0.8), (0.6, -0.9), (0.9, -0.7), (0.5, -0.5), (0.8, -0.2), (0.2, -0.2)]:
        zs = np.linspace(0.1, 0.6, 201)
        dets = [forward_det(np.array([x, y, z])) for z in zs]
        for k in np.nonzero(np.sign(dets[:-1]) != np.sign(dets[1:]))[0]:
            lo, hi = zs[k], zs[k + 1]
            while hi - lo > 1e-9:
                mid = 0.5 * (lo + hi)
                same = np.sign(forward_det(np.array([x, y, mid]))) == np.sign(dets[k])
                lo, hi = (mid, hi) if same else (lo, mid)
            points.append(np.array([x, y, 0.5 * (lo + hi)]))
    return points


def leg_lengths(p: np.ndarray) -> np.ndarray:
    """The six leg lengths at position p."""
    a, b, angles = base_and_platform()
    return np.linalg.norm(p + b @ rotation(*angles).T - a, axis=1)


def test_highs_stops_at_the_deadline_inside_one_lp(gough_stewart):
    _, paver = gough_stewart
    lo, hi = paver.system.initial_box
    for seconds in (0.05, 0.3):
        started = time.monotonic()
        with pytest.raises(DeadlineError):
            paver.lp.shrink(lo, hi, deadline=after(seconds))
        assert time.monotonic() - started < seconds + SLACK
    assert paver.lp.fallbacks > 0  # HiGHS was solving when the deadline came


def test_a_cut_run_keeps_the_box_it_was_in(gough_stewart):
    model, paver = gough_stewart
    points = forward_singular_points()
    assert len(points) >= 4
    names = list(model.qnames)
    axes = [names.index(v) for v in ("x", "y", "z", *(f"L{i}" for i in range(1, 7)))]
    for seconds in (0.5, 2.0):
        started = time.monotonic()
        result = paver.run(0.3, None, Limits(deadline=after(seconds)))
        assert time.monotonic() - started < seconds + SLACK
        assert result.timed_out and len(result.frontier)
        if result.stats.boxes_processed == 0:
            assert np.array_equal(result.frontier, paver.system.initial_box[None])
        boxes = np.concatenate([result.solutions, result.frontier])[:, :, axes]
        for p in points:
            u = np.r_[p, leg_lengths(p)]
            assert ((boxes[:, 0] <= u) & (u <= boxes[:, 1])).all(axis=1).any(), p


def box_keys(boxes: np.ndarray) -> list[bytes]:
    """The boxes as sortable byte strings (exact bounds)."""
    return sorted(np.ascontiguousarray(b).tobytes() for b in boxes)


@pytest.fixture(scope="module")
def paper_forward():
    """The paper's example: its model, the paver of its forward system, its full cover at 0.3."""
    model = compile_mechanism(load_mechanism(ROOT / "examples" / "planar_2dof.json"))
    paver = solve_paver(build_system(model, SPECS["forward"]), model)
    started = time.monotonic()
    full = paver.run(0.3)
    return model, paver, full, time.monotonic() - started


@pytest.mark.parametrize("share", [0.15, 0.6])
def test_a_cut_run_continued_gives_the_uncut_cover(paper_forward, share):
    _, paver, full, seconds = paper_forward
    cut = paver.run(0.3, None, Limits(deadline=after(share * seconds)))
    assert cut.timed_out and len(cut.frontier)
    rest = paver.run(0.3, cut.frontier)
    assert rest.complete
    together = np.concatenate([cut.solutions, rest.solutions])
    assert box_keys(together) == box_keys(full.solutions)


def test_a_classification_cut_by_its_deadline_keeps_what_it_finished(paper_forward):
    model, paver, full, _ = paper_forward
    records = records_from_boxes(model, paver.system, full.solutions[:256])
    classifier = Classifier(model, 0.3)
    started = time.monotonic()
    whole, done = classify_until(classifier, model, records)
    seconds = time.monotonic() - started
    assert done == len(records)
    leaves, done = classify_until(classifier, model, records, deadline=after(0.5 * seconds))
    assert 0 < done < len(records) and len(leaves) == done
    fields = ("tests", "candidates", "confirmed", "witnesses")
    assert [[leaf[f] for f in fields] for leaf in leaves] == [[r[f] for f in fields]
                                                              for r in whole[:done]]
    with pytest.raises(DeadlineError):
        classifier.classify_many([(model.q_lo, model.q_hi)], deadline=after(0.0))


def test_max_seconds_holds_for_a_mechanism_whose_boxes_outlast_it(tmp_path):
    out = tmp_path / "result.json"
    started = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "singmap", "classify", str(GOUGH_STEWART),
                          "--sigma", "0.3", "--max-seconds", "20", "-o", str(out)],
                         capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - started
    assert run.returncode == 3, run.stderr
    assert elapsed < 20 + 15, elapsed
    document = json.loads(out.read_text())
    assert document["complete"] is False
    assert [w["code"] for w in document["warnings"]] == ["truncated"]
    assert document["options"]["max_seconds"] == 20
