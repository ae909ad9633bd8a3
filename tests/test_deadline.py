"""A run's time limit holds inside a box: in HiGHS, in the LP shrink's loop, in a
classification; a box the deadline stops is kept as it was, so nothing is lost or duplicated.

The Gough-Stewart platform with its orientation free (tests/data) is the mechanism whose LPs the
compiled simplex hands to HiGHS (its forward singular set written with the left kernel of L_I):
its first box alone takes longer than these tests' limits."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest
from hexapod_support import FREE_ORIENTATION, forward_singular_points, in_cover
from service_support import ROOT

from solver.classify import Classifier
from solver.deadline import DeadlineError, after
from solver.io import records_from_boxes
from solver.model import Kernel, SystemSpec, build_system, compile_mechanism, load_mechanism
from solver.paver import Limits, solve_paver
from solver.run import SPECS, classify_until

SLACK = 1.0  # seconds a cut may take past its deadline in these in-process tests


@pytest.fixture(scope="module")
def gough_stewart():
    """The free-orientation Gough-Stewart's model and the paver of its forward singular set
    written with the left kernel of L_I (``L_I^T xi = 0``), whose LPs go to HiGHS."""
    model = compile_mechanism(load_mechanism(FREE_ORIENTATION))
    left = SystemSpec("forward", (Kernel("xi", "L_I", "left"),))
    return model, solve_paver(build_system(model, left), model)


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
    for seconds in (0.5, 2.0):
        started = time.monotonic()
        result = paver.run(0.3, None, Limits(deadline=after(seconds)))
        assert time.monotonic() - started < seconds + SLACK
        assert result.timed_out and len(result.frontier)
        if result.stats.boxes_processed == 0:
            assert np.array_equal(result.frontier, paver.system.initial_box[None])
        boxes = np.concatenate([result.solutions, result.frontier])
        for p in points:
            assert in_cover(model, boxes, p), p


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
    run = subprocess.run([sys.executable, "-m", "singmap", "classify", str(FREE_ORIENTATION),
                          "--sigma", "0.3", "--max-seconds", "20", "-o", str(out)],
                         capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - started
    assert run.returncode == 3, run.stderr
    assert elapsed < 20 + 15, elapsed
    document = json.loads(out.read_text())
    assert document["complete"] is False
    assert [w["code"] for w in document["warnings"]] == ["truncated"]
    assert document["options"]["max_seconds"] == 20
