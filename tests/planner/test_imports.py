"""The planner sees only the belief map and the robots' positions, never the world."""

from __future__ import annotations

import ast
from pathlib import Path

import planner

FORBIDDEN = ("sim", "trajopt", "pymunk", "rerun")


def imported_modules(source: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(source.read_text(), filename=str(source))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_planner_never_imports_the_simulation() -> None:
    sources = sorted(Path(planner.__file__).parent.rglob("*.py"))
    assert len(sources) >= 8
    for source in sources:
        for name in imported_modules(source):
            assert name.split(".")[0] not in FORBIDDEN, f"{source.name} imports {name}"
