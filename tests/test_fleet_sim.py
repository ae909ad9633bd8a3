"""The fleet simulator (bench/fleet_sim.py) on hand-made task trees, against answers by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))

from fleet_sim import (  # noqa: E402
    Model,
    classification_tail,
    critical_path,
    estimated_warmup,
    load_trace,
    measured_overhead,
    simulate,
    strip_warmup,
    total_work,
)

SAMPLE = BENCH / "data" / "trace_sample.json"


def tree(*edges: tuple[str, str | None, float], kinds: dict[str, str] | None = None) -> dict:
    """Tasks from (id, parent, seconds) rows, children in row order."""
    tasks = {name: {"task": name, "parent": parent, "seconds": seconds,
                    "kind": (kinds or {}).get(name, "solve"), "children": [], "started": 0.0}
             for name, parent, seconds in edges}
    for name, parent, _ in edges:
        if parent is not None:
            tasks[parent]["children"].append(name)
    return load_trace({"tasks": list(tasks.values())})


def wall(tasks: dict, runners: int, **model: float) -> float:
    """The simulated wall time."""
    return simulate(tasks, runners, Model(**model)).makespan


@pytest.fixture
def sample() -> dict:
    """The hand-made trace of bench/data (9 tasks, 24.5 s of work, recorded 0.1 s apart)."""
    return load_trace(json.loads(SAMPLE.read_text()))


def test_one_runner_is_the_sum_of_seconds_and_overheads(sample):
    assert wall(sample, 1) == pytest.approx(24.5)
    assert wall(sample, 1, overhead=0.1) == pytest.approx(24.5 + 9 * 0.1)
    assert wall(sample, 1, overhead=0.1, prepave=2.0) == pytest.approx(24.5 + 0.9 + 2.0)
    assert total_work(sample, Model(overhead=0.1)) == pytest.approx(25.4)


def test_unbounded_runners_give_the_critical_path(sample):
    # p 1 s -> f0 5 s -> f0.c0 4 s is the longest chain
    length, chain = critical_path(sample, Model())
    assert (length, chain) == (pytest.approx(10.0), ["p", "f0", "f0.c0"])
    assert wall(sample, 100) == pytest.approx(10.0)
    assert wall(sample, 100, overhead=0.1) == pytest.approx(10.0 + 3 * 0.1)


def test_two_runners_as_scheduled_by_hand(sample):
    # p 0-1; f0 1-6 | f1 1-3; i0 3-8; f0.0 6-9 | f0.1 8-9; f0.c0 9-13 | i0.0 9-11;
    # i0.0.c0 11-12.5: the job ends at 13 and only classification runs after 11
    run = simulate(sample, 2, Model())
    assert run.makespan == pytest.approx(13.0)
    assert run.start["i0.0"] == pytest.approx(9.0) and run.end["i0.0.c0"] == pytest.approx(12.5)
    assert classification_tail(sample, run) == pytest.approx(2.0)


def test_a_chain_does_not_speed_up():
    chain = tree(("a", None, 1.0), ("b", "a", 2.0), ("c", "b", 3.0))
    assert [wall(chain, k) for k in (1, 2, 64)] == [pytest.approx(6.0)] * 3
    assert wall(chain, 8, overhead=0.5) == pytest.approx(7.5)


def test_a_wide_fan_out_splits_over_the_runners():
    fan = tree(("root", None, 1.0), *((f"c{i}", "root", 2.0) for i in range(8)))
    assert [wall(fan, k) for k in (1, 2, 4, 8, 16)] == [pytest.approx(s) for s in
                                                         (17.0, 9.0, 5.0, 3.0, 3.0)]


def test_redis_serves_one_commit_at_a_time_in_arrival_order():
    fan = tree(("root", None, 0.0), *((f"c{i}", "root", 0.0) for i in range(4)))
    assert wall(fan, 4, redis_seconds=1.0) == pytest.approx(5.0)
    # B's commit (ready at 2) does not queue behind A's (ready at 11)
    two = tree(("root", None, 0.0), ("A", "root", 10.0), ("B", "root", 1.0))
    run = simulate(two, 2, Model(redis_seconds=1.0))
    assert run.end["B"] == pytest.approx(3.0) and run.makespan == pytest.approx(12.0)


def test_each_runner_warms_up_once():
    # 4 runners: the root 0-1.5 (warm-up 0.5); three cold runners take c0-c2 at 1.5 (to 4.0),
    # the root's runner c3 (1.5-3.5) then c4 (3.5-5.5); c5-c7 4.0-6.0
    fan = tree(("root", None, 1.0), *((f"c{i}", "root", 2.0) for i in range(8)))
    assert wall(fan, 4, warmup=0.5) == pytest.approx(6.0)
    assert wall(fan, 1, warmup=0.5) == pytest.approx(17.5)


def test_the_queue_is_first_in_first_out():
    # the root lists long then short; with one runner the long one's child waits for the short
    fifo = tree(("root", None, 1.0), ("long", "root", 5.0), ("short", "root", 1.0),
                ("grandchild", "long", 1.0))
    run = simulate(fifo, 1, Model())
    assert run.start["short"] == pytest.approx(6.0)
    assert run.start["grandchild"] == pytest.approx(7.0)


def test_overhead_measured_from_a_one_worker_trace(sample):
    assert measured_overhead(sample) == pytest.approx(0.1)


def test_trace_children_missing_from_the_trace_are_dropped_and_orphans_refused():
    tasks = load_trace({"tasks": [{"task": "a", "parent": None, "seconds": 1.0,
                                   "children": ["dropped"]}]})
    assert tasks["a"].children == [] and wall(tasks, 1) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="parent"):
        load_trace({"tasks": [{"task": "b", "parent": "gone", "seconds": 1.0}]})


def test_classification_tail_counts_classify_tasks_only():
    tasks = tree(("a", None, 1.0), ("c", "a", 3.0), ("s", "a", 1.0),
                 kinds={"c": "classify"})
    run = simulate(tasks, 2, Model())
    assert run.makespan == pytest.approx(4.0)
    assert classification_tail(tasks, run) == pytest.approx(2.0)


def test_warmup_estimated_from_the_two_prepaves_and_moved_to_each_runner():
    tasks = load_trace({"tasks": [
        {"task": "forward", "parent": None, "kind": "prepave", "seconds": 3.0, "started": 0.0,
         "children": ["forward.0"]},
        {"task": "inverse", "parent": None, "kind": "prepave", "seconds": 1.0, "started": 3.1,
         "children": []},
        {"task": "forward.0", "parent": "forward", "kind": "solve", "seconds": 5.0,
         "started": 4.2, "children": []}]})
    assert estimated_warmup(tasks) == pytest.approx(2.0)
    strip_warmup(tasks, 1, 2.0)
    assert tasks["forward"].seconds == pytest.approx(1.0)
    # 1 runner: the recorded 9 s again; 2 runners: both pay the warm-up
    assert wall(tasks, 1, warmup=2.0) == pytest.approx(9.0)
    assert wall(tasks, 2, warmup=2.0) == pytest.approx(8.0)
