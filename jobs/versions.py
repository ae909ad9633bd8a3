"""The library versions a job's boxes depend on, for fleet consistency (docs/service.md).

The paver is deterministic on one build of numpy/BLAS/LAPACK, numba and HiGHS; another build may
round differently (a BLAS kernel, a LAPACK SVD, numba's generated code, a HiGHS pivot) and give
other boxes.  A job records the
versions of the process that created it, and a worker whose versions differ leaves its tasks to
a worker whose versions match (worker.tasks).
"""

from __future__ import annotations

import json
from functools import cache
from importlib.metadata import version

import numpy as np


@cache
def versions() -> dict[str, str]:
    """This process's singmap, numpy, scipy, numba, llvmlite, highspy (the HiGHS build it
    bundles) and numpy's BLAS and LAPACK (plus the BLAS kernels in use, when threadpoolctl is
    installed)."""
    found = {
        "singmap": version("singmap"),
        "numpy": np.__version__,
        "scipy": version("scipy"),
        "numba": version("numba"),
        "llvmlite": version("llvmlite"),
        "highspy": version("highspy"),
    }
    build = np.show_config(mode="dicts")["Build Dependencies"]
    for kind in ("blas", "lapack"):
        found[kind] = f"{build[kind]['name']} {build[kind].get('version', '')}".strip()
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return found
    kernels = sorted(f"{i['internal_api']} {i['version']} {i.get('architecture', '')}".strip()
                     for i in threadpool_info() if i["user_api"] == "blas")
    found["blas_runtime"] = "; ".join(kernels)
    return found


def encoded() -> str:
    """This process's versions as the JSON kept in a job's hash."""
    return json.dumps(versions(), sort_keys=True)


def differences(recorded: dict[str, str]) -> dict[str, tuple[str | None, str | None]]:
    """The entries where ``recorded`` (a job's versions) and this process's differ, as
    ``{name: (recorded, here)}``; empty when they match."""
    here = versions()
    return {name: (recorded.get(name), here.get(name))
            for name in sorted(recorded.keys() | here.keys())
            if recorded.get(name) != here.get(name)}
