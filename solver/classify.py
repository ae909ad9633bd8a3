"""Per-box classification: run tests until none can remove a candidate class, then witnesses.

A box starts with every class realisable for the model's ``(N, n)`` (all 21 for large enough
sizes; see ``solver.classes``).  The schedule is walked in order; a test is run only if it could
still remove a candidate and is not already known to be non-empty (a confirmed class or a test
with a found point implies its property).  Outcomes (docs/theory.md §4, §6):

* ``E`` only from a complete method: a Weyl certificate that one of its kernel conditions has no
  solution anywhere in the box, interval propagation emptying the box, or a paver run that
  finished with no solution and no open box;
* ``NE`` from Newton landing in the box, from a paver solution box, or from a paver run stopped
  by its box limit (unknown counts as non-empty).

A classification given a deadline (``solver.deadline``) raises ``DeadlineError`` once it has
passed, inside a test's paver run too: a box is classified in full or not at all, so its
result never depends on the time it was given.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from solver.certificates import box_margins, certified_empty
from solver.classes import CLASSES, Class, classes_for
from solver.deadline import DeadlineError, check
from solver.model import CONFIG, build_system
from solver.paver import Limits, Paver
from solver.system import ExpandedSystem
from solver.tests_spec import class_test, default_schedule, removes, spec
from solver.witness import (
    RESIDUAL_TOL,
    box_starts,
    clear_ranks,
    find_point,
    inside_box,
    polish,
    project,
    witness,
)

MAX_BOXES_PER_TEST = 2000
CHEAP_METHODS = ("weyl", "propagation", "newton")
METHODS = (*CHEAP_METHODS, "paver", "paver_limit")
WITNESS_STARTS = 2


@dataclass
class BoxClass:
    """The classification of one box: test outcomes, possible and confirmed classes."""

    tests: dict[str, str]
    candidates: list[Class]
    confirmed: list[Class]
    witnesses: list[dict]
    stats: dict = field(default_factory=dict)


@dataclass
class Region:
    """A box of model coordinates under classification and what is known of it so far.

    Holds its Weyl margins, its Newton starts (the centre, then fixed points of the box, each
    projected onto the configuration space at most once however many tests start from it), the
    remaining candidates, the test outcomes, the tests shown non-empty and the witnesses seen.
    """

    q_lo: np.ndarray
    q_hi: np.ndarray
    margins: dict
    config: ExpandedSystem
    points: list[np.ndarray]
    candidates: set[Class]
    projected: dict[int, np.ndarray] = field(default_factory=dict)
    tests: dict[str, str] = field(default_factory=dict)
    found: list[str] = field(default_factory=list)
    from_centre: set[str] = field(default_factory=set)
    seen: dict[Class, dict] = field(default_factory=dict)
    counts: Counter = field(default_factory=Counter)

    def start(self, k: int) -> np.ndarray:
        """The ``k``-th start projected onto the configuration space."""
        if k not in self.projected:
            self.projected[k] = project(self.config, self.points[k])
        return self.projected[k]


@dataclass
class Outcome:
    """A test's answer on a box, how it was decided, and the point that shows it non-empty."""

    result: str
    method: str
    x: np.ndarray | None = None


