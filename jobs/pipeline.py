"""In-process solve and classify over a local process pool: the embedded default of the CLI.

Each system is paved by the tasks of the frontier policy the RQ workers use (jobs.frontier,
default settings): a pre-pave of the initial box dealt into tasks, each task one time slice whose
open frontier is dealt into new tasks, so long branches spread over all processes.  The paver is
deterministic per box, so the solution boxes do not depend on the number of processes (nor on
where the tasks ran); records are sorted by :func:`sort_records`.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context

import numpy as np

from jobs.frontier import DEFAULT, stays_open
from solver.classify import CHEAP_METHODS, Classifier
from solver.io import records_from_boxes, result_document, sort_records
from solver.model import Model, build_system, compile_mechanism, load_mechanism
from solver.paver import Limits, solve_paver
from solver.progress import Progress
from solver.run import SPECS, SYSTEMS, classify_until
from solver.system import ExpandedSystem

_worker: dict = {}


def solve(
    model: Model,
    system: str = "config",
    sigma: float = 0.1,
    limits: Limits | None = None,
    processes: int | None = None,
    show_progress: bool = False,
) -> tuple[list[dict], dict]:
    """Solution boxes of ``system`` ("config", "forward", "inverse" or "singular") as records."""
    started = time.monotonic()
    systems = _build_systems(model, SYSTEMS[system])
    processes = processes or os.cpu_count() or 1
    with _executor(model, tuple(systems), sigma, False, processes) as executor:
        records, stats = _solve_systems(
            executor, model, systems, sigma, limits or Limits(), show_progress
        )
    return sort_records(model, records), {
        **stats,
        "seconds": time.monotonic() - started,
        "processes": processes,
    }


def classify(
    model: Model,
    sigma: float = 0.1,
    processes: int | None = None,
    refine_floor: float | None = None,
    limits: Limits | None = None,
    show_progress: bool = False,
) -> dict:
    """The result document: the forward and inverse singularity boxes, each one classified;
    ``limits.max_seconds`` bounds solving and classifying together."""
    started = time.monotonic()
    limits = limits or Limits()
    systems = _build_systems(model, SYSTEMS["singular"])
    processes = processes or os.cpu_count() or 1
    with _executor(model, tuple(systems), sigma, True, processes) as executor:
        records, solve_stats = _solve_systems(
            executor, model, systems, sigma, limits, show_progress
        )
        records, classify_stats = _classify_records(
            executor, records, refine_floor, processes, show_progress, _deadline(started, limits)
        )
    stats = {
        "seconds": time.monotonic() - started,
        "processes": processes,
        "solve": solve_stats,
        "classify": classify_stats,
    }
    options = {"sigma": sigma, "classify": True, "max_boxes": limits.max_boxes,
               "max_seconds": limits.max_seconds, "refine_floor": refine_floor}
    complete = solve_stats["complete"] and not classify_stats["unclassified_boxes"]
    return result_document(model, sort_records(model, records), stats, options, complete)


def _init_worker(mechanism: dict, sources: tuple[str, ...], sigma: float, classify: bool) -> None:
    """Build, once per process, the model, a paver per system and the classifier."""
    model = compile_mechanism(load_mechanism(mechanism))
    _worker["model"] = model
    _worker["pavers"] = {name: solve_paver(build_system(model, SPECS[name]), model)
                         for name in sources}
    if classify:
        _worker["classifier"] = Classifier(model, sigma)


def _pave_task(
    source: str, boxes: np.ndarray, sigma: float, first: bool, budget: int | None,
    deadline: float | None
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Pave boxes of one system in this process, as the frontier policy limits the pre-pave
    (``first``) or a slice from when the task starts (a ``time.monotonic()`` deadline, which
    is system-wide); solution boxes, open frontier, stats."""
    result = _worker["pavers"][source].run(sigma, boxes, DEFAULT.limits(first, budget, deadline))
    return result.solutions, result.frontier, result.stats.as_dict()


def _classify_task(records: list[dict], refine_floor: float | None,
                   deadline: float | None) -> tuple[list[dict], list[dict]]:
    """Classify records in this process (refining ambiguous boxes down to ``refine_floor``)
    until ``deadline``: the classified records and those left unclassified."""
    leaves, done = classify_until(_worker["classifier"], _worker["model"], records,
                                  refine_floor, deadline)
    return leaves, records[done:]


class _InlineExecutor(Executor):
    """Runs each task at once in the calling process (the one-process case)."""

    def submit(self, fn: Callable, /, *args: object, **kwargs: object) -> Future:
        """Run ``fn`` now and return its finished future."""
        future: Future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


@contextmanager
def _executor(
    model: Model, sources: tuple[str, ...], sigma: float, classify: bool, processes: int
) -> Iterator[Executor]:
    """An executor whose processes hold the pavers (and classifier) of a run."""
    init_args = (model.mechanism.model_dump(mode="json"), sources, sigma, classify)
    if processes <= 1:
        _init_worker(*init_args)
        try:
            yield _InlineExecutor()
        finally:
            _worker.clear()
        return
    context = get_context("fork")
    with ProcessPoolExecutor(processes, context, _init_worker, init_args) as pool:
        yield pool


def _build_systems(model: Model, sources: tuple[str, ...]) -> dict[str, ExpandedSystem]:
    """The expanded systems of a run by source name (raises MechanismError before any work)."""
    return {source: build_system(model, SPECS[source]) for source in sources}


