"""Sweep throughput: runs per minute of the same sweep on 1 and 2 local pool
workers, and their ratio; and the overhead per run of the Dask backend against
the local pool (same sweep, same number of worker processes).

The 1- and 2-worker sweeps are timed in alternating rounds and the ratio is
taken per round (medians reported), so a change in machine load falls on
both. The pool start (fork server, imports) is timed apart and reported, not
counted in the runs per minute: a sweep pays it once. Beside each, the same
runs in 1 and 2 bare processes (no pool, no store, no queue) give the
machine's own ratio: what the pool could reach here at best. The pool's busy
fraction (time its workers spent inside runs / (wall x workers)) says how
much of the wall the pool itself loses, whatever the load.

    .venv/bin/python bench/sweep_scaling.py [--runs 12] [--steps 3000] [--rounds 3] [--no-dask]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import shutil
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from app.settings import Settings
from app.sweeps.backends import Backend, DaskBackend, LocalBackend
from app.sweeps.spec import SweepRequest, SweepSpec, resolve
from app.sweeps.task import RunTask, run_task


class _Count:
    def __init__(self) -> None:
        self.n_done = 0
        self.n_failed = 0
        self.busy = 0.0  # seconds the workers spent inside runs

    def dispatched(self, task: RunTask) -> None:
        pass

    def done(self, task: RunTask, result: dict[str, Any]) -> None:
        self.n_done += 1
        self.busy += result["wall_s"]

    def retry(self, task: RunTask, error: str) -> None:
        pass

    def failed(self, task: RunTask, error: str, attempts: int) -> None:
        self.n_failed += 1


BUSY: dict[int, list[float]] = {1: [], 2: []}  # per local sweep: worker time in runs / (wall x workers)


def timed(backend: Backend, spec: SweepSpec) -> float:
    events = _Count()
    t0 = time.perf_counter()
    backend.run(spec.tasks("bench"), events, threading.Event())
    wall = time.perf_counter() - t0
    assert events.n_done == spec.total, f"{events.n_failed} runs failed"
    if isinstance(backend, LocalBackend) and spec.total > 2:
        BUSY[backend.workers].append(events.busy / (wall * backend.workers))
    return wall


def _share(tasks: list[RunTask]) -> None:
    for t in tasks:
        run_task(t)


def bare(spec: SweepSpec, workers: int) -> float:
    """The same runs split over ``workers`` plain processes: the machine's ceiling."""
    ctx = mp.get_context("forkserver")
    tasks = spec.tasks("bench")
    procs = [ctx.Process(target=_share, args=(tasks[i::workers],)) for i in range(workers)]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t0


def sweep(preset: str, runs: int, steps: int) -> SweepSpec:
    return resolve(SweepRequest(preset=preset, seeds=runs, steps=steps), Settings())


def start_cluster(workers: int) -> tuple[str, list[subprocess.Popen[bytes]]]:
    dask = shutil.which("dask", path=str(Path(sys.executable).parent))
    assert dask, "the dask CLI is not installed"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0"], **quiet)]
    procs += [subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host", "127.0.0.1",
                                "--dashboard-address", ":0"], **quiet) for _ in range(workers)]
    from distributed import Client

    with Client(address, timeout=60, set_as_default=False) as c:
        c.wait_for_workers(workers, timeout=60)
    return address, procs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="aggregation-strategy-1")
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--tiny-runs", type=int, default=40, help="runs of 10 steps for the per-run overhead")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    spec = sweep(args.preset, args.runs, args.steps)
    warm = sweep(args.preset, 2, 1)
    fork_server = timed(LocalBackend(1), warm)  # the fork server starts once per process
    start = {w: timed(LocalBackend(w), warm) for w in (1, 2)}  # a pool's start + 2 one-step runs
    walls: dict[int, list[float]] = {1: [], 2: []}
    bare_walls: dict[int, list[float]] = {1: [], 2: []}
    for r in range(args.rounds):
        for w in ((1, 2) if r % 2 == 0 else (2, 1)):
            walls[w].append(timed(LocalBackend(w), spec) - start[w])
            bare_walls[w].append(bare(spec, w))
    rpm = {w: [60 * spec.total / x for x in walls[w]] for w in walls}
    ratios = [b / a for a, b in zip(rpm[1], rpm[2], strict=True)]
    machine = [a / b for a, b in zip(bare_walls[1], bare_walls[2], strict=True)]
    out: dict[str, object] = {
        "preset": args.preset, "runs": spec.total, "steps": args.steps,
        "fork_server_start_s": round(fork_server, 2),
        "pool_start_s": {str(w): round(s, 2) for w, s in start.items()},
        "runs_per_min_1_worker": round(statistics.median(rpm[1]), 1),
        "runs_per_min_2_workers": round(statistics.median(rpm[2]), 1),
        "ratio_2_over_1": round(statistics.median(ratios), 2),
        "ratio_per_round": [round(x, 2) for x in ratios],
        "pool_busy_fraction": {str(w): round(statistics.median(b), 3) for w, b in BUSY.items() if b},
        "bare_processes_ratio_2_over_1": round(statistics.median(machine), 2),
        "bare_ratio_per_round": [round(x, 2) for x in machine],
    }
    print(f"{spec.total} runs of {args.preset}, {args.steps} steps: "
          f"{out['runs_per_min_1_worker']} runs/min on 1 worker, {out['runs_per_min_2_workers']} on 2 "
          f"(ratio {out['ratio_2_over_1']}, per round {out['ratio_per_round']}; pool start {out['pool_start_s']} s); "
          f"bare processes: ratio {out['bare_processes_ratio_2_over_1']} (per round {out['bare_ratio_per_round']}); "
          f"workers busy in runs {out['pool_busy_fraction']} of the wall")
    if not args.no_dask:
        address, procs = start_cluster(2)
        try:
            tiny = sweep("random-walk", args.tiny_runs, 10)
            timed(DaskBackend(address), tiny)  # workers import the lab once
            local_tiny = [timed(LocalBackend(2), tiny) - start[2] for _ in range(args.rounds)]
            dask_tiny = [timed(DaskBackend(address), tiny) for _ in range(args.rounds)]
            dask_real = [timed(DaskBackend(address), spec) for _ in range(max(1, args.rounds - 1))]
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                p.wait(timeout=15)
        per_run_ms = 1000 * (statistics.median(dask_tiny) - statistics.median(local_tiny)) / tiny.total
        out |= {"dask_tiny_run_wall_s": round(statistics.median(dask_tiny), 2),
                "local_tiny_run_wall_s": round(statistics.median(local_tiny), 2),
                "dask_overhead_ms_per_run": round(per_run_ms, 1),
                "runs_per_min_dask_2_workers": round(60 * spec.total / statistics.median(dask_real), 1)}
        print(f"Dask, 2 workers: {out['runs_per_min_dask_2_workers']} runs/min on the same sweep; "
              f"overhead {out['dask_overhead_ms_per_run']} ms per run over the local pool "
              f"({tiny.total} runs of 10 steps: {out['dask_tiny_run_wall_s']} s vs {out['local_tiny_run_wall_s']} s)")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
