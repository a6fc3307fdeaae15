"""Where runs execute: in this process, in a local pool of spawned processes, or as Ray tasks.

Every executor takes the runs to do and yields ``(key, record, error)`` as each run ends (in any
order; :mod:`executive.bench.results` sorts). Runs are independent and seeded, so the records do not
depend on the executor or the number of workers (the wall-clock fields aside, see
:data:`executive.bench.results.MACHINE_FIELDS`).

- :class:`SerialExecutor` (``--workers 1``): runs one after the other in this process.
- :class:`PoolExecutor` (``--workers K``): K worker processes started with ``spawn`` (a fresh
  interpreter each: no forked OpenGL or thread state); :func:`executive.bench.worker.init_worker`
  sets ``MUJOCO_GL=egl`` before anything imports MuJoCo.
- :class:`RayExecutor` (``--ray ADDRESS``): one Ray task (1 CPU) per run on the cluster at ADDRESS;
  ``--ray auto`` starts a local Ray instance (or joins the one ``RAY_ADDRESS`` names). Ray is an
  optional dependency (``pip install 'pgs[ray]'``), imported only here; the cluster's nodes need
  this version of PGS installed.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from executive.bench.sweep import BenchError, RunSpec
from executive.bench.worker import WORKER_ENV, init_pool_worker, init_worker, safe_run

#: The Ray release the optional extra pins (pyproject.toml ``[project.optional-dependencies] ray``).
RAY_REQUIREMENT = "ray==2.61.0"
RAY_INSTALL_HINT = f"pip install 'pgs[ray]' (or: pip install '{RAY_REQUIREMENT}')"

Outcome = tuple[str, "dict | None", "str | None"]


class SerialExecutor:
    """Runs in this process, one after the other."""

    name = "serial"
    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def run(self, runs: Sequence[RunSpec]) -> Iterator[Outcome]:
        for run in runs:
            yield safe_run(run)


class PoolExecutor:
    """``workers`` spawned processes; each builds its own Mission per run."""

    name = "pool"

    def __init__(self, workers: int):
        if workers < 1:
            raise BenchError(f"--workers: must be at least 1, got {workers}")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if exc_type is not None:  # interrupted: drop queued runs, stop the running ones now
            procs = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)

    def run(self, runs: Sequence[RunSpec]) -> Iterator[Outcome]:
        if not runs:
            return
        self._pool = ProcessPoolExecutor(max_workers=min(self.workers, len(runs)),
                                         mp_context=multiprocessing.get_context("spawn"), initializer=init_pool_worker)
        # Spawned children inherit the environment at their start (during the submits, Python >= 3.9
        # starts them on demand) and read it before importing the parent's main module.
        with _environment(WORKER_ENV):
            futures = {self._pool.submit(safe_run, run): run for run in runs}
        for future in as_completed(futures):
            run = futures[future]
            try:
                yield future.result()
            except BrokenProcessPool:
                yield run.key, None, "BrokenProcessPool: a worker process died (a crash in native code?)"


@contextlib.contextmanager
def _environment(values: dict[str, str]):
    """Set the variables of ``values`` that are unset, for the duration of the block."""
    added = [k for k in values if k not in os.environ]
    os.environ.update({k: values[k] for k in added})
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def ray_task(run: RunSpec) -> Outcome:
    """The Ray task of one run (module-level, so Ray workers import it from the installed package)."""
    init_worker()
    return safe_run(run)


class RayExecutor:
    """One Ray task per run on the cluster at ``address`` (``auto``: start a local one)."""

    name = "ray"

    def __init__(self, address: str):
        try:
            import ray
        except ImportError:
            raise BenchError(f"--ray: Ray is not installed; install it with {RAY_INSTALL_HINT}") from None
        self.ray = ray
        self.address = address
        self.workers = None  # what the cluster has

    def __enter__(self):
        ray = self.ray
        kwargs = {"runtime_env": {"env_vars": dict(WORKER_ENV)}, "ignore_reinit_error": True, "log_to_driver": False}
        if self.address == "auto":
            ray.init(include_dashboard=False, **kwargs)
        else:
            ray.init(address=self.address, **kwargs)
        self.workers = int(ray.cluster_resources().get("CPU", 0))
        return self

    def __exit__(self, *exc) -> None:
        self.ray.shutdown()

    def run(self, runs: Sequence[RunSpec]) -> Iterator[Outcome]:
        ray = self.ray
        task = ray.remote(num_cpus=1, max_retries=0)(ray_task)
        pending = {task.remote(run): run for run in runs}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                run = pending.pop(done[0])
                try:
                    yield ray.get(done[0])
                except Exception as e:  # the worker died (RayTaskError / WorkerCrashedError)
                    yield run.key, None, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)


def make_executor(workers: int, ray_address: str | None):
    """The executor for ``--workers`` / ``--ray``."""
    if ray_address is not None:
        return RayExecutor(ray_address)
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)
