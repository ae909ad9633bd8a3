"""How closely `--max-seconds` holds: `singmap classify MECH --max-seconds T` for several T; a
markdown table.

    python bench/bench_deadline.py tests/data/gough_stewart_6dof.json --limits 20 60 120

Each run is a fresh process (`python -m singmap classify MECH --sigma S --max-seconds T`, two
processes by default, as a user runs it); its wall seconds from start to exit, the CPU seconds
of it and its children (``os.wait4`` and ``RUSAGE_CHILDREN``), its exit status (3: truncated)
and the boxes the result holds.  The overrun is wall seconds past T.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_paver import commit


def run(mechanism: Path, sigma: float, limit: float, processes: int) -> dict:
    """One limited classify run: wall and CPU seconds, exit status, boxes written."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.monotonic()
        proc = subprocess.Popen(
            [sys.executable, "-m", "singmap", "classify", str(mechanism), "--sigma", str(sigma),
             "--max-seconds", str(limit), "--processes", str(processes), "-o", str(out)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, status, _ = os.wait4(proc.pid, 0)
        wall = time.monotonic() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - children.ru_utime) + (after.ru_stime - children.ru_stime)
        boxes = len(json.loads(out.read_text())["boxes"]) if out.exists() else None
        return {"wall": wall, "cpu": cpu, "status": os.waitstatus_to_exitcode(status),
                "boxes": boxes}


def main() -> None:
    """Run the limits in order and print one markdown row each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mechanism", type=Path)
    parser.add_argument("--sigma", type=float, default=0.3)
    parser.add_argument("--limits", type=float, nargs="+", default=[20.0, 60.0, 120.0])
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    head = commit()
    print("| commit | mechanism | sigma | processes | --max-seconds | wall s | overrun s "
          "| CPU s | exit | boxes |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for limit in args.limits:
        r = run(args.mechanism, args.sigma, limit, args.processes)
        print(f"| {head} | {args.mechanism.name} | {args.sigma} | {args.processes} | {limit:g} "
              f"| {r['wall']:.1f} | {r['wall'] - limit:.1f} | {r['cpu']:.1f} | {r['status']} "
              f"| {r['boxes']} |", flush=True)


if __name__ == "__main__":
    main()
