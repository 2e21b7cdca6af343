"""The layers import downward only (README, "Layout"):

core <- planner, trajopt <- sim <- packexplore. The ground-truth side of ``sim``
(world, physics, sensing, monitor, maps) stands on ``core`` alone; only the episode
layer (loop, coverage, recording, scenario checks) reaches into the planner and trajopt.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIRST_PARTY = {"core", "sim", "planner", "trajopt", "packexplore", "bench"}
ALLOWED = {
    "core": {"core"},
    "planner": {"core", "planner"},
    "trajopt": {"core", "trajopt"},
    "sim": {"core", "sim", "planner", "trajopt"},
    "packexplore": {"core", "sim", "planner", "trajopt", "packexplore"},
}
GROUND_TRUTH = ("world", "physics", "sensing", "connectivity", "monitor", "mapgen", "maps", "setup", "config",
                "outputs", "interrupt")
"""``sim`` modules that may import only ``core`` and ``sim``."""


def imports(source: Path) -> set[str]:
    """Top-level first-party packages ``source`` imports, at any depth of the code."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names & FIRST_PARTY


def import_graph() -> dict[str, set[str]]:
    """Which package imports which (the closing note of issue 12 prints it)."""
    return {package: set().union(*(imports(path) for path in (ROOT / package).rglob("*.py"))) - {package}
            for package in ALLOWED}


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_layer_imports_upward(package: str) -> None:
    for source in sorted((ROOT / package).rglob("*.py")):
        upward = imports(source) - ALLOWED[package]
        assert not upward, f"{source.relative_to(ROOT)} imports {sorted(upward)}"


def test_the_ground_truth_stands_on_the_kernel_alone() -> None:
    for source in sorted((ROOT / "sim").rglob("*.py")):
        part = source.relative_to(ROOT / "sim").parts[0].removesuffix(".py")
        if part in GROUND_TRUTH:
            assert imports(source) <= {"core", "sim"}, f"{source.relative_to(ROOT)} imports {sorted(imports(source))}"


def test_the_graph_is_a_hierarchy() -> None:
    graph = import_graph()
    assert graph["core"] == set()  # the kernel imports no other layer
    assert "packexplore" not in set().union(*(graph[p] for p in ("core", "sim", "planner", "trajopt")))


if __name__ == "__main__":
    for package, uses in import_graph().items():
        print(f"{package:12} -> {', '.join(sorted(uses)) or '(nothing)'}")
