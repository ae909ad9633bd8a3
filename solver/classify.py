"""Per-box classification: run tests until none can remove a candidate class, then witnesses.

A box starts with every class realisable for the model's ``(N, n)`` (all 21 for large enough
sizes; see ``solver.classes``).  The schedule is walked in order; a test is run only if it could
still remove a candidate and is not already known to be non-empty (a confirmed class or a test
with a found point implies its property).  Outcomes (THEORY.md §3):

* ``E`` only from a complete method: a Weyl certificate that one of its kernel conditions has no
  solution anywhere in the box, or a paver run that finished with no solution and no open box;
* ``NE`` from Newton landing in the box, from a paver solution box, or from a paver run stopped
  by its limits (unknown counts as non-empty).
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from solver.certificates import box_margins, certified_empty
from solver.classes import CLASSES, Class, classes_for
from solver.model import CONFIG, build_system
from solver.paver import Limits, Paver
from solver.system import ExpandedSystem
from solver.tests_spec import class_test, default_schedule, removes, spec
from solver.witness import (
    BOX_TOL,
    RESIDUAL_TOL,
    box_starts,
    clear_ranks,
    find_point,
    polish,
    witness,
)

MAX_BOXES_PER_TEST = 2000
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

    def run_test(self, test: str, q_lo: np.ndarray, q_hi: np.ndarray, margins: dict) -> Outcome:
        """Decide one test on a box: Weyl certificate, then Newton, then the paver."""
        if certified_empty(spec(test).kernels, margins):
            return Outcome("E", "weyl")
        system = self.system(test)
        box = system.box_from_q(q_lo, q_hi)
        x = find_point(self.model, self.config, system, spec(test), box, box_starts(q_lo, q_hi, 1))
        if x is not None:
            return Outcome("NE", "newton", x)
        limits = Limits(first_solution=True, max_boxes=self.max_boxes_per_test)
        result = self.paver(test).run(self.sigma, boxes=box[None], limits=limits)
        if len(result.solutions):
            start = result.solutions[0].mean(axis=0)
            return Outcome("NE", "paver", polish(system, box, start))
        if result.complete:
            return Outcome("E", "paver")
        return Outcome("NE", "paver_limit")

    def classify(self, q_lo: np.ndarray, q_hi: np.ndarray) -> BoxClass:
        """Classify the configurations in the box ``[q_lo, q_hi]`` of model coordinates."""
        t0 = time.perf_counter()
        q_lo, q_hi = np.asarray(q_lo, float), np.asarray(q_hi, float)
        margins = box_margins(self.model, q_lo, q_hi)
        candidates = set(self.initial)
        tests: dict[str, str] = {}
        found: list[str] = []
        from_centre: set[str] = set()
        seen: dict[Class, dict] = {}
        counts: Counter = Counter()
        for test in self.schedule:
            if not removes(test) & candidates:
                continue
            if any(removes(f) <= removes(test) for f in found) or seen.keys() & removes(test):
                tests[test] = "NE"
                counts["implied"] += 1
                continue
            outcome = self.run_test(test, q_lo, q_hi, margins)
            tests[test] = outcome.result
            if outcome.method != "weyl":
                from_centre.add(test)
            counts[outcome.method] += 1
            if outcome.result == "E":
                candidates -= removes(test)
            elif outcome.method != "paver_limit":
                found.append(test)
                if outcome.x is not None:
                    self._record(outcome.x, q_lo, q_hi, seen)
        starts = box_starts(q_lo, q_hi, WITNESS_STARTS)
        searched: set[str] = set()
        for cls in [c for c in self.initial if c in candidates]:
            test = class_test(cls)
            if cls in seen or test in searched:
                continue
            searched.add(test)
            fresh = starts[1:] if test in from_centre else starts
            self._search_witness(cls, test, fresh, q_lo, q_hi, seen)
        confirmed = [c for c in self.initial if c in candidates and c in seen]
        counts["witness_conflicts"] = len(seen.keys() - candidates)
        counts["tests_run"] = sum(counts[m] for m in ("weyl", "newton", "paver", "paver_limit"))
        counts["seconds"] = time.perf_counter() - t0
        return BoxClass(
            tests=tests,
            candidates=[c for c in self.initial if c in candidates],
            confirmed=confirmed,
            witnesses=[seen[c] for c in confirmed],
            stats=dict(counts),
        )

    def _record(self, x: np.ndarray, q_lo: np.ndarray, q_hi: np.ndarray, seen: dict) -> None:
        """Compute the class at a solution point and keep it as a witness if it is in the box."""
        q = x[: len(self.model.qnames)]
        inside = np.all(q >= q_lo - BOX_TOL) and np.all(q <= q_hi + BOX_TOL)
        cls, record = witness(self.model, q)
        if inside and cls and record["residual"] < RESIDUAL_TOL and clear_ranks(record):
            seen.setdefault(cls, record)

    def _search_witness(
        self, cls: Class, test: str, starts: list, q_lo: np.ndarray, q_hi: np.ndarray, seen: dict
    ) -> None:
        """Newton on the class-specific test from the given starts until a point of ``cls`` turns
        up; every point found is recorded with its own class."""
        system = self.system(test)
        box = system.box_from_q(q_lo, q_hi)
        for q in starts:
            x = find_point(self.model, self.config, system, spec(test), box, [q])
            if x is not None:
                self._record(x, q_lo, q_hi, seen)
                if cls in seen:
                    return

    def refine(
        self, q_lo: np.ndarray, q_hi: np.ndarray, floor: float
    ) -> list[tuple[np.ndarray, np.ndarray, BoxClass]]:
        """Classify a box, bisecting ambiguous ones (several candidates) down to width ``floor``.

        A half left with no candidate has been shown free of singular configurations (T7 and
        T8 empty, or every class removed by complete tests) and is dropped.
        """
        q_lo, q_hi = np.asarray(q_lo, float), np.asarray(q_hi, float)
        return self._refine(q_lo, q_hi, self.classify(q_lo, q_hi), floor)

    def _refine(self, q_lo, q_hi, result: BoxClass, floor: float) -> list:
        """Leaves of the refinement of a classified box."""
        widths = q_hi - q_lo
        if len(result.candidates) <= 1 or widths.max() <= floor:
            return [(q_lo, q_hi, result)]
        j = int(np.argmax(widths))
        mid = 0.5 * (q_lo[j] + q_hi[j])
        left_hi, right_lo = q_hi.copy(), q_lo.copy()
        left_hi[j] = right_lo[j] = mid
        leaves = []
        for lo, hi in ((q_lo, left_hi), (right_lo, q_hi)):
            half = self.classify(lo, hi)
            if half.candidates:
                leaves += self._refine(lo, hi, half, floor)
        return leaves
