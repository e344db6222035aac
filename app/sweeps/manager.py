"""The sweeps of a server: validated, stored, run in a background thread each,
within the limits of its Settings; unfinished sweeps resume on start-up."""

from __future__ import annotations

import logging
import secrets
import threading
import time
from typing import Any

from app.live.access import may_stored, require_stored, token_digest
from app.live.errors import Conflict, Invalid, NotFound
from app.settings import Settings
from app.sweeps.backends import Backend, RunFn, make_backend
from app.sweeps.spec import SweepRequest, SweepSpec, resolve
from app.sweeps.store import SweepStore
from app.sweeps.task import RunTask, run_task

log = logging.getLogger(__name__)


class _Recorder:
    """Backend events -> the store, at once (a finished run is committed before the next is read)."""

    def __init__(self, store: SweepStore, sweep_id: str) -> None:
        self.store = store
        self.sweep_id = sweep_id
        self.finished_here = 0  # runs ended in this process: the rate behind the time-left estimate
        self.since = time.time()

    def dispatched(self, task: RunTask) -> None:
        self.store.dispatched(task)

    def done(self, task: RunTask, result: dict[str, Any]) -> None:
        if self.store.finish(task, result):
            self.finished_here += 1

    def retry(self, task: RunTask, error: str) -> None:
        log.warning("sweep %s run %d: %s; retrying", task.sweep_id, task.index, error)
        self.store.retry(task, error)

    def failed(self, task: RunTask, error: str, attempts: int) -> None:
        log.warning("sweep %s run %d failed: %s", task.sweep_id, task.index, error)
        self.store.fail(task, error, attempts)
        self.finished_here += 1


class _Active:
    def __init__(self, recorder: _Recorder) -> None:
        self.recorder = recorder
        self.stop = threading.Event()
        self.cancelled = False
        self.thread: threading.Thread | None = None


class SweepManager:
    def __init__(self, settings: Settings, store: SweepStore | None = None, fn: RunFn = run_task) -> None:
        self.settings = settings
        self.path = settings.data_dir / "sweeps.sqlite"
        self._store = store
        self.fn = fn  # what a run does (tests swap in one that kills its worker)
        self._active: dict[str, _Active] = {}
        self._lock = threading.Lock()
        self._closed = False

    @property
    def store(self) -> SweepStore:
        """Opened (and created) on first use: a server that never sweeps leaves no file behind."""
        if self._store is None:
            self._store = SweepStore(self.path)
        return self._store

    def _has_store(self) -> bool:
        return self._store is not None or self.path.exists()

    def backend(self) -> Backend:
        s = self.settings
        return make_backend(s.backend, workers=s.sweep_workers, scheduler=s.dask_scheduler,
                            retries=s.sweep_retries, fn=self.fn)

    # -- life -----------------------------------------------------------
    def start(self) -> list[str]:
        """Resume every sweep the store has as running (a server stopped or killed mid-sweep)."""
        if not self._has_store():
            return []
        resumed = self.store.ids(("running",))
        for sid in resumed:
            log.info("resuming sweep %s (%d runs left)", sid, self.store.summary(sid)["pending"])
            self._launch(sid)
        return resumed

    def close(self) -> None:
        """Stop the runners; unfinished sweeps stay "running" in the store and resume at the next start."""
        self._closed = True
        with self._lock:
            active = list(self._active.values())
        for a in active:
            a.stop.set()
        for a in active:
            if a.thread is not None:
                a.thread.join(timeout=10)
        if self._store is not None:
            self._store.close()

    # -- sweeps ---------------------------------------------------------
    def create(self, request: SweepRequest, token: str | None = None) -> str:
        """Validate, store and start a sweep; ``token`` (its digest is stored) may cancel it, as may the admin."""
        spec = resolve(request, self.settings)
        with self._lock:
            if len(self._active) >= self.settings.max_sweeps_running:
                raise Invalid(f"the limit max_sweeps_running={self.settings.max_sweeps_running} is reached; "
                              "wait for a sweep to finish or cancel one", ("body",))
            sid = secrets.token_hex(4)
            while self.store.exists(sid):
                sid = secrets.token_hex(4)
            self.store.create(sid, spec, self.settings.backend, token_digest(token) if token else None)
            self._launch_locked(sid)
        return sid

    def _launch(self, sid: str) -> None:
        with self._lock:
            self._launch_locked(sid)

    def _launch_locked(self, sid: str) -> None:
        active = _Active(_Recorder(self.store, sid))
        active.thread = threading.Thread(target=self._run, args=(sid, active), name=f"sweep-{sid}", daemon=True)
        self._active[sid] = active
        active.thread.start()

    def _run(self, sid: str, active: _Active) -> None:
        try:
            finished = self.backend().run(self.store.unfinished(sid), active.recorder, active.stop)
            if finished:
                self.store.set_state(sid, "done")
            elif active.cancelled:
                self.store.set_state(sid, "cancelled")
        except Exception as e:  # e.g. no Dask scheduler at the address: the sweep says why
            log.exception("sweep %s stopped", sid)
            if not self._closed:
                self.store.set_state(sid, "error", f"{type(e).__name__}: {e}")
        finally:
            with self._lock:
                self._active.pop(sid, None)

    def may_control(self, sid: str, token: str | None) -> bool:
        self._check(sid)
        return may_stored(self.store.token_digest(sid), token, self.settings.admin_token)

    def require_control(self, sid: str, token: str | None) -> None:
        """401 without a token, 403 with one that is neither the sweep's nor the admin's."""
        self._check(sid)
        require_stored(self.store.token_digest(sid), token, self.settings.admin_token, "sweep")

    def cancel(self, sid: str) -> None:
        self._check(sid)
        with self._lock:
            active = self._active.get(sid)
        if active is None:
            raise Conflict(f"sweep {sid!r} is not running ({self.store.summary(sid)['state']})")
        active.cancelled = True
        active.stop.set()
        if active.thread is not None:
            active.thread.join(timeout=30)

    # -- reading --------------------------------------------------------
    def _check(self, sid: str) -> None:
        if not self._has_store() or not self.store.exists(sid):
            raise NotFound(f"sweep {sid!r} not found")

    def spec(self, sid: str) -> SweepSpec:
        self._check(sid)
        return self.store.spec(sid)

    def ids(self) -> list[str]:
        return self.store.ids() if self._has_store() else []

    def info(self, sid: str) -> dict[str, Any]:
        self._check(sid)
        s = self.store.summary(sid)
        spec = self.store.spec(sid)
        now = s["finished"] or time.time()
        with self._lock:
            active = self._active.get(sid)
        eta = None
        if active is not None and active.recorder.finished_here:
            rate = active.recorder.finished_here / max(time.time() - active.recorder.since, 1e-9)
            eta = s["pending"] / rate
        elif s["state"] == "done":
            eta = 0.0
        return {"id": sid, "state": s["state"], "error": s["error"], "backend": s["backend"],
                "preset": spec.preset, "sweep": spec.sweep, "grid": spec.grid, "seeds": spec.seeds,
                "steps": spec.steps, "metrics_every": spec.metrics_every,
                "runs_total": s["total"], "runs_done": s["done"], "runs_failed": s["failed"],
                "runs_pending": s["pending"], "created": s["created"], "elapsed_s": now - s["created"],
                "eta_s": eta}

    def runs(self, sid: str, series: bool = False) -> list[dict[str, Any]]:
        self._check(sid)
        return self.store.runs(sid, series=series)
