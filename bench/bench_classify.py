"""Benchmark solving and classifying a mechanism (the paper's example by default); a markdown row.

    python bench/bench_classify.py --sigma 0.1 --processes 1 [--mechanism M.json] [-o result.json]

Runs ``solver.pipeline.classify`` exactly as ``singmap classify`` does.  CPU seconds are those
of this process and its worker processes (each phase's own counter for the split between
solving and classifying); wall seconds are the phase's elapsed time.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

from bench_paver import commit

from solver.classify import CHEAP_METHODS
from solver.io import write_document
from solver.model import compile_mechanism, load_mechanism
from solver.pipeline import classify

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "planar_2dof.json"


def cpu_seconds() -> float:
    """CPU time of this process and its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    """Solve and classify, print a markdown row, optionally write the result document."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mechanism", type=Path, default=EXAMPLE)
    parser.add_argument("--sigma", type=float, default=0.1)
    parser.add_argument("--processes", type=int, default=1)
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    head = commit()
    model = compile_mechanism(load_mechanism(args.mechanism))
    wall, cpu = time.perf_counter(), cpu_seconds()
    document = classify(model, args.sigma, processes=args.processes)
    wall, cpu = time.perf_counter() - wall, cpu_seconds() - cpu
    if args.output:
        write_document(args.output, document)
    solve, stats = document["stats"]["solve"], document["stats"]["classify"]
    boxes = document["boxes"]
    tests = stats.get("tests_run", 0)
    cheap = sum(stats.get(m, 0) for m in CHEAP_METHODS)
    single = sum(len(b["candidates"]) == 1 for b in boxes) / max(len(boxes), 1)
    per_source = ", ".join(f"{s} {v['solution_boxes']}" for s, v in solve["systems"].items())
    print("| commit | cores | mechanism | processes | sigma | boxes | solve CPU s | solve wall s | "
          "classify CPU s | classify wall s | total CPU s | total wall s | tests/box | "
          "decided without paver | single candidate |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {head} | {os.cpu_count()} | {args.mechanism.name} | {args.processes} | "
          f"{args.sigma} | {len(boxes)} ({per_source}) | {solve['cpu_seconds']:.1f} | "
          f"{solve['seconds']:.1f} | {stats['cpu_seconds']:.1f} | {stats['seconds']:.1f} | "
          f"{cpu:.1f} | {wall:.1f} | {tests / max(len(boxes), 1):.2f} | "
          f"{cheap / max(tests, 1):.0%} | {single:.0%} |")


if __name__ == "__main__":
    main()
