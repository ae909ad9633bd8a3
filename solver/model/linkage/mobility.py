"""Mobility of a derived linkage: the Grübler–Kutzbach count, an assembled configuration
(Gauss–Newton from random starts in the ranges) and the rank of the Jacobian there."""

from __future__ import annotations

import numpy as np

from solver.model.compile import Model
from solver.model.mechanism import MechanismError

STARTS = 64
ROUNDS = 3
ITERATIONS = 60
CHECK_EVERY = 10
ENOUGH = 24
RESIDUAL = 1e-10
BOUND_TOLERANCE = 1e-9
RANK_TOLERANCE = 1e-8
SEED = 0


def grubler(bodies: int, joints: int) -> int:
    """Planar Grübler–Kutzbach mobility of one-dof joints: ``3 (bodies - 1) - 2 joints``."""
    return 3 * (bodies - 1) - 2 * joints


def assemble(model: Model) -> np.ndarray:
    """User values (declaration order, radians) of configurations inside every range, one per
    row (none if the linkage does not assemble).

    Gauss–Newton with minimum-norm steps on the loop equations from seeded random starts;
    fixed variables (``value``) stay fixed. Deterministic.
    """
    variables = model.mechanism.variables
    lo = np.array([v.bounds[0] for v in variables])
    hi = np.array([v.bounds[1] for v in variables])
    free = np.array([v.value is None for v in variables])
    angle = np.array([v.kind == "angle" for v in variables])
    order = [model.columns.index(v.name) for v in variables]
    rng = np.random.default_rng(SEED)
    found = np.empty((0, len(variables)))
    for _ in range(ROUNDS):
        u = rng.uniform(lo, hi, (STARTS, len(variables)))
        for it in range(1, ITERATIONS + 1):
            q = model.q_of(u)
            r = model.phi_at(q)[:, : model.N]
            J = model.L_at(q)[:, :, order][:, :, free]
            u[:, free] -= np.einsum("kij,kj->ki", np.linalg.pinv(J), r)
            u = np.clip(np.nan_to_num(u), lo - (hi - lo), hi + (hi - lo))
            if it % CHECK_EVERY == 0:
                found = _assembled(model, u, angle, lo, hi)
                if len(found) >= ENOUGH:
                    return found
        if len(found):
            return found
    return found


def _assembled(model: Model, u: np.ndarray, angle: np.ndarray, lo: np.ndarray,
               hi: np.ndarray) -> np.ndarray:
    """The rows of ``u`` (each angle wrapped to its turn from its lower bound) that close the
    loops inside the ranges."""
    u = u.copy()
    u[:, angle] = lo[angle] + (u[:, angle] - lo[angle]) % (2 * np.pi)
    residual = np.abs(model.phi_at(model.q_of(u))[:, : model.N]).max(axis=1)
    inside = np.all((u >= lo - BOUND_TOLERANCE) & (u <= hi + BOUND_TOLERANCE), axis=1)
    return u[(residual < RESIDUAL) & inside]


def check_mobility(model: Model, equation_joints: list[str]) -> np.ndarray:
    """An assembled configuration at which L has full row rank N; MechanismError if the
    linkage cannot be assembled in its ranges or its equations are dependent at every
    configuration found.

    ``equation_joints[i]`` names what equation ``i`` comes from (for the message).
    """
    found = assemble(model)
    if not len(found):
        raise MechanismError("joints", "no configuration found: the linkage cannot be "
                             "assembled with its dimensions inside the joint and output ranges")
    left, s, _ = np.linalg.svd(model.L_at(model.q_of(found)))
    ranks = np.sum(s > RANK_TOLERANCE * np.maximum(1.0, s[:, :1]), axis=1)
    best = int(np.argmax(ranks))  # a singular configuration may be found; take a regular one
    rank, left, u = int(ranks[best]), left[best], found[best]
    if rank < model.N:
        weights = np.abs(left[:, rank:]).max(axis=1)
        names = sorted({equation_joints[i] for i in np.flatnonzero(weights > 1e-6)})
        raise MechanismError("joints", f"mobility mismatch: the Jacobian has rank {rank} < "
                             f"{model.N} at an assembled configuration, so the linkage moves "
                             f"with {len(model.columns) - rank} degrees of freedom, not the "
                             f"{model.n} of Grübler–Kutzbach and its actuators; the dependent "
                             f"equations close {', '.join(names)}")
    return u
