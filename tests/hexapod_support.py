"""The Gough-Stewart platform of tests/data, computed independently of singmap: its anchors,
the platform's orientation, the Pluecker lines of its legs and the forward singular points of
its constant-orientation section."""

from __future__ import annotations

import numpy as np
from service_support import ROOT

SECTION = ROOT / "tests" / "data" / "gough_stewart_section.json"
FREE_ORIENTATION = ROOT / "tests" / "data" / "gough_stewart_6dof.json"
SECTION_XY = [(0.3, -0.8), (0.6, -0.9), (0.9, -0.7), (0.5, -0.5), (0.8, -0.2), (0.2, -0.2)]


def base_and_platform() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The anchors (base radius 1, platform radius 0.55) and the section's orientation (roll,
    pitch, yaw), the geometry the equations of tests/data were written from."""
    base = np.array([0.0, 0.3, 2.094, 2.394, 4.189, 4.489])
    plat = np.array([-0.35, 0.35, 1.744, 2.444, 3.839, 4.539])
    a = np.stack([np.cos(base), np.sin(base), np.zeros(6)], axis=1)
    b = 0.55 * np.stack([np.cos(plat), np.sin(plat), np.zeros(6)], axis=1)
    return a, b, np.array([0.1, -0.15, 0.2])


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def legs(p: np.ndarray, angles: np.ndarray | None = None) -> np.ndarray:
    """The six leg vectors (platform anchor minus base anchor) at position p and orientation
    ``angles`` (roll, pitch, yaw; default the section's)."""
    a, b, section = base_and_platform()
    return p + b @ rotation(*(section if angles is None else angles)).T - a


def leg_lengths(p: np.ndarray) -> np.ndarray:
    """The six leg lengths at position p of the section."""
    return np.linalg.norm(legs(p), axis=1)


def pluecker_det(p: np.ndarray) -> float:
    """det of the six legs' Pluecker lines (direction, moment about the origin) at position p:
    zero exactly on the forward singularities of the section (a cubic in p)."""
    a, _, _ = base_and_platform()
    u = legs(p)
    return float(np.linalg.det(np.hstack([u, np.cross(a, u)])))


def position_axes(model) -> list[int]:
    """Where x, y, z and the leg lengths L1..L6 sit in the model's q."""
    names = list(model.qnames)
    return [names.index(v) for v in ("x", "y", "z", *(f"L{i}" for i in range(1, 7)))]


def in_cover(model, boxes: np.ndarray, p: np.ndarray) -> bool:
    """Whether some box (bounds over the model's q, or over a system's x) holds the
    configuration of the section at position p: p and its leg lengths."""
    u = np.r_[p, leg_lengths(p)]
    cover = boxes[:, :, position_axes(model)]
    return bool(((cover[:, 0] <= u) & (u <= cover[:, 1])).all(axis=1).any())


def forward_singular_points(xy=SECTION_XY) -> list[np.ndarray]:
    """Positions of the section where pluecker_det changes sign along z in [0.1, 0.6], to 1e-9."""
    points = []
    for x, y in xy:
        zs = np.linspace(0.1, 0.6, 201)
        dets = [pluecker_det(np.array([x, y, z])) for z in zs]
        for k in np.nonzero(np.sign(dets[:-1]) != np.sign(dets[1:]))[0]:
            lo, hi = zs[k], zs[k + 1]
            while hi - lo > 1e-9:
                mid = 0.5 * (lo + hi)
                same = np.sign(pluecker_det(np.array([x, y, mid]))) == np.sign(dets[k])
                lo, hi = (mid, hi) if same else (lo, mid)
            points.append(np.array([x, y, 0.5 * (lo + hi)]))
    return points
