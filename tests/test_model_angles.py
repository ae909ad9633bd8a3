"""arc_interval and joint-limit chords."""

import math

import numpy as np
import pytest

from solver.model import arc_interval
from solver.model.angles import arc_box, joint_limit_chord


def contains(interval: tuple[float, float], t: np.ndarray) -> np.ndarray:
    """Whether angles t (any representative) lie in the interval."""
    lo, hi = interval
    return np.any([(lo <= t + k * 2 * math.pi) & (t + k * 2 * math.pi <= hi)
                   for k in (-1, 0, 1)], axis=0)


def test_arc_interval_contains_circle_points_in_random_boxes():
    rng = np.random.default_rng(11)
    t = rng.uniform(-math.pi, math.pi, 4000)
    c, s = np.cos(t), np.sin(t)
    for _ in range(400):
        a, b = rng.uniform(-1.1, 1.1, (2, 2))
        w = rng.choice([0.01, 0.2, 1.0, 2.0])
        box = (min(a[0], a[0] + w * b[0]), max(a[0], a[0] + w * b[0]),
               min(a[1], a[1] + w * b[1]), max(a[1], a[1] + w * b[1]))
        inside = (c >= box[0]) & (c <= box[1]) & (s >= box[2]) & (s <= box[3])
        if not inside.any():
            continue
        lo, hi = arc_interval(*box)
        assert -math.pi <= lo < math.pi and lo <= hi <= lo + 2 * math.pi
        assert contains((lo, hi), t[inside]).all()


@pytest.mark.parametrize("center", [math.pi, -math.pi + 1e-3, math.pi - 1e-3])
def test_arc_interval_straddling_pi(center):
    box = (math.cos(center) - 0.01, math.cos(center) + 0.01,
           math.sin(center) - 0.05, math.sin(center) + 0.05)
    lo, hi = arc_interval(*box)
    assert lo < math.pi < hi < lo + 0.2
    assert contains((lo, hi), np.array([center, center + 0.04, center - 0.04])).all()


def test_arc_interval_small_and_full():
    lo, hi = arc_interval(math.cos(1.0) - 1e-3, math.cos(1.0) + 1e-3,
                          math.sin(1.0) - 1e-3, math.sin(1.0) + 1e-3)
    assert lo < 1.0 < hi and hi - lo < 0.01
    assert arc_interval(-1, 1, -1, 1) == (-math.pi, math.pi)


def test_wide_box_with_two_arcs_gets_the_covering_interval():
    lo, hi = arc_interval(-0.1, 0.1, -1, 1)
    assert contains((lo, hi), np.array([math.pi / 2, -math.pi / 2])).all()
    assert hi - lo == pytest.approx(math.pi + 0.2, abs=1e-3)


def test_box_missing_the_circle_gets_its_corners():
    lo, hi = arc_interval(0.0, 0.1, 0.0, 0.1)
    assert 0.0 <= lo + 1e-9 and hi <= math.pi / 2 + 1e-9


def test_arc_box_encloses_the_arc():
    rng = np.random.default_rng(2)
    for _ in range(200):
        a, b = np.sort(rng.uniform(-math.pi, math.pi, 2))
        t = np.append(rng.uniform(a, b, 300), [a, b])
        c_lo, c_hi, s_lo, s_hi = arc_box(a, b)
        assert np.all((np.cos(t) >= c_lo) & (np.cos(t) <= c_hi))
        assert np.all((np.sin(t) >= s_lo) & (np.sin(t) <= s_hi))


def test_chord_separates_allowed_from_excluded():
    rng = np.random.default_rng(4)
    for _ in range(200):
        a, b = np.sort(rng.uniform(-math.pi, math.pi, 2))
        chord = joint_limit_chord(a, b)
        assert math.hypot(chord.nx, chord.ny) == pytest.approx(1.0)
        t = np.append(rng.uniform(a, b, 300), [a, b])
        slack = chord.rhs - (chord.nx * np.cos(t) + chord.ny * np.sin(t))
        assert np.all((slack >= 0.0) & (slack <= chord.slack_hi) & (slack <= 2.0))
        if b - a < 2 * math.pi - 1e-4:
            out = rng.uniform(b + 1e-5, a + 2 * math.pi - 1e-5, 300)
            assert np.all(chord.rhs - (chord.nx * np.cos(out) + chord.ny * np.sin(out)) < 0)
