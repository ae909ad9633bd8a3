"""numba's cache directory follows every solver source: a change in any module (not only the
one a compiled function is in) moves it, so no stale machine code is loaded."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numba

import solver
from solver.cachedir import cache_dir, source_digest

SOLVER = Path(solver.__file__).parent


def test_a_change_to_any_source_file_moves_the_cache(tmp_path: Path) -> None:
    """Editing one nested module, adding one, or renaming one changes the digest; restoring
    the tree restores it, wherever the tree lies."""
    tree = tmp_path / "solver"
    shutil.copytree(SOLVER, tree, ignore=shutil.ignore_patterns("__pycache__"))
    original = source_digest(tree)
    assert original == source_digest(SOLVER)
    simplex = tree / "contractors" / "simplex.py"
    text = simplex.read_text()
    simplex.write_text(text.replace("MAX_ITERATIONS = 400", "MAX_ITERATIONS = 401"))
    assert source_digest(tree) != original
    simplex.write_text(text)
    assert source_digest(tree) == original
    (tree / "extra.py").write_text("")
    assert source_digest(tree) != original
    (tree / "extra.py").rename(tree / "other.py")
    renamed = source_digest(tree)
    assert renamed not in (original, source_digest(SOLVER))
    (tree / "other.py").unlink()
    assert source_digest(tree) == original


def test_the_solver_caches_under_its_digest() -> None:
    """Importing the solver points numba at ``NUMBA_CACHE_DIR`` (or the package's
    ``__pycache__``) joined with the digest of the sources."""
    expected = cache_dir(SOLVER, os.environ.get("NUMBA_CACHE_DIR"))
    assert numba.config.CACHE_DIR == expected
    assert expected.endswith("numba-" + source_digest(SOLVER))
    assert cache_dir(SOLVER, "/base") == os.path.join("/base", "numba-" + source_digest(SOLVER))
