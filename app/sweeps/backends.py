"""Where sweep runs go: ``local`` (a process pool on this machine) or ``dask``
(an existing Dask distributed cluster). Both run the same ``run_task``, so a
run's metrics do not depend on where it ran.

A backend reports each run through ``Events``: done (result), retry (its
worker died; it runs again) or failed (its own exception, or its worker died
more than ``retries`` times). A run that raises is not retried: the same
seed raises again.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from app.sweeps.task import RunTask, run_task

RunFn = Callable[[RunTask], dict[str, Any]]


class Events(Protocol):
    def dispatched(self, task: RunTask) -> None: ...
    def done(self, task: RunTask, result: dict[str, Any]) -> None: ...
    def retry(self, task: RunTask, error: str) -> None: ...
    def failed(self, task: RunTask, error: str, attempts: int) -> None: ...


class Backend(Protocol):
    name: str

    def run(self, tasks: Iterable[RunTask], events: Events, stop: threading.Event) -> bool:
        """Run every task; False if ``stop`` was set before all finished."""
        ...


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


# -- local: a process pool ---------------------------------------------------
_started: Any = None  # in a pool worker: where it says which run it starts


def _init_worker(started: Any) -> None:
    global _started
    _started = started
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the sweep in the parent, which ends the pool


def _call(fn: RunFn, task: RunTask) -> dict[str, Any]:
    _started.put((os.getpid(), task.index))  # synchronous: in the pipe before the run can kill its worker
    return fn(task)


UNREAD_EXIT = 255  # multiprocessing.popen_forkserver's exit code when the fork server cannot report it


class LocalBackend:
    """A process pool of ``workers`` processes (default: one per core).

    When a worker dies (SIGKILL, out of memory, a crash in native code) the
    pool breaks and every run in it fails with BrokenProcessPool. The pool is
    rebuilt; the run that was on the dead worker is charged one attempt, the
    others (whose workers the pool itself terminated) go back to the queue
    free. Workers come from a fork server: forking a threaded server directly
    is unsafe.
    """

    name = "local"

    def __init__(self, workers: int = 0, retries: int = 2, fn: RunFn = run_task,
                 start_method: str = "forkserver") -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.retries = retries
        self.fn = fn
        self.ctx = mp.get_context(start_method)
        if start_method == "forkserver":
            self.ctx.set_forkserver_preload(["app.sweeps.task", "app.presets", "app.behaviours"])
        self._procs: dict[int, Any] = {}
        self._started: Any = None
        self._running: dict[int, int] = {}  # worker pid -> run index it last started

    def worker_pids(self) -> list[int]:
        return [p for p, proc in list(self._procs.items()) if proc.exitcode is None]

    def _new_pool(self) -> ProcessPoolExecutor:
        self._started = self.ctx.SimpleQueue()
        self._running = {}
        self._procs = {}
        return ProcessPoolExecutor(self.workers, mp_context=self.ctx, initializer=_init_worker,
                                   initargs=(self._started,))

    def _drain(self) -> None:
        while self._started is not None and not self._started.empty():
            pid, index = self._started.get()
            self._running[pid] = index

    def _kill(self, pool: ProcessPoolExecutor) -> None:
        for proc in list(self._procs.values()):
            if proc.exitcode is None:
                proc.kill()
        pool.shutdown(wait=True, cancel_futures=True)

    def _culprits(self, broken: list[RunTask]) -> tuple[set[int], str]:
        """Run indices that were on a worker that died by itself (not terminated by the pool)."""
        for proc in self._procs.values():
            proc.join(timeout=2)
        self._drain()
        dead = {pid: p.exitcode for pid, p in self._procs.items() if p.exitcode not in (0, None, -signal.SIGTERM)}
        # 255 is the fork server's "could not read how it ended": when a worker also died
        # with a real code, the 255s are the pool's own shutdown of the others, not deaths
        sure = {pid: c for pid, c in dead.items() if c != UNREAD_EXIT}
        dead = sure or dead
        indices = {t.index for t in broken}
        if not dead or any(pid not in self._running for pid in dead):
            culprits = indices  # a death we cannot place: charge every broken run
        else:  # a worker that died idle (its last run had finished) charges none
            culprits = {self._running[pid] for pid in dead} & indices
        codes = ", ".join(str(c) for c in dead.values()) or "unknown"
        return culprits, f"worker process died (exit code {codes})"

    def run(self, tasks: Iterable[RunTask], events: Events, stop: threading.Event) -> bool:
        todo = deque(tasks)
        attempts = {t.index: t.attempts for t in todo}
        inflight: dict[Future[dict[str, Any]], RunTask] = {}
        pool: ProcessPoolExecutor | None = None
        try:
            while todo or inflight:
                if stop.is_set():
                    return False
                if pool is None:
                    pool = self._new_pool()
                pool_broke = False
                while todo and len(inflight) < 2 * self.workers:
                    task = todo.popleft()
                    try:
                        fut = pool.submit(_call, self.fn, task)
                    except BrokenProcessPool:  # broke since the last wait
                        todo.appendleft(task)
                        pool_broke = True
                        break
                    events.dispatched(task)
                    inflight[fut] = task
                self._procs.update(getattr(pool, "_processes", None) or {})
                done, _ = wait(list(inflight), timeout=None if pool_broke else 0.25, return_when=FIRST_COMPLETED)
                self._drain()
                broken: list[RunTask] = []
                if pool_broke or any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    pool_broke = True
                    done, _ = wait(list(inflight))  # the rest fail at once too
                for fut in done:
                    task = inflight.pop(fut)
                    exc = fut.exception()
                    if exc is None:
                        events.done(task, fut.result())
                    elif isinstance(exc, BrokenProcessPool):
                        broken.append(task)
                    else:
                        events.failed(task, _error(exc), attempts[task.index])
                if pool_broke:
                    culprits, why = self._culprits(broken)
                    pool.shutdown(wait=True)
                    pool = None
                    for task in reversed(broken):
                        if task.index in culprits:
                            attempts[task.index] += 1
                            if attempts[task.index] > self.retries:
                                events.failed(task, why, attempts[task.index])
                                continue
                            events.retry(task, why)
                        todo.appendleft(task)
            return True
        finally:
            if pool is not None:
                self._kill(pool)


# -- dask: an existing distributed cluster -----------------------------------
class DaskBackend:
    """Runs go to a Dask scheduler as one task each. The scheduler itself
    reschedules a task whose worker died (``distributed.scheduler.allowed-failures``)
    and then raises KilledWorker; that counts as one attempt here."""

    name = "dask"

    def __init__(self, address: str, retries: int = 2, fn: RunFn = run_task, timeout: float = 30) -> None:
        self.address = address
        self.retries = retries
        self.fn = fn
        self.timeout = timeout

    def run(self, tasks: Iterable[RunTask], events: Events, stop: threading.Event) -> bool:
        from distributed import Client, as_completed
        from distributed.scheduler import KilledWorker

        tag = uuid.uuid4().hex[:8]
        with Client(self.address, timeout=self.timeout, set_as_default=False) as client:
            attempts: dict[int, int] = {}
            futs: dict[str, tuple[Any, RunTask]] = {}
            pending = as_completed(loop=client.loop)

            def submit(task: RunTask) -> None:
                events.dispatched(task)
                key = f"swarmlab-{task.sweep_id}-{task.index}-{attempts[task.index]}-{tag}"
                fut = client.submit(self.fn, task, key=key, pure=False, retries=0)
                futs[fut.key] = (fut, task)
                pending.add(fut)

            for task in tasks:
                attempts[task.index] = task.attempts
                submit(task)
            while not pending.is_empty():
                if stop.is_set():
                    pending.clear()
                    client.cancel([f for f, _ in futs.values()])
                    return False
                if not pending.has_ready():
                    time.sleep(0.05)
                    continue
                for fut in pending.next_batch(block=False):
                    _, task = futs.pop(fut.key)
                    if fut.status == "finished":
                        events.done(task, fut.result())
                        continue
                    exc = fut.exception() if fut.status == "error" else None
                    if exc is not None and not isinstance(exc, KilledWorker):
                        events.failed(task, _error(exc), attempts[task.index])
                        continue
                    attempts[task.index] += 1
                    why = _error(exc) if exc is not None else f"task {fut.status} on the cluster"
                    if attempts[task.index] > self.retries:
                        events.failed(task, why, attempts[task.index])
                    else:
                        events.retry(task, why)
                        submit(task)
        return True


def make_backend(name: str, *, workers: int = 0, scheduler: str | None = None, retries: int = 2,
                 fn: RunFn = run_task) -> Backend:
    if name == "local":
        return LocalBackend(workers, retries, fn)
    if name == "dask":
        if not scheduler:
            raise ValueError("the dask backend needs a scheduler address (SWARMLAB_DASK_SCHEDULER or --scheduler)")
        return DaskBackend(scheduler, retries, fn)
    raise ValueError(f"unknown backend {name!r} (local or dask)")
