"""A sweep run to the end in this process, its records kept in memory (the
CLI's ``swarmlab sweep``): the same backends and CSV as the server's sweeps,
without the store."""

from __future__ import annotations

import threading
import time
from typing import Any

from app.sweeps.backends import Backend
from app.sweeps.spec import SweepSpec
from app.sweeps.task import RunTask


class _Collect:
    def __init__(self, spec: SweepSpec, progress: Any) -> None:
        self.records: dict[int, dict[str, Any]] = {
            t.index: {"index": t.index, "values": t.values, "seed": t.seed, "state": "pending", "attempts": 0,
                      "dispatches": 0, "error": None, "final": {}, "series": {}, "wall_s": None, "worker": None,
                      "finished": None}
            for t in spec.tasks("cli")}
        self.progress = progress

    def dispatched(self, task: RunTask) -> None:
        self.records[task.index]["dispatches"] += 1

    def done(self, task: RunTask, result: dict[str, Any]) -> None:
        self.records[task.index].update(state="done", final=result["final"], series=result["series"],
                                        wall_s=result.get("wall_s"), worker=result.get("worker"),
                                        finished=time.time(), error=None)
        self._tick()

    def retry(self, task: RunTask, error: str) -> None:
        rec = self.records[task.index]
        rec["attempts"] += 1
        rec["error"] = error

    def failed(self, task: RunTask, error: str, attempts: int) -> None:
        self.records[task.index].update(state="failed", error=error, attempts=attempts, finished=time.time())
        self._tick()

    def _tick(self) -> None:
        if self.progress is not None:
            self.progress.update(1)


def run_inline(spec: SweepSpec, backend: Backend, progress: Any = None) -> list[dict[str, Any]]:
    """Every run of ``spec``, in run order (``progress``: a tqdm-like bar, updated per finished run)."""
    collect = _Collect(spec, progress)
    backend.run(spec.tasks("cli"), collect, threading.Event())
    return [collect.records[i] for i in sorted(collect.records)]
