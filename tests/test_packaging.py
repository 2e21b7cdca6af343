"""Packaging: a wheel carries the named scenarios, and every imported library is declared.

The wheel is built offline from a copy of the sources (``pip wheel --no-deps
--no-build-isolation``), so the test needs no network and leaves the work tree alone.
"""

from __future__ import annotations

import ast
import email
import importlib.metadata
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("core", "sim", "planner", "trajopt", "packexplore")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _requirement_name(requirement: str) -> str:
    """``"rerun-sdk>=0.41,<0.42"`` -> ``"rerun-sdk"``, normalised as PEP 503 does."""
    name = re.match(r"[A-Za-z0-9._-]+", requirement)
    assert name is not None, requirement
    return re.sub(r"[-_.]+", "-", name.group(0)).lower()


def _imported_modules(package: str) -> set[str]:
    """The top-level names that ``package``'s modules import, at any depth of the code."""
    names: set[str] = set()
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def test_every_imported_library_is_declared() -> None:
    project = PYPROJECT["project"]
    declared = {_requirement_name(r) for r in project["dependencies"]}
    declared |= {_requirement_name(r) for extra in project["optional-dependencies"].values() for r in extra}
    distributions = importlib.metadata.packages_distributions()
    third_party = set().union(*map(_imported_modules, PACKAGES)) - set(sys.stdlib_module_names) - set(PACKAGES)
    assert {"numpy", "pyarrow", "casadi"} <= third_party  # the scan itself works
    undeclared = {
        module: distributions.get(module)
        for module in third_party
        if not {_requirement_name(d) for d in distributions.get(module, [module])} & declared
    }
    assert not undeclared, f"imported but not declared in pyproject.toml: {undeclared}"


@pytest.mark.slow
def test_wheel_carries_scenarios_and_metadata(tmp_path: Path) -> None:
    source = tmp_path / "source"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in (*PACKAGES, "scenarios"):
        shutil.copytree(ROOT / folder, source / folder, ignore=ignore)
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, source / name)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
         "--wheel-dir", str(tmp_path / "dist"), str(source)],
        check=True, capture_output=True, text=True,
    )
    (wheel_path,) = (tmp_path / "dist").glob("packexplore-*.whl")
    with zipfile.ZipFile(wheel_path) as wheel:
        files = set(wheel.namelist())
        (metadata_name,) = (name for name in files if name.endswith(".dist-info/METADATA"))
        metadata = email.message_from_string(wheel.read(metadata_name).decode("utf-8"))
        shipped = {name for name in files if name.startswith("sim/scenarios/") and name.endswith(".toml")}
        assert wheel.read("sim/scenarios/paper-sparse.toml") == (ROOT / "scenarios/paper-sparse.toml").read_bytes()
    expected = {f"sim/scenarios/{path.name}" for path in (ROOT / "scenarios").glob("*.toml")}
    assert expected and shipped == expected
    assert {f"{package}/py.typed" for package in PACKAGES} <= files
    assert metadata["Version"] == PYPROJECT["project"]["version"] == importlib.metadata.version("packexplore")
    assert {"pyarrow", "rerun-sdk"} <= {_requirement_name(r) for r in metadata.get_all("Requires-Dist")}
    classifiers = metadata.get_all("Classifier")
    assert all(f"Programming Language :: Python :: 3.{minor}" in classifiers for minor in (11, 12, 13))
