"""Time against sigma: `singmap classify` on one process at several sigmas; a markdown table.

    python bench/bench_sigma.py examples/planar_2dof.json --sigmas 0.5 0.3 0.2 0.1 0.05
    python bench/bench_sigma.py examples/3rpr.json --sigmas 0.5 0.3 --timeout 1800

Each run is a fresh process (`python -m singmap classify MECH --sigma S --processes 1`); its
CPU seconds and peak resident memory come from the operating system's accounting of that process
(``os.wait4``), the solve/classify split and the box count from the result it writes.  A run
past ``--timeout`` seconds is killed and reported as such.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from bench_paver import commit


def run(mechanism: Path, sigma: float, timeout: float) -> dict:
    """One classify run: CPU seconds, peak RSS (MB), boxes and the phases' seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        proc = subprocess.Popen(
            [sys.executable, "-m", "singmap", "classify", str(mechanism), "--sigma",
             str(sigma), "--processes", "1", "-o", str(out)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        timer = threading.Timer(timeout, lambda: os.kill(proc.pid, signal.SIGKILL))
        timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        timer.cancel()
        row = {"cpu": usage.ru_utime + usage.ru_stime, "rss_mb": usage.ru_maxrss / 1024,
               "killed": os.WIFSIGNALED(status)}
        if not row["killed"] and out.exists():
            stats = json.loads(out.read_text())
            row["boxes"] = len(stats["boxes"])
            row["solve"] = stats["stats"]["solve"]["seconds"]
            row["classify"] = stats["stats"]["classify"]["seconds"]
        return row


def main() -> None:
    """Run the sigmas in order and print one markdown row each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mechanism", type=Path)
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.5, 0.3, 0.2, 0.1, 0.05])
    parser.add_argument("--timeout", type=float, default=3600.0)
    args = parser.parse_args()
    head = commit()
    print("| commit | cores | mechanism | sigma | boxes | solve s | classify s | CPU s "
          "| peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for sigma in args.sigmas:
        r = run(args.mechanism, sigma, args.timeout)
        if r["killed"]:
            cells = f"killed at {args.timeout:.0f} s | | | > {r['cpu']:.0f}"
        else:
            cells = f"{r['boxes']} | {r['solve']:.1f} | {r['classify']:.1f} | {r['cpu']:.1f}"
        print(f"| {head} | {os.cpu_count()} | {args.mechanism.name} | {sigma} | {cells} | "
              f"{r['rss_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