def _solve_systems(
    executor: Executor,
    model: Model,
    systems: dict[str, ExpandedSystem],
    sigma: float,
    limits: Limits,
    show_progress: bool,
) -> tuple[list[dict], dict]:
    """Records and stats of every system of a run (``seconds`` elapsed, ``cpu_seconds`` the
    pavers' own time summed over processes)."""
    started = time.monotonic()
    records: list[dict] = []
    per_source = {}
    deadline = _deadline(started, limits)
    for source, system in systems.items():
        progress = Progress(f"solve {source}", show_progress)
        left = None if deadline is None else max(0.0, deadline - time.monotonic())
        solutions, open_boxes, stats = _pave(
            executor, source, system.initial_box, sigma,
            Limits(max_boxes=limits.max_boxes, max_seconds=left), progress
        )
        records += records_from_boxes(model, system, solutions)
        per_source[source] = {**stats, "solution_boxes": len(solutions), "open_boxes": open_boxes}
        progress.finish(f"{len(solutions)} boxes, {stats.get('boxes_processed', 0)} processed")
    totals = _sum_stats(per_source.values())
    return records, {**totals, "complete": totals["open_boxes"] == 0, "systems": per_source,
                     "seconds": time.monotonic() - started}


def _pave(
    executor: Executor,
    source: str,
    box: np.ndarray,
    sigma: float,
    limits: Limits,
    progress: Progress,
) -> tuple[np.ndarray, int, dict]:
    """Pave one box with the tasks of the frontier policy (jobs.frontier, as the RQ workers do):
    solution boxes, number of open boxes, summed stats.

    ``running`` maps each task to whether it is the pre-pave and its box budget, so the tasks
    together never exceed ``limits.max_boxes``.
    """
    deadline = None if limits.max_seconds is None else time.monotonic() + limits.max_seconds
    totals: Counter = Counter()
    solutions = [np.empty((0, *box.shape))]
    open_boxes = 0
    running = {executor.submit(_pave_task, source, box[None], sigma, True, limits.max_boxes,
                               deadline): (True, limits.max_boxes)}
    while running:
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            prepave, budget = running.pop(future)
            found, frontier, stats = future.result()
            solutions.append(found)
            stats["cpu_seconds"] = stats.pop("seconds")
            totals.update(_numbers(stats))
            left = None if budget is None else max(0, budget - stats["boxes_processed"])
            seconds = None if deadline is None else deadline - time.monotonic()
            for part, share in DEFAULT.split(prepave, frontier, left):
                if stays_open(share, seconds):
                    open_boxes += len(part)
                    continue
                task = executor.submit(_pave_task, source, part, sigma, False, share, deadline)
                running[task] = (False, share)
        found_so_far = sum(len(s) for s in solutions)
        progress.update(int(totals["boxes_processed"]), note=f"processed, {found_so_far} boxes")
    return np.concatenate(solutions), open_boxes, dict(totals)


def _classify_records(
    executor: Executor,
    records: list[dict],
    refine_floor: float | None,
    processes: int,
    show_progress: bool,
    deadline: float | None = None,
) -> tuple[list[dict], dict]:
    """Classify records in chunks spread over the executor's processes; records not classified
    by ``deadline`` (a ``time.monotonic()`` value) are left unclassified."""
    started = time.monotonic()
    progress = Progress("classify", show_progress)
    size = max(1, min(32, math.ceil(len(records) / (8 * processes))))
    chunks = iter([records[k : k + size] for k in range(0, len(records), size)])
    running: deque[Future] = deque()
    classified: list[dict] = []
    unclassified: list[dict] = []
    while True:
        while len(running) < 2 * processes and (deadline is None or time.monotonic() < deadline):
            chunk = next(chunks, None)
            if chunk is None:
                break
            running.append(executor.submit(_classify_task, chunk, refine_floor, deadline))
        if not running:
            break
        leaves, left = running.popleft().result()
        classified += leaves
        unclassified += left
        progress.update(min(len(classified), len(records)), len(records))
    unclassified += [record for chunk in chunks for record in chunk]
    stats = _sum_stats(r["stats"] for r in classified)
    stats["unclassified_boxes"] = len(unclassified)
    stats["cpu_seconds"] = stats.pop("seconds", 0.0)
    stats["decided_by_certificates"] = sum(stats.get(m, 0) for m in CHEAP_METHODS)
    stats["seconds"] = time.monotonic() - started
    progress.finish(f"{len(records)} boxes classified into {len(classified)}")
    return classified + unclassified, stats


def _deadline(started: float, limits: Limits) -> float | None:
    """The ``time.monotonic()`` by which a run started at ``started`` must end (None: no limit)."""
    if limits.max_seconds is None:
        return None
    return started + limits.max_seconds


def _sum_stats(dicts: Iterable[dict]) -> dict:
    """Sum of the numeric entries of several stats dicts."""
    total: Counter = Counter()
    for stats in dicts:
        total.update(_numbers(stats))
    return dict(total)


def _numbers(stats: dict) -> dict:
    """The numeric (non-boolean) entries of a stats dict."""
    return {
        k: v for k, v in stats.items() if isinstance(v, int | float) and not isinstance(v, bool)
    }
