"""Where a sweep's runs execute: in this process, a local process pool, or a Ray cluster.

Every executor maps the same top-level function over the same tasks and yields the
results as they finish, so the sweep has one code path whatever runs it.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Protocol

from core.log import ROOT
from sim import interrupt
from sim.scenario import ScenarioError

EXECUTORS = ("local", "ray", "serial")

POLL_S = 0.2
"""How often the local pool looks for a Ctrl-C while it waits for runs [s]."""

SINGLE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Each worker is one run on one core: no BLAS/OpenMP threads of its own."""


class Executor(Protocol):
    """Runs ``function(task)`` for every task, yielding results in completion order."""

    def map_unordered(self, function: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``function(task)`` for each task as it finishes."""
        ...


class SerialExecutor:
    """In this process, one run after another (debugging, tests)."""

    def map_unordered(self, function: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        for task in tasks:
            yield function(task)


def _worker_start() -> None:
    """Each worker: one core, signals only recorded (its run polls them at every step), and
    no INFO or DEBUG lines.

    A worker never dies of SIGINT or SIGTERM mid-run: the signal (from the sweep, or
    from a scheduler that signals the whole process group) ends its run at the next
    physics step, and the sweep stops the pool.
    """
    os.environ.update(SINGLE_THREAD)
    interrupt.install(defer=True)
    # A run's own lines (one per iteration) stay in the worker: the sweep logs one line per
    # finished run. Warnings still come through the handler a forked worker inherits.
    packexplore_logger = logging.getLogger(ROOT)
    packexplore_logger.setLevel(max(packexplore_logger.getEffectiveLevel(), logging.WARNING))


def _interrupt_workers(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's runs now: drop the queued ones and pass SIGINT on to the workers.

    A SIGINT or SIGTERM sent to the sweep alone (``kill``, or Ctrl-C on a sweep started
    in the background) reaches only this process; each worker's own handler turns the
    SIGINT it is sent into a ``KeyboardInterrupt`` at its run's next physics step, so
    the pool shuts down at once and no worker is left running.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in multiprocessing.active_children():
        if worker.pid is not None:  # an active child has started, so it has a pid
            os.kill(worker.pid, signal.SIGINT)


def _results(
    pool: ProcessPoolExecutor, function: Callable[[Any], Any], tasks: list[Any], ahead: int
) -> Iterator[Any]:
    """Keep ``ahead`` tasks submitted; yield results as they finish; stop at a Ctrl-C."""
    running = {pool.submit(function, task) for task in tasks[:ahead]}
    queued = iter(tasks[ahead:])
    while running:
        done, running = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
        for future in done:
            yield future.result()
            following = next(queued, None)
            if following is not None:
                running.add(pool.submit(function, following))
        if interrupt.requested():
            raise KeyboardInterrupt


class LocalExecutor:
    """A ``ProcessPoolExecutor``, one process per core by default.

    Args:
        workers: processes; None for ``os.cpu_count()``.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1

    def map_unordered(self, function: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        pending = list(tasks)
        saved = {key: os.environ.get(key) for key in SINGLE_THREAD}
        os.environ.update(SINGLE_THREAD)  # inherited by the workers before they import numpy
        try:
            with ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_start) as pool:
                try:
                    yield from _results(pool, function, pending, 2 * self.workers)
                except BaseException:  # Ctrl-C, or the caller stopped early: no run is left going
                    _interrupt_workers(pool)
                    raise
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value


class RayExecutor:
    """Tasks on a Ray cluster (``ray.remote(num_cpus=1)`` around the same function).

    Args:
        address: the cluster (``ray://host:10001`` or ``host:6379``); None starts or joins
            a local instance. Every node needs packexplore installed (``pip install
            'packexplore[ray]'``).
        workers: CPUs of a local instance; None for all.
    """

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ScenarioError("--executor ray: Ray is not installed; pip install 'packexplore[ray]'") from None
        self.ray = ray
        self.address = address
        self.workers = workers

    def _start(self) -> None:
        if self.ray.is_initialized():
            return
        options: dict[str, Any] = {"runtime_env": {"env_vars": dict(SINGLE_THREAD)}, "log_to_driver": False}
        if self.address is None:
            options.update(include_dashboard=False, num_cpus=self.workers)
        self.ray.init(address=self.address, **options)

    def map_unordered(self, function: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        self._start()
        remote = self.ray.remote(num_cpus=1, max_retries=0)(function)
        running = [remote.remote(task) for task in tasks]
        try:
            while running:
                done, running = self.ray.wait(running, num_returns=1, timeout=POLL_S)
                for reference in done:
                    yield self.ray.get(reference)
                if interrupt.requested():
                    raise KeyboardInterrupt
        except BaseException:  # Ctrl-C, SIGTERM, a row that cannot be written: no task is left running
            for reference in running:
                self.ray.cancel(reference, force=True)
            raise


def make_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor called ``name`` (one of ``EXECUTORS``)."""
    if name == "serial":
        return SerialExecutor()
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(address, workers)
    raise ScenarioError(f"--executor {name!r}: one of {', '.join(EXECUTORS)}")
