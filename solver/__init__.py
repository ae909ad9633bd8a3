"""singmap's numerics: mechanism model, branch-and-prune paver, singularity classification."""

import os

# The linear algebra here is many small matrices per box: a threaded BLAS only adds overhead
# (it doubled classification CPU time on a 2-core runner), and the process pool or the RQ
# fleet already uses every core. Set before numpy is first imported; a user's value wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

__version__ = "0.2.0"
