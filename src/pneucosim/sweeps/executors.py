"""Where sweep points run: a local process pool or a Dask distributed cluster, behind one interface.

    executor.submit(fn, *args) -> future        fn: a module-level function of plain data
    executor.as_completed(futures) -> iterator  futures in completion order; future.result()
    executor.close(cancel=False)                cancel: drop pending points and stop the workers now

run_point is the function the workers run for a sweep point.

LocalPool is concurrent.futures.ProcessPoolExecutor with the 'spawn' start method (the FMUs embed
Python: forking a process that has loaded one is unsafe); its workers ignore SIGINT so that Ctrl-C
reaches only the parent, which then stops them, and they exit when the parent is killed.
DaskExecutor is a dask.distributed Client, on a LocalCluster it starts (processes, one thread each)
or on a running scheduler at an address. Inline runs each task in this process when it is submitted
(one worker without a process to start: the boundary study with --workers 1).
Every executor has `workers`, the number of tasks it runs at once; the default is the number of cores.
Dask is the optional extra `cluster` (pip install -e '.[cluster]').
"""
from __future__ import annotations

import atexit
import concurrent.futures as cf
import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
from pathlib import Path

from ..errors import DivergenceError, ScenarioError, describe

INSTALL_HINT = "pip install -e '.[cluster]'"


def run_point(raw: dict, base_dir: str, fmu_dir: str | None) -> dict:
    """Run one sweep point: plain data in (scenario mapping, its folder, the FMU folder), a plain dict out.

    A failed run is a result (status failed, or diverged for a DivergenceError), never an exception.
    """
    from ..config import scenario
    from ..cosim import runner
    started = time.perf_counter()
    status, error, metrics = "ok", None, None
    try:
        s = scenario.parse(raw, base_dir=Path(base_dir))
        metrics = runner.run(s, None, trace=False, plot=False, fmu_dir=fmu_dir and Path(fmu_dir)).metrics
    except DivergenceError as exc:
        status, error = "diverged", str(exc)
    except Exception as exc:  # noqa: BLE001 - any failure of one point is recorded, the sweep goes on
        status = "failed"
        error = describe(exc)
    return {"status": status, "error": error, "metrics": metrics,
            "point_wall_time_s": time.perf_counter() - started}


TRACKER_NOISE = "ignore::UserWarning:multiprocessing.resource_tracker"


def _quiet_resource_tracker() -> None:
    """Keep multiprocessing's resource tracker from printing ENOENT warnings at exit.

    Workers terminated by a cancel (Ctrl-C) leave their registrations of the pool's queue semaphores
    behind; the parent has already unlinked those, so the tracker's clean-up finds nothing and warns
    ("resource_tracker: '/mp-...': [Errno 2] No such file or directory") on the user's terminal after
    our one-line message. Nothing leaks. The tracker is a fresh interpreter that takes the parent's -W
    options when it starts, so the filter is added to them before the first pool or cluster.
    """
    if TRACKER_NOISE not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_NOISE)


def _leave(code: int = 0):
    """A worker's way out: remove its extracted FMUs, then leave without the interpreter's teardown
    (see _worker_init)."""
    instance = sys.modules.get("pneucosim.fmi.instance")  # loaded when the worker ran a point
    if instance is not None:
        instance.remove_extracted()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _worker_init():
    """In each pool worker: leave Ctrl-C to the parent, exit when the parent dies (kill -9), and exit
    at once when the pool shuts down or terminates it (a cancel).

    The pool's queues do not tell an idle worker that its parent is gone (every worker holds both
    ends), so a thread waits on the parent's sentinel and ends the process. At shut-down _leave
    removes the worker's extracted FMUs and skips the teardown of numpy, pydantic, fmpy and the
    embedded FMU objects: 0.1-0.15 s a worker, which the parent waited for at the end of every sweep
    (and the teardown that can crash after an interrupt, as cli.entry notes).
    """
    atexit.register(_leave)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda signum, frame: _leave(128 + signum))  # a cancel terminates: clean up too
    parent = multiprocessing.parent_process()
    if parent is not None:
        def watch():
            multiprocessing.connection.wait([parent.sentinel])
            _leave(1)
        threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class LocalPool:
    """A process pool of `workers` spawned processes."""

    def __init__(self, workers: int):
        self.workers = workers
        self.context = multiprocessing.get_context("spawn")
        # the pool's workers are the children started after this point (no multiprocessing queue or
        # lock for them to report through: a named semaphore left by terminated workers makes the
        # resource tracker print warnings at exit)
        self._before = {p.pid for p in multiprocessing.active_children()}
        _quiet_resource_tracker()
        self.pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=self.context, initializer=_worker_init)

    def processes(self) -> list:
        """The live worker processes of this pool (multiprocessing.Process objects): the children of
        this process started since the pool was made (pneucosim runs one pool at a time)."""
        return [p for p in multiprocessing.active_children() if p.pid not in self._before]

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def as_completed(self, futures):
        return cf.as_completed(futures)

    def close(self, cancel: bool = False) -> None:
        if not cancel:
            self.pool.shutdown(wait=True)
            return
        processes = self.processes()
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(timeout=5)


class Inline:
    """Runs fn(*args) at submit, in this process; the futures are already done."""

    workers = 1

    def submit(self, fn, *args):
        future = cf.Future()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - delivered through future.result(), as a pool does
            future.set_exception(exc)
        return future

    def as_completed(self, futures):
        return iter(futures)

    def close(self, cancel: bool = False) -> None:
        pass


class DaskExecutor:
    """A dask.distributed Client; with address 'local' it owns a LocalCluster of `workers` processes."""

    def __init__(self, address: str, workers: int):
        try:
            import distributed
        except ImportError:
            raise ScenarioError(f"--scheduler: Dask is not installed; {INSTALL_HINT}") from None
        self.distributed, self.cluster = distributed, None
        _quiet_resource_tracker()
        try:
            if address == "local":
                self.cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                        dashboard_address=":0", silence_logs=logging.ERROR)
                address = self.cluster.scheduler_address
            self.client = distributed.Client(address, timeout="10s")
        except (OSError, TimeoutError) as exc:
            if self.cluster is not None:
                self.cluster.close()
            raise ScenarioError(f"--scheduler {address}: cannot connect to a Dask scheduler: {exc}") from None
        self.workers = len(self.client.scheduler_info().get("workers", {}))
        self.futures = []

    def submit(self, fn, *args):
        future = self.client.submit(fn, *args, pure=False)
        self.futures.append(future)
        return future

    def as_completed(self, futures):
        return self.distributed.as_completed(futures)

    def close(self, cancel: bool = False) -> None:
        if cancel:
            pending = [f for f in self.futures if not f.done()]
            if pending:
                self.client.cancel(pending)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def validate(scheduler: str | None, workers: int | None) -> None:
    """Check the options before anything is written: workers >= 1, Dask installed for --scheduler."""
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers: must be >= 1, got {workers}")
    if scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ScenarioError(f"--scheduler: Dask is not installed; {INSTALL_HINT}") from None


def default_workers() -> int:
    """The one default worker count of sweeps and studies: the number of cores."""
    return os.cpu_count() or 1


def make(scheduler: str | None, workers: int | None, points: int, inline: bool = False):
    """A LocalPool (scheduler None) or a DaskExecutor; workers default to the number of cores.

    inline: with one worker and no scheduler, an Inline executor instead of a one-process pool."""
    validate(scheduler, workers)
    workers = workers or default_workers()
    if scheduler is None:
        workers = max(1, min(workers, points))
        return Inline() if inline and workers == 1 else LocalPool(workers)
    return DaskExecutor(scheduler, workers)
