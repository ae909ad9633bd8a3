"""Benchmark the paver on the reference jobs; prints one markdown row per job (median of runs).

    python bench/bench_paver.py [--runs 3] [--jobs viviani-0.05,forward-0.1,...]

Each row: job, sigma, solution boxes, boxes processed, LPs per processed box, per-LP cost,
median wall seconds and median CPU seconds of one process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import time
from pathlib import Path

from solver.model import CONFIG, FORWARD, INVERSE, build_system, compile_mechanism, load_mechanism
from solver.paver import solve_paver

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
JOBS = {
    "viviani-0.05": ("viviani.json", CONFIG, 0.05),
    "viviani-0.01": ("viviani.json", CONFIG, 0.01),
    "config-printed-0.1": ("planar_2dof_printed.json", CONFIG, 0.1),
    "forward-0.1": ("planar_2dof.json", FORWARD, 0.1),
    "forward-0.05": ("planar_2dof.json", FORWARD, 0.05),
    "inverse-0.1": ("planar_2dof.json", INVERSE, 0.1),
    "inverse-0.05": ("planar_2dof.json", INVERSE, 0.05),
}


def run_job(name: str) -> dict:
    """One timed run of a job, from compiled system to solution boxes."""
    path, spec, sigma = JOBS[name]
    model = compile_mechanism(load_mechanism(EXAMPLES / path))
    system = build_system(model, spec)
    wall, cpu = time.perf_counter(), time.process_time()
    result = solve_paver(system, model).run(sigma)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    st = result.stats
    return {
        "sigma": sigma, "boxes": len(result.solutions), "processed": st.boxes_processed,
        "lps": st.lps, "lp_ms": 1e3 * st.lp_seconds / max(st.lps, 1), "wall": wall, "cpu": cpu,
    }


def commit() -> str:
    """Short hash of HEAD (with a + when the tree has changes)."""
    root = Path(__file__).resolve().parent.parent
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root,
                          capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "solver"], cwd=root,
                           capture_output=True, text=True).stdout.strip()
    return head + ("+" if dirty else "")


def main() -> None:
    """Run the selected jobs and print markdown rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--jobs", default="viviani-0.05,viviani-0.01,forward-0.1,inverse-0.1")
    args = parser.parse_args()
    head = commit()  # the code measured is the code imported now, not at print time
    print("| commit | cores | job | sigma | boxes | processed | LPs/box | ms/LP | wall s | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.jobs.split(","):
        runs = [run_job(name) for _ in range(args.runs)]
        r = runs[0]
        wall = statistics.median(x["wall"] for x in runs)
        cpu = statistics.median(x["cpu"] for x in runs)
        print(f"| {head} | {os.cpu_count()} | {name} | {r['sigma']} | {r['boxes']} | "
              f"{r['processed']} | {r['lps'] / max(r['processed'], 1):.2f} | "
              f"{r['lp_ms']:.3f} | {wall:.2f} | {cpu:.2f} |", flush=True)


if __name__ == "__main__":
    main()
