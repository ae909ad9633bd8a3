"""Angles on the unit circle: arcs of (cos, sin) boxes, and joint limits as chords."""

from __future__ import annotations

import math
from dataclasses import dataclass

TWO_PI = 2.0 * math.pi
PAD = 1e-12


def _arcs_cos(lo: float, hi: float) -> list[tuple[float, float]]:
    """Angles in [-pi, pi] with cos in [lo, hi], as intervals."""
    if lo > 1.0 or hi < -1.0:
        return []
    a, b = math.acos(min(hi, 1.0)), math.acos(max(lo, -1.0))
    return [(a, b), (-b, -a)]


def _arcs_sin(lo: float, hi: float) -> list[tuple[float, float]]:
    """Angles in [-pi, pi] with sin in [lo, hi], as intervals."""
    if lo > 1.0 or hi < -1.0:
        return []
    a, b = math.asin(max(lo, -1.0)), math.asin(min(hi, 1.0))
    return [(a, b), (math.pi - b, min(math.pi - a, math.pi)), (-math.pi, -math.pi - a)]


def _covering(pieces: list[tuple[float, float]]) -> tuple[float, float]:
    """The shortest angle interval covering pieces of [-pi, pi], by the largest gap."""
    pieces.sort()
    starts = [p[0] for p in pieces]
    ends = [p[1] for p in pieces]
    best_gap, best = starts[0] + TWO_PI - max(ends), 0
    reach = ends[0]
    for i in range(1, len(pieces)):
        if starts[i] - reach > best_gap:
            best_gap, best = starts[i] - reach, i
        reach = max(reach, ends[i])
    lo = starts[best]
    hi = (max(ends[:best]) + TWO_PI) if best else max(ends)
    return lo, hi


def arc_interval(c_lo: float, c_hi: float, s_lo: float, s_hi: float) -> tuple[float, float]:
    """Smallest angle interval whose arc covers the unit circle inside a (cos, sin) box.

    ``lo`` is in [-pi, pi) and ``hi`` may pass pi when the arc straddles it; the interval is
    padded by ``PAD``.  A box that misses the circle (possible for tiny boxes near it) gets the
    interval covering the angles of its corners.
    """
    pieces = [
        (max(a, c), min(b, d))
        for a, b in _arcs_cos(c_lo, c_hi)
        for c, d in _arcs_sin(s_lo, s_hi)
        if max(a, c) <= min(b, d)
    ]
    if not pieces:
        corners = [math.atan2(s, c) for c in (c_lo, c_hi) for s in (s_lo, s_hi)]
        pieces = [(t, t) for t in corners]
    lo, hi = _covering(pieces)
    lo, hi = lo - PAD, hi + PAD
    if hi - lo >= TWO_PI:
        return -math.pi, math.pi
    shift = TWO_PI * math.floor((lo + math.pi) / TWO_PI)
    return lo - shift, hi - shift


def arc_box(lo: float, hi: float) -> tuple[float, float, float, float]:
    """Bounding box ``(c_lo, c_hi, s_lo, s_hi)`` of the arc of angles ``[lo, hi]``, padded."""
    def contains(t: float) -> bool:
        """Whether the arc holds the angle t (any representative)."""
        return any(lo <= t + k * TWO_PI <= hi for k in (-1, 0, 1))

    cs = [math.cos(lo), math.cos(hi)]
    ss = [math.sin(lo), math.sin(hi)]
    c_lo = -1.0 if contains(math.pi) else min(cs) - PAD
    c_hi = 1.0 if contains(0.0) else max(cs) + PAD
    s_lo = -1.0 if contains(-math.pi / 2) else min(ss) - PAD
    s_hi = 1.0 if contains(math.pi / 2) else max(ss) + PAD
    return max(c_lo, -1.0), min(c_hi, 1.0), max(s_lo, -1.0), min(s_hi, 1.0)


@dataclass(frozen=True)
class Chord:
    """A joint limit ``[lo, hi]``: on the circle, allowed iff ``nx c + ny s <= rhs``.

    ``(nx, ny)`` is the unit mid-direction of the excluded arc and ``rhs = cos(w / 2)`` for its
    width ``w`` (padded by ``PAD`` so points at the limits stay allowed).  As an equation:
    ``nx c + ny s + slack = rhs`` with ``slack`` in ``[0, slack_hi]``.
    """

    nx: float
    ny: float
    rhs: float

    @property
    def slack_hi(self) -> float:
        """Largest slack on the circle: ``rhs + 1``."""
        return self.rhs + 1.0


def joint_limit_chord(lo: float, hi: float) -> Chord:
    """The chord that cuts the excluded arc ``(hi, lo + 2 pi)`` off the circle."""
    width = TWO_PI - (hi - lo)
    mid = 0.5 * (lo + hi) + math.pi
    return Chord(math.cos(mid), math.sin(mid), math.cos(0.5 * width) + PAD)
