"""Imports go one way: solver <- jobs <- service, worker <- singmap (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OURS = ("singmap", "jobs", "solver", "service", "worker")
ALLOWED = {
    "solver": {"solver"},
    "jobs": {"jobs", "solver"},
    "service": {"service", "jobs", "solver"},
    "worker": {"worker", "jobs", "solver"},
    "singmap": set(OURS),
}


def imported_packages(path: Path) -> set[tuple[int, str]]:
    """(line, top-level package) of every import of ours in a module, wherever it sits
    (module level, in a function, under TYPE_CHECKING)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found |= {(node.lineno, name.split(".")[0]) for name in names
                  if name.split(".")[0] in OURS}
    return found


def modules(package: str) -> list[Path]:
    """Every module of one of our packages."""
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", OURS)
def test_imports_go_one_way(package: str) -> None:
    assert modules(package), f"{package}/ has no modules"
    wrong = [f"{path.relative_to(ROOT)}:{line} imports {target}"
             for path in modules(package)
             for line, target in sorted(imported_packages(path))
             if target not in ALLOWED[package]]
    assert not wrong, "imports against the layering:\n" + "\n".join(wrong)


def test_the_checker_sees_every_kind_of_import(tmp_path: Path) -> None:
    source = tmp_path / "m.py"
    source.write_text("import worker.main\nfrom service import app\n"
                      "def f():\n    from singmap.cli import main\n"
                      "from . import sibling\nimport numpy\n")
    assert imported_packages(source) == {(1, "worker"), (2, "service"), (4, "singmap")}
