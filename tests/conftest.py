"""Shared test setup: single-threaded BLAS for CasADi/ipopt, as in production."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
