"""Benchmark the Newton step: ``min_norm_step`` against ``scipy.linalg.lstsq`` (gelsy).

    python bench/bench_newton.py --sigma 0.05 --sample 1500 3000 --rounds 20

Classifies the fixed sample of bench_classify once, recording the shape of every Newton step's
Jacobian and one Jacobian per shape. Then times both routines on that Jacobian in alternating
rounds of 200 calls (so a drift of the host's speed hits both alike) and weighs each shape's
median per-call time by its number of calls: the seconds each routine costs the sample.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.linalg
from bench_classify import EXAMPLE, sample_records
from bench_paver import commit

import solver.witness
from solver.classify import Classifier
from solver.model import Model, compile_mechanism, load_mechanism
from solver.run import classify_records

CALLS_PER_ROUND = 200


def recorded_steps(model: Model, sigma: float, records: list[dict]) -> tuple[Counter, dict]:
    """Calls per Jacobian shape while classifying ``records``, and one (J, F) per shape."""
    calls: Counter = Counter()
    examples: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    step = solver.witness.min_norm_step

    def recording(J: np.ndarray, F: np.ndarray) -> np.ndarray:
        """The step, counted by shape."""
        calls[J.shape] += 1
        examples.setdefault(J.shape, (J.copy(), F.copy()))
        return step(J, F)

    solver.witness.min_norm_step = recording
    try:
        classify_records(Classifier(model, sigma), model, records)
    finally:
        solver.witness.min_norm_step = step
    return calls, examples


def per_call_seconds(routines: dict[str, Callable[[], object]], rounds: int) -> dict[str, float]:
    """Median seconds per call of each routine over alternating rounds."""
    times: dict[str, list[float]] = {name: [] for name in routines}
    for _ in range(rounds):
        for name, routine in routines.items():
            started = time.perf_counter()
            for _ in range(CALLS_PER_ROUND):
                routine()
            times[name].append((time.perf_counter() - started) / CALLS_PER_ROUND)
    return {name: statistics.median(t) for name, t in times.items()}


def main() -> None:
    """Record the sample's Newton steps, time both routines, print one markdown row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mechanism", type=Path, default=EXAMPLE)
    parser.add_argument("--sigma", type=float, default=0.05)
    parser.add_argument("--sample", type=int, nargs=2, default=[1500, 3000],
                        metavar=("FORWARD", "INVERSE"))
    parser.add_argument("--rounds", type=int, default=20)
    args = parser.parse_args()
    model = compile_mechanism(load_mechanism(args.mechanism))
    records = sample_records(model, args.sigma, args.sample)
    calls, examples = recorded_steps(model, args.sigma, records)
    totals = Counter()
    for shape, (J, F) in examples.items():
        routines = {
            "lstsq": lambda J=J, F=F: scipy.linalg.lstsq(J, -F, lapack_driver="gelsy",
                                                         check_finite=False),
            "min_norm_step": lambda J=J, F=F: solver.witness.min_norm_step(J, F),
        }
        for name, seconds in per_call_seconds(routines, args.rounds).items():
            totals[name] += seconds * calls[shape]
    print("| commit | sigma | sample | boxes | Newton steps | shapes | lstsq s | "
          "min_norm_step s | saved |")
    print("|---|---|---|---|---|---|---|---|---|")
    saved = 1 - totals["min_norm_step"] / totals["lstsq"]
    print(f"| {commit()} | {args.sigma} | {args.sample[0]}, {args.sample[1]} | {len(records)} | "
          f"{sum(calls.values())} | {len(calls)} | {totals['lstsq']:.2f} | "
          f"{totals['min_norm_step']:.2f} | {saved:.0%} |")


if __name__ == "__main__":
    main()
