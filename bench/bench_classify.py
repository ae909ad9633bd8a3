"""Benchmark solving and classifying the paper's example; prints one markdown row per run.

    python bench/bench_classify.py --sigma 0.1 --processes 1 [--sample 400]

The singular systems are solved in full.  With ``--sample K`` only K boxes (every
len/K-th box of the sorted cover) are classified and the classification time is extrapolated to
the whole cover; the row says so.  CPU seconds are this process's and its children's.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from collections import Counter
from pathlib import Path

from bench_paver import commit

from solver.classify import CHEAP_METHODS, Classifier
from solver.model import compile_mechanism, load_mechanism
from solver.pipeline import classify_records, solve

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "planar_2dof.json"


def cpu_seconds() -> float:
    """CPU time of this process and its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    """Solve, classify (all or a sample) and print a markdown row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sigma", type=float, default=0.1)
    parser.add_argument("--processes", type=int, default=1)
    parser.add_argument("--sample", type=int, default=0)
    args = parser.parse_args()
    head = commit()
    model = compile_mechanism(load_mechanism(EXAMPLE))
    wall, cpu = time.perf_counter(), cpu_seconds()
    records, _ = solve(model, "singular", args.sigma, processes=args.processes)
    solve_wall, solve_cpu = time.perf_counter() - wall, cpu_seconds() - cpu
    chosen = records
    if args.sample and args.sample < len(records):
        step = len(records) / args.sample
        chosen = [records[int(k * step)] for k in range(args.sample)]
    classifier = Classifier(model, args.sigma)
    wall, cpu = time.perf_counter(), cpu_seconds()
    classified = classify_records(classifier, model, chosen)
    scale = len(records) / max(len(chosen), 1)
    class_wall = (time.perf_counter() - wall) * scale
    class_cpu = (cpu_seconds() - cpu) * scale
    stats = Counter()
    for r in classified:
        stats.update({k: v for k, v in r["stats"].items() if isinstance(v, int | float)})
    tests = stats["tests_run"]
    certified = sum(stats[m] for m in CHEAP_METHODS)
    single = sum(len(r["candidates"]) == 1 for r in classified) / max(len(classified), 1)
    note = f"sample {len(chosen)}, extrapolated" if chosen is not records else "all boxes"
    print("| commit | cores | processes | sigma | boxes | solve CPU s | solve wall s | "
          "classify CPU s | tests/box | by certificate | single candidate | note |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {head} | {os.cpu_count()} | {args.processes} | {args.sigma} | {len(records)} | "
          f"{solve_cpu:.1f} | {solve_wall:.1f} | {class_cpu:.1f} | "
          f"{tests / max(len(classified), 1):.2f} | {certified / max(tests, 1):.0%} | "
          f"{single:.0%} | {note}; classify wall {class_wall:.1f} s (1 process) |")


if __name__ == "__main__":
    main()
