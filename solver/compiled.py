"""Compile the numba-compiled contractors ahead of the first box (or load them from the cache).

The first use of a compiled function in a fresh checkout compiles it (about 30 CPU seconds for
all of them) and stores the machine code in numba's on-disk cache (``__pycache__`` beside the
source, or ``NUMBA_CACHE_DIR``); later processes load it in well under a second.  ``warm``
pays that once, up front: the test session and the container build call it.
"""

from __future__ import annotations

import numpy as np

from solver.paver import Paver
from solver.system import ExpandedSystem
from solver.witness import gauss_newton


def warm() -> int:
    """Pave ``x^2 + y^2 = 1, x y = 0.3`` (four points) with every contractor and run Newton
    on it once; the paver's box count."""
    system = ExpandedSystem(
        names=("x", "y", "x^2", "y^2", "xy"), n_y=2,
        lo=np.array([-1.5, -1.5, 0.0, 0.0, -2.25]), hi=np.array([1.5, 1.5, 2.25, 2.25, 2.25]),
        A=np.array([[0.0, 0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0]]),
        b=np.array([1.0, 0.3]), squares=np.array([[2, 0], [3, 1]]),
        products=np.array([[4, 0, 1]]), n_q=2,
    )
    gauss_newton(system, 0.5 * (system.lo + system.hi))
    return len(Paver(system).run(0.05).solutions)
