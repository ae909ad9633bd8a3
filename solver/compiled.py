"""Compile the numba-compiled contractors ahead of the first box (or load them from the cache).

The first use of a compiled function in a fresh checkout compiles it (30–80 CPU seconds for
all of them, by the host's load) and stores the machine code in numba's on-disk cache
(``solver/__pycache__/numba-<digest>``, or ``NUMBA_CACHE_DIR/numba-<digest>``, the digest of
the solver's sources: ``solver.cachedir``); later processes load it in well under a second.
``warm`` pays that once, up front: the test session and the container build call it.
"""

from __future__ import annotations

import numpy as np

from solver.classify import Classifier
from solver.contractors import Linearization
from solver.model import FORWARD, build_system, compile_mechanism, load_mechanism
from solver.paver import Paver, solve_paver
from solver.system import ExpandedSystem
from solver.witness import gauss_newton

FOURBAR = {
    "name": "warm-up four-bar",
    "variables": [{"name": "t1", "kind": "angle", "role": "input"},
                  {"name": "t2", "kind": "angle", "role": "passive"},
                  {"name": "t3", "kind": "angle", "role": "output"}],
    "equations": ["2*cos(t1) + 4*cos(t2) = 4 + 3*cos(t3)", "2*sin(t1) + 4*sin(t2) = 3*sin(t3)"],
}


def warm() -> int:
    """Pave ``x^2 + y^2 = 1, x y = 0.3`` (four points) with every contractor, run Newton and
    ``holds_solution`` on it once, then solve a four-bar's forward system (the kernel
    contractor, the enclosures of L) and classify a small box of its coordinates (the Weyl
    margins) and the whole of them (Newton's kernel-vector starts, the projection onto the
    configuration space); the first paver's box count."""
    system = ExpandedSystem(
        names=("x", "y", "x^2", "y^2", "xy"), n_y=2,
        lo=np.array([-1.5, -1.5, 0.0, 0.0, -2.25]), hi=np.array([1.5, 1.5, 2.25, 2.25, 2.25]),
        A=np.array([[0.0, 0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0]]),
        b=np.array([1.0, 0.3]), squares=np.array([[2, 0], [3, 1]]),
        products=np.array([[4, 0, 1]]), n_q=2,
    )
    gauss_newton(system, 0.5 * (system.lo + system.hi))
    count = len(Paver(system).run(0.05).solutions)
    Linearization(system).holds_solution(system.lo[None], system.hi[None])
    model = compile_mechanism(load_mechanism(FOURBAR))
    solve_paver(build_system(model, FORWARD), model).run(0.5)
    middle = 0.5 * (model.q_lo + model.q_hi)
    classifier = Classifier(model, 0.5)
    classifier.classify(middle - 0.01, middle + 0.01)
    classifier.classify(model.q_lo, model.q_hi)
    return count
