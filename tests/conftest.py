"""Shared test setup: single-threaded BLAS for CasADi/ipopt, as in production."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from hypothesis import settings

# The same examples on every run, so CI is as deterministic as the simulation.
settings.register_profile("deterministic", derandomize=True)
settings.load_profile("deterministic")
