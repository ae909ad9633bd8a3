"""singmap's numerics: mechanism model, branch-and-prune paver, singularity classification."""

import os
from pathlib import Path

# The linear algebra here is many small matrices per box: a threaded BLAS only adds overhead
# (it doubled classification CPU time on a 2-core runner), and the process pool or the RQ
# fleet already uses every core. Set before numpy is first imported; a user's value wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numba  # noqa: E402  (after the variables above, which numpy reads on import)

from solver.cachedir import cache_dir  # noqa: E402

# Compiled code is cached per exact source tree (solver.cachedir says why); set before any
# compiled function is defined.
numba.config.CACHE_DIR = cache_dir(Path(__file__).parent, os.environ.get("NUMBA_CACHE_DIR"))

__version__ = "0.2.0"
