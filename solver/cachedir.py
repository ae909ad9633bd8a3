"""Where numba keeps the solver's compiled code: a directory per exact source tree.

numba checks a cached function against its own source file only.  A compiled function that
calls one from another module carries the callee's machine code inside it, so after that other
module changes (a ``git checkout``, a pull into an editable install) the cache would still hand
out the old callee.  Keying the directory by a digest of every solver source file makes any
change to any of them a cache miss instead.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def source_digest(root: Path) -> str:
    """A digest of the names and contents of every ``.py`` file under ``root``."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def cache_dir(root: Path, base: str | None) -> str:
    """numba's cache directory for the sources under ``root``: ``base`` (``NUMBA_CACHE_DIR``;
    by default ``root/__pycache__``) joined with the digest of those sources."""
    return os.path.join(base or str(root / "__pycache__"), "numba-" + source_digest(root))
