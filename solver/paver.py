"""Branch-and-prune over a frontier of boxes (docs/theory.md §7): contract, then stop or bisect.

A box is contracted by interval propagation and, while that still shrinks it significantly, by
the LP shrink.  An empty box is dropped, a box whose y variables are all narrower than ``sigma``
is a solution box (unless the paver's prover shows it empty), any other box is bisected
(:meth:`Paver.split_variable`).  Boxes are processed in batches (propagation is vectorised over
a batch) but each box's subtree depends on that box alone, so runs split over processes or
machines give the same solution boxes.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from solver.contractors import KernelContractor, Linearization, LPShrink, Propagation
from solver.deadline import DeadlineError, check
from solver.model import build_system, other_side
from solver.smear import largest_smear, widest
from solver.system import ExpandedSystem

RHO = 0.9
BATCH = 32
MAX_CHEAP_ROUNDS = 8
LP_FACTOR = 8.0
KERNEL_LP_FACTOR = 1.0
KERNEL_LP_FLOOR = 0.2
NARROW_FACTOR = 2.0
SPLIT_WIDTH = 0.4
PROOF_MAX_BOXES = 200
PROOF_NEWTON_ITERATIONS = 4


@dataclass(frozen=True)
class Limits:
    """When a run stops early: processed boxes, wall seconds (checked before each box), the
    first solution box, or a ``deadline`` (``solver.deadline``: a ``time.monotonic()`` value,
    checked inside a box's LP shrink too)."""

    max_boxes: int | None = None
    max_seconds: float | None = None
    first_solution: bool = False
    deadline: float | None = None


@dataclass
class PaveStats:
    """Counters of one run."""

    boxes_processed: int = 0
    splits: int = 0
    empty_by_propagation: int = 0
    empty_by_weyl: int = 0
    empty_by_lp: int = 0
    empty_by_subpaving: int = 0
    lp_uncertified: int = 0
    lps: int = 0
    lp_seconds: float = 0.0
    solutions: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict:
        """The counters as a JSON-ready dict."""
        return asdict(self)


@dataclass
class PaveResult:
    """Solution boxes, the open frontier left by a limit, counters, and whether the run's
    deadline stopped it."""

    solutions: np.ndarray
    frontier: np.ndarray
    stats: PaveStats = field(default_factory=PaveStats)
    timed_out: bool = False

    @property
    def complete(self) -> bool:
        """True when no box was left open: the solution boxes cover every solution."""
        return len(self.frontier) == 0


def bisect(box: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Split a box at the midpoint of its variable ``j``."""
    mid = 0.5 * (box[0, j] + box[1, j])
    left, right = box.copy(), box.copy()
    left[1, j] = mid
    right[0, j] = mid
    return left, right


class Paver:
    """Solve one system over boxes; keeps the system's contractors (and LP model) for reuse."""

    def __init__(self, system: ExpandedSystem, measure: str = "y", lp_factor: float = LP_FACTOR,
                 lp_floor: float = 0.0, kernel: KernelContractor | None = None,
                 prover: EmptinessProof | None = None):
        """``measure`` says which variables are bisected and held against sigma: ``"y"`` all
        y variables (kernel vectors included), ``"q"`` only the model coordinates;
        ``kernel`` drops the boxes on which a kernel matrix provably keeps full rank and
        narrows the kernel vectors of the others; ``prover`` drops the boxes under sigma whose
        model coordinates it proves free of solutions."""
        self.system = system
        self.kernel = kernel
        self.prover = prover
        self.n_split = {"y": system.n_y, "q": system.n_q}[measure]
        self.propagate = Propagation(system)
        self.linearize = Linearization(system)
        self.lp = LPShrink(system)
        self.lp_factor = lp_factor
        self.lp_floor = lp_floor
        self.model_lp = None
        if kernel is not None:
            part, self.model_columns = system.model_part
            self.model_lp = LPShrink(part)
            self.xi = np.arange(system.n_q, system.n_y)

    def full_lp_width(self, sigma: float) -> float:
        """Boxes at least this wide get full LP shrinks, narrower ones one LP pair."""
        return max(self.lp_factor * sigma, self.lp_floor)

    def sizes(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Width of the widest splittable variable of each box."""
        n = self.n_split
        return (hi[..., :n] - lo[..., :n]).max(axis=-1)

    def _cheap(self, lo: np.ndarray, hi: np.ndarray, sigma: float):
        """Propagation, the kernel contractor and linearization on a batch, the first and last
        alternated while a box shrinks enough; also returns which boxes the kernel contractor
        emptied (its Weyl certificate)."""
        lo, hi, empty = self.propagate(lo, hi)
        certified = np.zeros(len(lo), dtype=bool)
        if self.kernel is not None and not empty.all():
            live = ~empty
            lo[live], hi[live], certified[live] = self.kernel(lo[live], hi[live])
            empty |= certified
        active = ~empty & (self.sizes(lo, hi) >= sigma)
        for _ in range(MAX_CHEAP_ROUNDS):
            (idx,) = np.nonzero(active)
            if not len(idx):
                break
            before = self.sizes(lo[idx], hi[idx])
            l2, h2, e2 = self.linearize(lo[idx], hi[idx])
            l2, h2, e3 = self.propagate(np.where(e2[:, None], lo[idx], l2),
                                        np.where(e2[:, None], hi[idx], h2))
            lo[idx], hi[idx] = l2, h2
            empty[idx] |= e2 | e3
            after = self.sizes(l2, h2)
            active[idx] = ~empty[idx] & (after < RHO * before) & (after >= sigma)
        return lo, hi, empty, certified

    def _holds_solution(self, lo: np.ndarray, hi: np.ndarray, empty: np.ndarray,
                        sigma: float) -> np.ndarray:
        """Which small boxes of a batch visibly hold a solution: their LP pair is skipped."""
        sizes = self.sizes(lo, hi)
        small = ~empty & (sizes >= sigma) & (sizes < self.full_lp_width(sigma))
        solved = np.zeros(len(lo), dtype=bool)
        if small.any():
            solved[small] = self.linearize.holds_solution(lo[small], hi[small])
        return solved

    def _contract_lp(self, lo: np.ndarray, hi: np.ndarray, sigma: float, stats: PaveStats,
                     deadline: float | None = None):
        """LP-shrink a box (then the cheap contractors) until it stalls; ``None`` if empty,
        ``DeadlineError`` once ``deadline`` has passed.

        Below ``lp_factor * sigma`` a box gets one LP pair, on its widest variable: that is the
        LP's feasibility test (most small boxes it empties, it empties there) at a fraction of a
        full shrink's cost.  A full shrink of a box under ``NARROW_FACTOR * sigma`` is one
        round over the variables still wider than sigma: it is there to bring the box under
        sigma or prove it empty, and its other variables need not shrink for that.  On a
        kernel system, a box at least ``SPLIT_WIDTH`` wide gets split shrinks instead
        (:meth:`_split_shrink`), repeated like full ones.
        """
        while True:
            size = float(self.sizes(lo, hi))
            if size < sigma:
                return lo, hi
            split = self._wide(size)
            small = not split and size < self.full_lp_width(sigma)
            narrow = not split and not small and size < NARROW_FACTOR * sigma
            before = self._lp_counts()
            try:
                if split:
                    shrunk = self._split_shrink(lo, hi, 0.5 * sigma, deadline)
                else:
                    shrunk = self.lp.shrink(lo, hi, min_width=sigma if narrow else 0.5 * sigma,
                                            max_vars=1 if small else None, deadline=deadline)
            finally:
                counts = self._lp_counts()
                stats.lps += counts[0] - before[0]
                stats.lp_seconds += counts[1] - before[1]
                stats.lp_uncertified += counts[2] - before[2]
            if shrunk is None:
                stats.empty_by_lp += 1
                return None
            lo2, hi2, empty = self.propagate(shrunk[0][None], shrunk[1][None])
            if empty[0]:
                stats.empty_by_propagation += 1
                return None
            lo, hi = lo2[0], hi2[0]
            if small or narrow or float(self.sizes(lo, hi)) > RHO * size:
                return lo, hi

    def _lp_counts(self) -> tuple[int, float, int]:
        """LPs solved, their seconds and the uncertified ones so far, over both LP shrinks."""
        shrinks = [self.lp] if self.model_lp is None else [self.lp, self.model_lp]
        return (sum(s.lps for s in shrinks), sum(s.seconds for s in shrinks),
                sum(s.uncertified for s in shrinks))

    def _split_shrink(self, lo: np.ndarray, hi: np.ndarray, min_width: float,
                      deadline: float | None = None):
        """Shrink the model coordinates over the LP of the system's model part (half the
        columns, under half the rows) and then only the kernel vectors over the system's own LP;
        ``None`` if either proves the box empty.  On wide boxes the kernel rows add little to
        the bounds of q (they bound it only near the singular set), and the kernel vectors'
        bounds, which they do give, are what the box's children build their relaxations on."""
        cols = self.model_columns
        part = self.model_lp.shrink(lo[cols], hi[cols], min_width=min_width, deadline=deadline)
        if part is None:
            return None
        lo, hi = lo.copy(), hi.copy()
        lo[cols], hi[cols] = part
        return self.lp.shrink(lo, hi, min_width=min_width, variables=self.xi, deadline=deadline)

    def split_variable(self, box: np.ndarray) -> int:
        """The variable a box is bisected on: on a kernel system, a box at least
        ``SPLIT_WIDTH`` wide is halved in its coordinate of largest smear
        (``solver.smear``), any other box in its widest."""
        if self._wide(float(self.sizes(box[0], box[1]))):
            return largest_smear(self.system, box, self.n_split)
        return widest(box, self.n_split)

    def _wide(self, size: float) -> bool:
        """Whether a box of this size gets split shrinks and is bisected by smear: a kernel
        system's box at least ``SPLIT_WIDTH`` wide."""
        return self.model_lp is not None and size >= SPLIT_WIDTH

    def run(self, sigma: float, boxes: np.ndarray | None = None,
            limits: Limits = Limits()) -> PaveResult:
        """Pave ``boxes`` (default: the initial box) down to solution boxes narrower than sigma.

        ``limits.max_seconds`` is checked before each box, ``limits.deadline`` inside a box's
        LP shrink too: a box whose shrink the deadline stops goes back on the frontier as it
        was before its batch was contracted, so what a run returns depends on which box it
        stopped before, never on how far into a box it got.  (A slice of a run is bounded by
        ``max_seconds``, not by a deadline: a box that takes longer than a slice then still
        gets done, where a deadline would stop it in every slice.)"""
        t0 = time.perf_counter()
        stats = PaveStats()
        stack = list(self.system.initial_box[None] if boxes is None else np.asarray(boxes, float))
        stack.reverse()
        solutions: list[np.ndarray] = []
        cut = timed_out = False
        while stack and not cut:
            batch = [stack.pop() for _ in range(min(BATCH, len(stack)))]
            lo, hi, empty, certified = self._cheap(np.stack([b[0] for b in batch]),
                                                   np.stack([b[1] for b in batch]), sigma)
            solved = self._holds_solution(lo, hi, empty, sigma)
            children: list[np.ndarray] = []
            done = len(batch)
            for t in range(len(batch)):
                if _limit_reached(limits, stats, t0, solutions):
                    done = t
                    break
                try:
                    check(limits.deadline)
                    box = self._box_outcome(lo[t], hi[t], empty[t], certified[t], solved[t],
                                            sigma, stats, limits.deadline)
                except DeadlineError:
                    done, timed_out = t, True
                    break
                stats.boxes_processed += 1
                if box is None:
                    continue
                if float(self.sizes(*box)) < sigma:
                    solutions.append(np.stack(box))
                    continue
                stats.splits += 1
                box = np.stack(box)
                children.extend(bisect(box, self.split_variable(box)))
            stack.extend(reversed(children + batch[done:]))
            cut = done < len(batch)
        stats.solutions = len(solutions)
        stats.seconds = time.perf_counter() - t0
        n_x = self.system.n_x
        return PaveResult(
            solutions=np.array(solutions).reshape(-1, 2, n_x),
            frontier=np.array(stack[::-1]).reshape(-1, 2, n_x),
            stats=stats,
            timed_out=timed_out,
        )

    def _box_outcome(self, lo: np.ndarray, hi: np.ndarray, empty: bool, certified: bool,
                     solved: bool, sigma: float, stats: PaveStats, deadline: float | None):
        """A box of a contracted batch after its LP shrink: ``(lo, hi)``, or ``None`` if it
        was proven empty (counted in ``stats`` by the contractor that emptied it)."""
        if certified:
            stats.empty_by_weyl += 1
            return None
        if empty:
            stats.empty_by_propagation += 1
            return None
        if solved:
            return lo, hi
        box = self._contract_lp(lo, hi, sigma, stats, deadline)
        if box is not None and self._proved_empty(box, sigma, deadline):
            stats.empty_by_subpaving += 1
            return None
        return box

    def _proved_empty(self, box: tuple[np.ndarray, np.ndarray], sigma: float,
                      deadline: float | None) -> bool:
        """Whether the prover shows a box under sigma free of solutions (not tried on a box
        where Newton from its middle finds one)."""
        lo, hi = box
        if self.prover is None or float(self.sizes(lo, hi)) >= sigma:
            return False
        if self.linearize.holds_solution(lo[None], hi[None], PROOF_NEWTON_ITERATIONS)[0]:
            return False
        n_q = self.system.n_q
        return self.prover(lo[:n_q], hi[:n_q], sigma, deadline)


class EmptinessProof:
    """Proves boxes of model coordinates free of the solutions of a system: a run of its paver
    over the box, stopped at its first solution box or after ``PROOF_MAX_BOXES`` boxes, that
    ends with neither (a run that stops early proves nothing)."""

    def __init__(self, paver: Paver):
        self.paver = paver

    def __call__(self, q_lo: np.ndarray, q_hi: np.ndarray, sigma: float,
                 deadline: float | None = None) -> bool:
        """Whether ``[q_lo, q_hi]`` provably holds no solution; ``DeadlineError`` once
        ``deadline`` has passed."""
        box = self.paver.system.box_from_q(q_lo, q_hi)
        limits = Limits(first_solution=True, max_boxes=PROOF_MAX_BOXES, deadline=deadline)
        result = self.paver.run(sigma, box[None], limits)
        if result.timed_out:
            raise DeadlineError
        return result.complete and not len(result.solutions)


def _limit_reached(limits: Limits, stats: PaveStats, t0: float, solutions: list) -> bool:
    """Whether a box, time or solution limit stops the run before the next box."""
    if limits.first_solution and solutions:
        return True
    if limits.max_boxes is not None and stats.boxes_processed >= limits.max_boxes:
        return True
    return limits.max_seconds is not None and time.perf_counter() - t0 >= limits.max_seconds


def solve_paver(system: ExpandedSystem, model) -> Paver:
    """The paver of a solve (CLI and workers alike) of a system built from ``model``.

    Sigma is held against the model coordinates, the mechanism's own variables, so a kernel
    vector need not be resolved to sigma.  On systems with kernel vectors the kernel contractor
    drops boxes where the kernel's matrix provably keeps full rank and narrows the kernel
    vectors of the others to the tube the Weyl bound leaves them, and full LP shrinks go down
    to ``KERNEL_LP_FACTOR * sigma`` but not below boxes ``KERNEL_LP_FLOOR`` wide, where the
    relaxed bilinear kernel equations make them pay (forward system at 0.1: 23 % fewer boxes
    than with ``LP_FACTOR``, against 1 % on the configuration space for 2.6x the time; without
    the floor, the inverse system at 0.05 gave every box of its fold surface a full shrink and
    did not finish in 46 minutes).  Above the floor they go down to sigma itself: at coarse
    sigma a box that is only propagated under sigma is mostly empty (the 3-RPR at 0.3: 26,643
    boxes, 47 % with no singularity, against 8,429 and 20 % with these shrinks).  Boxes at
    least ``SPLIT_WIDTH`` wide get split shrinks (:meth:`Paver._split_shrink`): at sigma 0.3
    the paper's example 20 % and the 3-RPR 17 % faster, with 6 % and 11 % fewer boxes.  Such
    boxes are also bisected where the equations vary most (:meth:`Paver.split_variable`): 6 %
    fewer boxes for the paper's example at sigma 0.1, 14 % for the 3-RPR at 0.3.  A box that
    comes under sigma is dropped if the system with its kernel on the other side of the matrix
    proves it empty (:class:`EmptinessProof`, ``solver.model.other_side``)."""
    if not system.kernels:
        return Paver(system, measure="q")
    return Paver(system, measure="q", lp_factor=KERNEL_LP_FACTOR, lp_floor=KERNEL_LP_FLOOR,
                 kernel=KernelContractor(model, system), prover=_other_side_proof(system, model))


def _other_side_proof(system: ExpandedSystem, model) -> EmptinessProof | None:
    """The emptiness proof of a solve's boxes by the system with its kernel on the other side
    of its matrix (``solver.model.other_side``), when that has the same solutions."""
    spec = other_side(model, system.source, system.kernels)
    if spec is None:
        return None
    dual = build_system(model, spec)
    return EmptinessProof(Paver(dual, kernel=KernelContractor(model, dual)))


def pave(system: ExpandedSystem, sigma: float, boxes: np.ndarray | None = None,
         limits: Limits = Limits()) -> PaveResult:
    """One-shot paving of a system (builds a fresh :class:`Paver`)."""
    return Paver(system).run(sigma, boxes, limits)
