"""Task boxes, box keys, ranks and tallies as the workers write them: exact, never losing a
box, in the CLI's order and with the CLI's summary."""

from __future__ import annotations

import json
import time
from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest

from jobs.frontier import Policy
from jobs.records import box_key, rank, summary_of_tally, tally
from jobs.schema import Task
from jobs.split import child_tasks
from jobs.wire import decode_boxes, encode_boxes
from solver.io import record_key, summary
from solver.paver import Limits

N_X = 5


def stack(k: int, seed: int = 0) -> np.ndarray:
    """``k`` random boxes of ``N_X`` variables, with awkward floats among the bounds."""
    rng = np.random.default_rng(seed)
    lo = rng.normal(size=(k, N_X)) * 10.0 ** rng.integers(-12, 3, size=(k, N_X))
    boxes = np.stack([lo, lo + rng.random((k, N_X))], axis=1)
    if k:
        boxes[0, 0, :3] = [-0.0, 5e-324, np.pi]
    return boxes


@pytest.mark.parametrize("k", [0, 1, 37])
def test_boxes_come_back_bit_for_bit(k):
    boxes = stack(k)
    back = decode_boxes(encode_boxes(boxes), N_X)
    assert back.shape == (k, 2, N_X)
    assert back.tobytes() == boxes.tobytes()


def test_bad_box_text_is_named():
    with pytest.raises(ValueError, match="not base64"):
        decode_boxes("[[oops", N_X)
    with pytest.raises(ValueError, match="not a whole number of boxes of 5"):
        decode_boxes(encode_boxes(np.zeros(7)), N_X)


def test_child_tasks_deal_every_box_to_exactly_one_task_and_share_the_budget():
    frontier, solutions = stack(23, seed=1), stack(150, seed=2)
    parent = Task("t", "forward", "solve")
    tasks = child_tasks(Policy(fanout=4), parent, frontier, 10, solutions, classify_boxes=64)
    paving = [t for t in tasks if t.kind == "solve"]
    assert [t.task_id for t in paving] == ["t.0", "t.1", "t.2", "t.3"]
    assert [t.budget for t in paving] == [3, 3, 2, 2]
    assert {t.parent for t in tasks} == {"t"}
    assert [(t.kind, len(t.solutions)) for t in tasks[4:]] == [("classify", 64)] * 2 + [
        ("classify", 22)]

    def sent(name: str) -> list[bytes]:
        """Every box the tasks carry in field ``name``, as bytes, after encoding and decoding."""
        return [box.tobytes() for t in tasks
                for box in decode_boxes(str(t.fields()[name]), N_X)]

    assert sorted(sent("boxes")) == sorted(box.tobytes() for box in frontier)
    assert sorted(sent("solutions")) == sorted(box.tobytes() for box in solutions)


RECORD = {
    "source": "forward",
    "intervals": {"x": [-3.5, -3.48819037056835], "tA": [-1e-12, 0.0010681926621815543]},
    "cs": {"cos(tA)": [0.999999162318262, 1.0], "sin(tA)": [0.0, 0.0010681924580405971]},
    "xi": {"xi": [[-2e-12, 2e-12], [-1.0, -0.9999996357512473]]},
}


def test_box_key_depends_on_the_box_and_its_system_only():
    key = box_key(RECORD)
    assert box_key(json.loads(json.dumps(RECORD))) == key
    classified = {**RECORD, "tests": {"T1": "NE"}, "stats": {"seconds": 0.25}}
    assert box_key(classified) == key
    assert box_key({**RECORD, "source": "inverse"}) != key
    nudged = json.loads(json.dumps(RECORD))
    nudged["xi"]["xi"][1][1] = float(np.nextafter(nudged["xi"]["xi"][1][1], 0.0))
    assert box_key(nudged) != key


def test_rank_orders_records_as_the_cli_does():
    rng = np.random.default_rng(3)
    values = [-1e300, -2.5, -5e-324, -0.0, 0.0, 5e-324, 1e-12, 0.5, 3.0, 1e300]
    model = SimpleNamespace(qnames=["x", "tA"])

    def record(source: str, x: float, t: float, xi: float) -> dict:
        """A record of two coordinates and one xi block with these lower bounds."""
        return {"source": source, "intervals": {"x": [x, 1e301], "tA": [t, 1e301]}, "cs": {},
                "xi": {"xi": [[xi, 1e301]]}}

    records = [record(str(rng.choice(["forward", "inverse", "inverse2"])),
                      *(float(v) for v in rng.choice(values, size=3))) for _ in range(400)]
    by_cli = sorted(records, key=lambda r: record_key(model, r))
    by_rank = sorted(records, key=lambda r: rank(model, r))
    assert [record_key(model, r) for r in by_rank] == [record_key(model, r) for r in by_cli]
    assert rank(model, record("inverse", -0.0, 1.0, 2.0)) == rank(model, record("inverse", 0.0,
                                                                                   1.0, 2.0))


def test_summary_of_tally_is_the_summary_of_the_records():
    records = [
        {"source": "forward", "candidates": [["RI", "IO"], ["RO"]], "confirmed": [["RI", "IO"]]},
        {"source": "forward", "candidates": [["RI", "IO"], ["RO"]], "confirmed": []},
        {"source": "inverse", "candidates": [["RO"]], "confirmed": [["RO"]]},
        {"source": "inverse"},
    ]
    counts = Counter(counter for r in records for counter in tally(r))
    assert summary_of_tally({k: str(n) for k, n in counts.items()}) == summary(records)


def test_a_prepave_deals_into_initial_tasks_and_a_slice_into_fanout():
    policy = Policy(prepave_boxes=8, prepave_seconds=1.0, initial_tasks=5, fanout=2,
                    slice_seconds=3.0)
    frontier = stack(12, seed=3)
    assert [len(p) for p, _ in policy.split(True, frontier, 7)] == [3, 3, 2, 2, 2]
    assert [s for _, s in policy.split(True, frontier, 7)] == [2, 2, 1, 1, 1]
    assert [len(p) for p, _ in policy.split(False, frontier, None)] == [6, 6]
    assert policy.limits(True, 100, None) == Limits(max_boxes=8, max_seconds=1.0)
    soon = time.monotonic() + 0.5
    short = policy.limits(True, 3, soon)
    assert short.max_boxes == 3 and 0.0 < short.max_seconds <= 0.5 and short.deadline == soon
    past = time.monotonic() - 1.0
    assert policy.limits(False, 50, past) == Limits(max_boxes=50, max_seconds=0.0, deadline=past)
    assert policy.limits(False, None, None) == Limits(max_boxes=None, max_seconds=3.0)