class Classifier:
    """Classifies boxes of one model; keeps one system and one paver per test across boxes."""

    def __init__(
        self,
        model,
        sigma: float,
        schedule: tuple[str, ...] | None = None,
        max_boxes_per_test: int = MAX_BOXES_PER_TEST,
    ):
        self.model = model
        self.sigma = sigma
        self.schedule = default_schedule() if schedule is None else tuple(schedule)
        self.max_boxes_per_test = max_boxes_per_test
        self.initial = [c for c in CLASSES if c in set(classes_for(model.N, model.n))]
        self._systems: dict[str, ExpandedSystem] = {}
        self._pavers: dict[str, Paver] = {}
        self.config = build_system(model, CONFIG)

    def system(self, test: str) -> ExpandedSystem:
        """The expanded system of a test (built once)."""
        if test not in self._systems:
            self._systems[test] = build_system(self.model, spec(test))
        return self._systems[test]

    def paver(self, test: str) -> Paver:
        """The paver of a test's system (built once, reused across boxes)."""
        if test not in self._pavers:
            self._pavers[test] = Paver(self.system(test))
        return self._pavers[test]

    def region(self, q_lo: np.ndarray, q_hi: np.ndarray, margins: dict | None = None) -> Region:
        """The box ``[q_lo, q_hi]`` with every class a candidate (margins computed unless given)."""
        q_lo, q_hi = np.asarray(q_lo, float), np.asarray(q_hi, float)
        if margins is None:
            margins = box_margins(self.model, q_lo, q_hi)
        points = box_starts(q_lo, q_hi, WITNESS_STARTS)
        return Region(q_lo, q_hi, margins, self.config, points, set(self.initial))

    def run_test(self, test: str, region: Region) -> Outcome:
        """Decide one test on one box (see :meth:`run_tests`)."""
        return self.run_tests(test, [region])[0]

    def run_tests(self, test: str, regions: list[Region],
                  deadline: float | None = None) -> list[Outcome]:
        """Decide one test on several boxes: Weyl certificates, interval propagation (one call
        for all of them; a box's result does not depend on the others), Newton, the paver;
        ``DeadlineError`` once ``deadline`` has passed."""
        outcomes: list[Outcome | None] = [
            Outcome("E", "weyl") if certified_empty(spec(test).kernels, r.margins) else None
            for r in regions
        ]
        undecided = [k for k, o in enumerate(outcomes) if o is None]
        if undecided:
            system, paver = self.system(test), self.paver(test)
            boxes = np.stack([system.box_from_q(regions[k].q_lo, regions[k].q_hi)
                              for k in undecided])
            lo, hi, empty = paver.propagate(boxes[:, 0], boxes[:, 1])
            for t, k in enumerate(undecided):
                outcomes[k] = (Outcome("E", "propagation") if empty[t] else
                               self._search(test, regions[k], boxes[t], np.stack([lo[t], hi[t]]),
                                            deadline))
        return outcomes

    def _search(self, test: str, region: Region, box: np.ndarray, contracted: np.ndarray,
                deadline: float | None) -> Outcome:
        """Decide a test that no certificate decided: Newton from the box centre, then a
        stop-at-first-solution paver run from the contracted box."""
        check(deadline)
        system = self.system(test)
        x = find_point(self.model, system, spec(test), box, [region.start(0)])
        if x is not None:
            return Outcome("NE", "newton", x)
        limits = Limits(first_solution=True, max_boxes=self.max_boxes_per_test,
                        deadline=deadline)
        result = self.paver(test).run(self.sigma, boxes=contracted[None], limits=limits)
        if result.timed_out:
            raise DeadlineError
        if len(result.solutions):
            start = result.solutions[0].mean(axis=0)
            return Outcome("NE", "paver", polish(system, box, start))
        if result.complete:
            return Outcome("E", "paver")
        return Outcome("NE", "paver_limit")

    def classify(self, q_lo: np.ndarray, q_hi: np.ndarray) -> BoxClass:
        """Classify the configurations in the box ``[q_lo, q_hi]`` of model coordinates."""
        return self.classify_many([(q_lo, q_hi)])[0]

    def classify_many(self, boxes: list[tuple[np.ndarray, np.ndarray]],
                      deadline: float | None = None) -> list[BoxClass]:
        """Classify several boxes, each test run on all the boxes that need it at once; every
        box gets the classification it gets alone (``stats["seconds"]`` is its share);
        ``DeadlineError`` once ``deadline`` has passed."""
        check(deadline)
        t0 = time.perf_counter()
        regions = [self.region(q_lo, q_hi) for q_lo, q_hi in boxes]
        for test in self.schedule:
            due = [r for r in regions if self._due(test, r)]
            for region, outcome in zip(due, self.run_tests(test, due, deadline), strict=True):
                self._apply(test, region, outcome)
        for region in regions:
            self._search_witnesses(region, deadline)
        seconds = (time.perf_counter() - t0) / max(len(regions), 1)
        return [self._result(region, seconds) for region in regions]

    def _due(self, test: str, region: Region) -> bool:
        """Whether a test must run on a box: it could remove a candidate and no earlier test
        or witness already implies it is non-empty (then it is recorded as such)."""
        if not removes(test) & region.candidates:
            return False
        if (any(removes(f) <= removes(test) for f in region.found)
                or region.seen.keys() & removes(test)):
            region.tests[test] = "NE"
            region.counts["implied"] += 1
            return False
        return True

    def _apply(self, test: str, region: Region, outcome: Outcome) -> None:
        """Record a test's outcome on a box: remove classes, or keep the point it found."""
        region.tests[test] = outcome.result
        region.counts[outcome.method] += 1
        if outcome.method not in ("weyl", "propagation"):
            region.from_centre.add(test)
        if outcome.result == "E":
            region.candidates -= removes(test)
        elif outcome.method != "paver_limit":
            region.found.append(test)
            if outcome.x is not None:
                self._record(outcome.x, region)

    def _search_witnesses(self, region: Region, deadline: float | None) -> None:
        """Search a witness for every candidate not yet seen, one class-specific test each."""
        searched: set[str] = set()
        for cls in [c for c in self.initial if c in region.candidates]:
            test = class_test(cls)
            if cls in region.seen or test in searched:
                continue
            searched.add(test)
            fresh = range(1 if test in region.from_centre else 0, WITNESS_STARTS)
            self._search_witness(cls, test, fresh, region, deadline)

    def _result(self, region: Region, seconds: float) -> BoxClass:
        """The classification of a box once every test and witness search is done."""
        counts = region.counts
        confirmed = [c for c in self.initial if c in region.candidates and c in region.seen]
        counts["witness_conflicts"] = len(region.seen.keys() - region.candidates)
        counts["tests_run"] = sum(counts[m] for m in METHODS)
        counts["seconds"] = seconds
        return BoxClass(
            tests=region.tests,
            candidates=[c for c in self.initial if c in region.candidates],
            confirmed=confirmed,
            witnesses=[region.seen[c] for c in confirmed],
            stats=dict(counts),
        )

    def _record(self, x: np.ndarray, region: Region) -> None:
        """Compute the class at a solution point and keep it as a witness if it is in the box."""
        q = x[: len(self.model.qnames)]
        inside = inside_box(q, region.q_lo, region.q_hi)
        cls, record = witness(self.model, q)
        if inside and cls and record["residual"] < RESIDUAL_TOL and clear_ranks(record):
            region.seen.setdefault(cls, record)

    def _search_witness(self, cls: Class, test: str, starts: range, region: Region,
                        deadline: float | None) -> None:
        """Newton on the class-specific test from the region's starts until a point of ``cls``
        turns up; every point found is recorded with its own class."""
        system = self.system(test)
        box = system.box_from_q(region.q_lo, region.q_hi)
        for k in starts:
            check(deadline)
            x = find_point(self.model, system, spec(test), box, [region.start(k)])
            if x is not None:
                self._record(x, region)
                if cls in region.seen:
                    return

    def refine(
        self, q_lo: np.ndarray, q_hi: np.ndarray, floor: float, deadline: float | None = None
    ) -> list[tuple[np.ndarray, np.ndarray, BoxClass]]:
        """Classify a box, bisecting ambiguous ones (several candidates) down to width ``floor``;
        ``DeadlineError`` once ``deadline`` has passed.

        A half left with no candidate has been shown free of singular configurations (T7 and
        T8 empty, or every class removed by complete tests) and is dropped.
        """
        q_lo, q_hi = np.asarray(q_lo, float), np.asarray(q_hi, float)
        first = self.classify_many([(q_lo, q_hi)], deadline)[0]
        return self._refine(q_lo, q_hi, first, floor, deadline)

    def _refine(self, q_lo, q_hi, result: BoxClass, floor: float, deadline: float | None) -> list:
        """Leaves of the refinement of a classified box."""
        widths = q_hi - q_lo
        if len(result.candidates) <= 1 or widths.max() <= floor:
            return [(q_lo, q_hi, result)]
        j = int(np.argmax(widths))
        mid = 0.5 * (q_lo[j] + q_hi[j])
        left_hi, right_lo = q_hi.copy(), q_lo.copy()
        left_hi[j] = right_lo[j] = mid
        leaves = []
        halves = ((q_lo, left_hi), (right_lo, q_hi))
        for (lo, hi), half in zip(halves, self.classify_many(halves, deadline), strict=True):
            if half.candidates:
                leaves += self._refine(lo, hi, half, floor, deadline)
        return leaves
