"""The environment tests need the ``rl`` extra: they skip without it, except under CI."""

from __future__ import annotations

import importlib
import os
from types import ModuleType

import pytest

SMALL = {"map": {"width": 96, "height": 96, "generator": "dense", "obstacles": 4, "start": [20, 20]},
         "pack": {"count": 3}}  # fmt: skip
"""A small world: the tests stay fast."""


def require(name: str) -> ModuleType:
    """``name`` imported; skipped when the extra is missing, an error under CI (``.ci/run`` installs it)."""
    if os.environ.get("CI"):
        return importlib.import_module(name)
    return pytest.importorskip(name, reason="the rl extra: pip install -e '.[test,rl]'")
