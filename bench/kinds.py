"""Group the boxes of a result.json by kind, as the paper's Table 3 does; prints markdown.

    python bench/kinds.py result.json [--fold tD]

A kind is the tuple (source, on the fold or not, test outcomes, candidates); each row gives its
number of boxes and the classes confirmed in any of them.  ``--fold`` names an angle: a box
reaching its value +-pi is "on the fold" (the paper's red surface is tD = pi).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from math import pi
from pathlib import Path


def on_fold(box: dict, angle: str) -> bool:
    """Whether a box reaches ``angle = +-pi``."""
    lo, hi = box["intervals"][angle]
    return hi >= pi - 1e-9 or lo <= -pi + 1e-9


def name(cls: list[str]) -> str:
    """A class written as in the paper: (RI, IO)."""
    return "(" + ", ".join(cls) + ")"


def main() -> None:
    """Print the kinds of a result document, most boxes first."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", type=Path)
    parser.add_argument("--fold", default="tD")
    args = parser.parse_args()
    boxes = json.loads(args.result.read_text())["boxes"]
    count: Counter = Counter()
    confirmed: dict[tuple, set[str]] = defaultdict(set)
    for box in boxes:
        tests = ", ".join(f"{t} {r}" for t, r in box["tests"].items())
        candidates = "; ".join(name(c) for c in box["candidates"]) or "none"
        kind = (box["source"], on_fold(box, args.fold), tests, candidates)
        count[kind] += 1
        confirmed[kind] |= {name(c) for c in box["confirmed"]}
    print("| source | on the fold | tests | candidates | boxes | confirmed |")
    print("|---|---|---|---|---|---|")
    for kind, n in count.most_common():
        source, fold, tests, candidates = kind
        print(f"| {source} | {'yes' if fold else 'no'} | {tests} | {candidates} | {n:,} | "
              f"{'; '.join(sorted(confirmed[kind])) or 'none'} |")
    print(f"\n{len(boxes):,} boxes")


if __name__ == "__main__":
    main()
