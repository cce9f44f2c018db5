"""Where tasks run: in this process, in local worker processes, or on a Dask cluster.

All three take the same tasks (`velscale.sweep.run.run_task` payloads) and hand each finished task's
result to a callback in the calling process, which writes it to the store; so the same spec makes the
same store whichever executor ran it. Tasks are submitted a few per worker at a time, so Ctrl-C stops
soon: the results already finished are handed over, the rest are cancelled and the exception is
re-raised.

- `InProcess`: one task after the other (``--workers 1``).
- `ProcessPool`: `concurrent.futures.ProcessPoolExecutor` whose workers start with the compiled
  kernels loaded: forked from this process once it has loaded them, where that is safe (no other
  thread running Python code: `fork_is_safe`), else forked by a ``forkserver`` that preloads
  velscale and the kernels (`velscale.sweep._preload`; no forked copy of a threaded parent). A fork
  costs milliseconds; the server, a second interpreter importing everything, ≈ 0.7 s of CPU. Each
  worker ignores SIGINT (the parent handles Ctrl-C).
- `DaskExecutor`: ``LocalCluster(n)`` (processes, one thread each, on 127.0.0.1 only, no dashboard,
  forked by a forkserver preloaded with distributed, velscale and the kernels where there is one,
  started early by `prestart_dask`; fewer periodic callbacks: `_LOCAL_CONFIG`) or an existing
  scheduler, whose workers run `warm_up` once. An unreachable scheduler is a `SchedulerError` before
  anything is written.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from velscale.errors import ValidationError, VelscaleError
from velscale.sweep.run import run_task, warm_up

__all__ = [
    "DaskExecutor",
    "InProcess",
    "ProcessPool",
    "SchedulerError",
    "default_workers",
    "fork_is_safe",
    "prestart_dask",
]

Handler = Callable[[dict[str, Any]], None]


class SchedulerError(VelscaleError, ConnectionError):
    """The Dask scheduler cannot be reached (the message names the address)."""


def default_workers() -> int:
    """The CPUs this process may use (affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class InProcess:
    """Run tasks one after the other in this process."""

    n_workers = 1
    name = "in-process"

    def __init__(self) -> None:
        warm_up()  # load the compiled kernels now, as the other executors do at start-up

    def run(self, tasks: Iterable[dict[str, Any]], handle: Handler) -> None:
        """Run every task and hand each result to `handle` as it finishes."""
        for task in tasks:
            handle(run_task(task))

    def close(self) -> None:
        """Nothing to release."""


def _die_with_parent(parent: int | None) -> None:
    """Linux: have the kernel kill this worker when the process that forked it ends, so that a
    ``kill -9`` of the sweep leaves no worker behind (blocked forever on its task queue, whose other
    end it holds itself). `parent`: the sweep's pid where it forked this worker directly (a parent
    that ended before the request took effect is then noticed too), None for a forkserver's worker,
    `_NO_WATCH` for one forked by a thread other than the main one."""
    if parent == _NO_WATCH or not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # no libc prctl here: the worker may outlive a kill -9
        return
    if parent is not None and os.getppid() != parent:
        os._exit(1)


#: prctl option of `_die_with_parent` (linux/prctl.h).
_PR_SET_PDEATHSIG = 1
#: `_die_with_parent`'s `parent` when the worker was forked by a thread other than the main one,
#: which may end before the sweep: no parent-death signal then.
_NO_WATCH = -1


def _init_worker(parent: int | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker inherits the CLI's handler
    _die_with_parent(parent)
    warm_up()  # a no-op's cost where the kernels came loaded (fork, preloaded forkserver)


def fork_is_safe() -> bool:
    """True when this process may ``fork`` its workers: it runs on Linux and no thread but the
    main one runs Python code (a forked child inherits no lock another thread held). The
    idle thread pools of native libraries (OpenBLAS under numpy and scipy, jemalloc under pyarrow)
    are not counted: they handle a fork themselves (``pthread_atfork``). From Python 3.12, where
    ``os.fork`` warns whenever the process has more than one OS thread, only a single-threaded
    process qualifies."""
    if not sys.platform.startswith("linux"):  # macOS: system frameworks are not fork-safe
        return False
    if threading.active_count() != 1:
        return False
    if sys.version_info >= (3, 12):
        try:
            return len(os.listdir("/proc/self/task")) == 1
        except OSError:
            return False
    return True


def _context(method: str | None = None) -> Any:
    """The start method of the pool's workers: ``fork`` where `fork_is_safe` (the kernels are
    loaded here first, so every worker starts with them, at the cost of a fork), else
    ``forkserver`` (``spawn`` where there is none), its server preloading the main module and
    `velscale.sweep._preload`: the server imports velscale and loads the compiled kernels once, and
    every worker forked from it starts with them (a server already running in this process keeps
    its own preload; the workers' initializer then loads the kernels itself). `method` forces one
    (tests)."""
    if method is None:
        method = "fork" if fork_is_safe() else "forkserver"
    if method == "fork":
        warm_up()
        return multiprocessing.get_context("fork")
    if method == "forkserver" and "forkserver" not in multiprocessing.get_all_start_methods():
        method = "spawn"
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(["__main__", "velscale.sweep._preload"])
    return ctx


class ProcessPool:
    """Run tasks in `n_workers` local processes (``fork`` where `fork_is_safe`, else
    ``forkserver``; `start_method` forces one)."""

    name = "process-pool"

    def __init__(self, n_workers: int, *, start_method: str | None = None) -> None:
        self.n_workers = int(n_workers)
        ctx = _context(start_method)
        self.start_method = ctx.get_start_method()
        # the kernel's parent-death signal follows the *thread* that forked: watch the sweep's pid
        # only where its main thread forks (a forkserver's workers watch the server)
        forked_here = self.start_method == "fork"
        main = threading.current_thread() is threading.main_thread()
        parent: int | None = os.getpid() if forked_here else None
        if forked_here and not main:
            parent = _NO_WATCH
        self._pool = cf.ProcessPoolExecutor(
            max_workers=self.n_workers,
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(parent,),
        )
        # start every worker now (processes are spawned on demand, one per submission that finds
        # none idle) so that a broken worker start fails here, before anything is written
        for fut in [self._pool.submit(os.getpid) for _ in range(self.n_workers)]:
            fut.result()

    def run(self, tasks: Iterable[dict[str, Any]], handle: Handler) -> None:
        """Run every task and hand each result to `handle` (in this process) as it finishes."""
        it: Iterator[dict[str, Any]] = iter(tasks)
        pending: set[cf.Future[dict[str, Any]]] = set()

        def fill() -> None:
            while len(pending) < 2 * self.n_workers:
                task = next(it, None)
                if task is None:
                    return
                pending.add(self._pool.submit(run_task, task))

        try:
            fill()
            while pending:
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    pending.discard(fut)
                    handle(fut.result())
                fill()
        except KeyboardInterrupt:
            for fut in list(pending):
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    handle(fut.result())
            self._abort()
            raise

    def _abort(self) -> None:
        # tasks in flight are lost anyway: stop their processes instead of waiting for them
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()

    def close(self) -> None:
        """Shut the pool down."""
        self._pool.shutdown(wait=True, cancel_futures=True)


#: Dask settings of a LocalCluster started here (and of its client): the workers forked by the
#: forkserver (preloaded with distributed, velscale and the compiled kernels: `prestart_dask`); no
#: statistical profiler in them (a thread that samples the running task every 10 ms, competing for
#: the GIL); and rarer periodic callbacks, which on 2 cores compete with the runs: the event-loop
#: tick (20 ms, a health check only), the system monitor (0.5 s, dashboard statistics), the memory
#: monitors of workers and nannies (0.1 s; a sweep's tasks hold a few MB), the cluster's widget repr
#: (0.5 s) and the client's scheduler-info refresh (2 s); and no work stealing (tasks are handed out
#: a few per worker at a time here: nothing to steal). Idle, a LocalCluster(2) then costs ≈ 1.3 % of
#: a core instead of ≈ 6.5 % (measured with psutil over 10 s).
_LOCAL_CONFIG = {
    "distributed.worker.multiprocessing-method": "forkserver",
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.deploy.cluster-repr-interval": "10s",
    "distributed.client.scheduler-info-interval": "10s",
    "distributed.scheduler.work-stealing": False,
}

#: What the forkserver of a LocalCluster's workers imports before it forks them.
_DASK_PRELOAD = ["__main__", "distributed", "velscale.sweep._preload"]


def prestart_dask() -> None:
    """Start the forkserver that will fork a LocalCluster's workers now, preloading distributed,
    the main module and `velscale.sweep._preload` (the kernels loaded), so that it boots while this
    process imports distributed and starts the scheduler instead of after. A server already
    running keeps what it preloaded; distributed's own preload list (`distributed.utils.
    get_mp_context`, set once per process) then has no effect. Where there is no forkserver this
    does nothing."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    from multiprocessing import forkserver

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_DASK_PRELOAD)
    forkserver.ensure_running()


class DaskExecutor:
    """Run tasks on a Dask distributed cluster: a new ``LocalCluster(n)`` or an existing scheduler.

    Parameters
    ----------
    n_local : int, optional
        Start a LocalCluster with this many worker processes (one thread each).
    address : str, optional
        ``tcp://HOST:PORT`` of a running scheduler (its workers must import this velscale).
    timeout : float
        Seconds to wait for the scheduler before `SchedulerError`.
    """

    name = "dask"

    def __init__(
        self, *, n_local: int | None = None, address: str | None = None, timeout: float = 10.0
    ) -> None:
        from velscale.sweep.store import require

        require("distributed")
        import logging

        import dask
        from distributed import Client, LocalCluster

        self._cluster: Any = None
        if (n_local is None) == (address is None):
            raise ValueError("give exactly one of n_local and address")
        if n_local is not None:
            prestart_dask()  # a no-op if run_sweep did it
            with dask.config.set(_LOCAL_CONFIG):  # the workers inherit it
                self._cluster = LocalCluster(
                    n_workers=int(n_local),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    preload=["velscale.sweep._preload"],
                )
                self.client = Client(self._cluster)
        else:
            try:
                self.client = Client(address, timeout=timeout)
            except ValueError as exc:
                raise ValidationError(
                    f"scheduler = {address!r} is not a scheduler address tcp://HOST:PORT ({exc})"
                ) from exc
            except (OSError, TimeoutError) as exc:
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise SchedulerError(
                    f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({first})"
                ) from exc
            try:
                self.client.wait_for_workers(1, timeout=timeout)
            except (OSError, TimeoutError) as exc:
                self.client.close()
                raise SchedulerError(
                    f"the Dask scheduler at {address} has no workers (waited {timeout:g} s)"
                ) from exc
            self.client.run(warm_up)  # the workers of an existing cluster load the kernels once
        # (a LocalCluster's workers have: forked from the preloaded server, or `preload` running
        # velscale.sweep._preload, which loads them, in each spawned one)
        self.n_workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        self.name = f"dask ({getattr(self.client.scheduler, 'address', address or 'local')})"

    def run(self, tasks: Iterable[dict[str, Any]], handle: Handler) -> None:
        """Run every task on the cluster and hand each result to `handle` as it finishes."""
        from distributed import wait

        it = iter(tasks)
        pending: set[Any] = set()

        def fill() -> None:
            while len(pending) < 2 * self.n_workers:
                task = next(it, None)
                if task is None:
                    return
                pending.add(self.client.submit(run_task, task, pure=False))

        try:
            fill()
            while pending:
                done, _ = wait(list(pending), return_when="FIRST_COMPLETED")
                for fut in done:
                    pending.discard(fut)
                    handle(fut.result())
                fill()
        except KeyboardInterrupt:
            for fut in list(pending):
                if fut.status == "finished":
                    handle(fut.result())
            self.client.cancel(list(pending))
            raise

    def close(self) -> None:
        """Close the client (and the LocalCluster it started)."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
