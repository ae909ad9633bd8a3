"""Benchmark solving and classifying a mechanism (the paper's example by default); a markdown row.

    python bench/bench_classify.py --sigma 0.1 --processes 1 [--mechanism M.json] [-o result.json]
    python bench/bench_classify.py --sigma 0.05 --sample 1500 3000 --runs 5

Runs ``jobs.pipeline.classify`` exactly as ``singmap classify`` does.  CPU seconds are those
of this process and its worker processes (each phase's own counter for the split between
solving and classifying); wall seconds are the phase's elapsed time.

With ``--sample F I`` it times the classification alone on a fixed sample instead: the solution
boxes the paver finds in the first F forward and I inverse boxes it processes (depth first, the
same boxes on every run), classified in this process ``--runs`` times; prints the median CPU.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time
from pathlib import Path

from bench_paver import commit

from jobs.pipeline import classify
from solver.classify import CHEAP_METHODS, Classifier
from solver.io import records_from_boxes, write_document
from solver.model import FORWARD, INVERSE, Model, build_system, compile_mechanism, load_mechanism
from solver.paver import Limits, solve_paver
from solver.run import classify_records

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
    parser.add_argument("--sample", type=int, nargs=2, metavar=("FORWARD", "INVERSE"))
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    head = commit()
    model = compile_mechanism(load_mechanism(args.mechanism))
    if args.sample:
        time_sample(model, args, head)
        return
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


def sample_records(model: Model, sigma: float, sample: list[int]) -> list[dict]:
    """Records of the solution boxes found in the first ``sample[0]`` forward and
    ``sample[1]`` inverse boxes the paver processes (depth first: the same boxes every run)."""
    records = []
    for spec, boxes in zip((FORWARD, INVERSE), sample, strict=True):
        system = build_system(model, spec)
        found = solve_paver(system, model).run(sigma, limits=Limits(max_boxes=boxes)).solutions
        records += records_from_boxes(model, system, found)
    return records


def time_sample(model: Model, args: argparse.Namespace, head: str) -> None:
    """Median CPU seconds of classifying a fixed sample of solution boxes; one markdown row."""
    records = sample_records(model, args.sigma, args.sample)
    seconds = []
    for _ in range(args.runs):
        classifier = Classifier(model, args.sigma)
        started = time.process_time()
        classify_records(classifier, model, [dict(r) for r in records])
        seconds.append(time.process_time() - started)
    median = statistics.median(seconds)
    every = ", ".join(f"{s:.1f}" for s in seconds)
    print("| commit | cores | mechanism | sigma | sample (forward, inverse processed) | boxes | "
          "runs | classify CPU s (median) | ms/box | every run s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {head} | {os.cpu_count()} | {args.mechanism.name} | {args.sigma} | "
          f"{args.sample[0]}, {args.sample[1]} | {len(records)} | {args.runs} | {median:.1f} | "
          f"{1000 * median / max(len(records), 1):.2f} | {every} |")


if __name__ == "__main__":
    main()
