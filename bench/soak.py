"""Load and soak: a real ``swarmlab serve`` on loopback under a classroom's load.

It starts the server (its own data directory, free ports on 127.0.0.1, no
default preset), creates ``--sessions`` sessions of ``--robots`` robots
running at ``--speed``, opens one viewer websocket per session through the
relay (``/viewer/<id>``) that behaves like viser's browser client (it offers
the ``viser-v<version>`` subprotocol and sends a camera message, without which
viser never counts it as a client and the viewer sends no frames), and polls
every session over REST (``GET /sessions/{id}`` and ``/metrics`` every
``--poll-every`` s, a params PATCH every ``--patch-every`` s) for
``--minutes``. The first ``--warmup`` seconds (default 10% of the run, at
most 60 s) are not measured.

Reported: errors (any non-2xx answer, exception, websocket drop, viewer that
got no frames, traceback in the server's log, unclean stop), p50/p99 latency
of GET /sessions/{id} and of the PATCH, the steps per second each session
held against what its speed asks, websocket messages and bytes per viewer
client (a message is one viser window: frames queued before viser's sender
reads them are coalesced, so a session at speed 1 sends about one per
simulation step even though its viewer frames at up to 30 Hz), the
server's RSS (psutil: the process and its children) after the warm-up and at
the end, and how long SIGTERM took to stop it. Exit code 1 when there were
errors or the RSS grew more than ``--max-growth`` percent.

    .venv/bin/python bench/soak.py [--minutes 10] [--sessions 30] [--robots 50] [--json soak.json]

The viewer clients run on their own event loop in a thread, the REST pollers
on the main thread's loop, so slow websocket reads do not delay the timed
requests (both share the bench process's GIL; its CPU is not the server's).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import httpx
import msgspec
import psutil
import viser
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed

SUBPROTOCOL = f"viser-v{viser.__version__}"
# What viser's browser client sends first: a camera pose. viser registers a client (and the
# session's viewer starts framing) only after the first ViewerCameraMessage.
CAMERA = msgspec.msgpack.encode({
    "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, -3.0, 3.0], "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 720, "image_width": 1280, "look_at": [0.0, 0.0, 0.0],
    "up_direction": [0.0, 0.0, 1.0]})


@dataclass
class SoakConfig:
    minutes: float = 10.0
    sessions: int = 30
    robots: int = 50
    preset: str = "aggregation-strategy-4"
    speed: float = 1.0
    warmup_s: float | None = None  # default: 10% of the run, at most 60 s
    poll_every_s: float = 1.0  # GET state and GET metrics of each session
    patch_every_s: float = 5.0  # PATCH params of each session
    patch_param: str = "p_leave"
    patch_values: tuple[float, float] = (1.0, 0.95)
    viewers: int | None = None  # viewer clients, on the first sessions (default: one per session)
    frame_rate: float | None = None  # the server's SWARMLAB_FRAME_RATE (default: its own, 30)
    max_growth: float = 10.0  # percent of RSS after the warm-up

    @property
    def run_s(self) -> float:
        return self.minutes * 60.0

    @property
    def warmup(self) -> float:
        return self.warmup_s if self.warmup_s is not None else min(60.0, 0.1 * self.run_s)


@dataclass
class ViewerStats:
    session: str
    messages: int = 0
    bytes: int = 0
    measured_messages: int = 0  # after the warm-up
    measured_bytes: int = 0
    error: str | None = None
    closing: bool = False
    ws: ClientConnection | None = field(default=None, repr=False)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_bytes(pid: int) -> int:
    """Resident memory of a process and all its children."""
    try:
        proc = psutil.Process(pid)
        procs = [proc, *proc.children(recursive=True)]
    except psutil.NoSuchProcess:
        return 0
    total = 0
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            total += p.memory_info().rss
    return total


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process and its children."""
    total = 0.0
    with contextlib.suppress(psutil.NoSuchProcess):
        proc = psutil.Process(pid)
        for p in [proc, *proc.children(recursive=True)]:
            with contextlib.suppress(psutil.NoSuchProcess):
                t = p.cpu_times()
                total += t.user + t.system
    return total


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


# -- the server --------------------------------------------------------------
class Server:
    def __init__(self, cfg: SoakConfig, data_dir: Path) -> None:
        self.api_port, self.viewer_port = free_port(), free_port()
        self.base = f"http://127.0.0.1:{self.api_port}"
        self.log_path = data_dir / "server.log"
        env = {k: v for k, v in os.environ.items() if not k.startswith("SWARMLAB_")}
        env.update(SWARMLAB_HOST="127.0.0.1", SWARMLAB_API_PORT=str(self.api_port),
                   SWARMLAB_VIEWER_PORT=str(self.viewer_port), SWARMLAB_DATA_DIR=str(data_dir / "data"),
                   SWARMLAB_MAX_SESSIONS=str(max(30, cfg.sessions)), PYTHONUNBUFFERED="1")
        if cfg.frame_rate is not None:
            env["SWARMLAB_FRAME_RATE"] = str(cfg.frame_rate)
        exe = Path(sys.executable).with_name("swarmlab")
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "app.cli"]
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen([*cmd, "serve"], env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self.stop_s: float | None = None
        self.exit_code: int | None = None

    def wait_up(self, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"swarmlab serve exited with {self.proc.returncode}: {self.log_tail()}")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{self.base}/api/v1/healthz", timeout=1).status_code == 200:
                    return
            time.sleep(0.2)
        raise RuntimeError(f"swarmlab serve did not answer /healthz within {timeout:.0f} s")

    def rss(self) -> int:
        return rss_bytes(self.proc.pid)

    def cpu(self) -> float:
        return cpu_seconds(self.proc.pid)

    def stop(self, timeout: float = 20.0) -> None:
        """SIGTERM, as a service manager stops it; SIGKILL the group if it hangs."""
        if self.proc.poll() is None:
            t0 = time.monotonic()
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.exit_code = self.proc.wait(timeout=timeout)
                self.stop_s = time.monotonic() - t0
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
                self.exit_code = None
        else:
            self.exit_code = self.proc.returncode
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # anything the server left behind in its group
        self._log.close()

    def log_tail(self, n: int = 2000) -> str:
        with contextlib.suppress(OSError):
            return self.log_path.read_text(errors="replace")[-n:]
        return ""

    def log_errors(self) -> list[str]:
        lines = self.log_tail(10_000_000).splitlines()
        return [ln for ln in lines if "Traceback" in ln or "ERROR" in ln or "Exception" in ln]


# -- viewer clients (their own loop, in a thread) -----------------------------
async def _viewer(url: str, stats: ViewerStats, measuring: threading.Event) -> None:
    try:
        async with connect(url, subprotocols=[SUBPROTOCOL], max_size=None,  # type: ignore[list-item]
                           compression=None, open_timeout=15) as ws:
            stats.ws = ws
            if ws.subprotocol != SUBPROTOCOL:
                stats.error = f"subprotocol {ws.subprotocol!r} accepted, not {SUBPROTOCOL!r}"
                return
            await ws.send(CAMERA)
            async for message in ws:
                n = len(message)
                # viser's frame: 8-byte sizes of the msgpack before and after zstd, then the payload
                if not isinstance(message, bytes) or n < 16 or int.from_bytes(message[8:16], "little") + 16 > n:
                    stats.error = f"not a viser frame ({n} bytes)"
                    return
                stats.messages += 1
                stats.bytes += n
                if measuring.is_set():
                    stats.measured_messages += 1
                    stats.measured_bytes += n
        if not stats.closing:
            stats.error = "websocket closed by the server"
    except ConnectionClosed as e:
        if not stats.closing:
            stats.error = f"websocket dropped: {e}"
    except Exception as e:
        if not stats.closing:
            stats.error = f"{type(e).__name__}: {e}"


class Viewers:
    def __init__(self, urls: dict[str, str]) -> None:
        self.stats = {sid: ViewerStats(sid) for sid in urls}
        self.measuring = threading.Event()
        self.loop = asyncio.new_event_loop()
        self._tasks: list[asyncio.Task[None]] = []
        self._thread = threading.Thread(target=self.loop.run_forever, name="soak-viewers", daemon=True)
        self._thread.start()

        async def start() -> None:
            self._tasks = [asyncio.create_task(_viewer(url, self.stats[sid], self.measuring))
                           for sid, url in urls.items()]
        asyncio.run_coroutine_threadsafe(start(), self.loop).result(10)

    def close(self) -> None:
        async def stop() -> None:
            for s in self.stats.values():
                s.closing = True
            for s in self.stats.values():
                if s.ws is not None:
                    with contextlib.suppress(Exception):
                        await asyncio.wait_for(s.ws.close(), 5)
            for t in self._tasks:
                t.cancel()
            await asyncio.gather(*self._tasks, return_exceptions=True)
        with contextlib.suppress(Exception):
            asyncio.run_coroutine_threadsafe(stop(), self.loop).result(20)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(10)


# -- REST load (the main loop) --------------------------------------------------
@dataclass
class Rest:
    errors: Counter[str] = field(default_factory=Counter)
    examples: list[str] = field(default_factory=list)
    get_ms: list[float] = field(default_factory=list)
    metrics_ms: list[float] = field(default_factory=list)
    patch_ms: list[float] = field(default_factory=list)
    requests: int = 0
    # per session: (wall, step, sim_time) at the first and last measured GET
    first: dict[str, tuple[float, int, float]] = field(default_factory=dict)
    last: dict[str, tuple[float, int, float]] = field(default_factory=dict)

    def error(self, kind: str, detail: str) -> None:
        self.errors[kind] += 1
        if len(self.examples) < 20:
            self.examples.append(f"{kind}: {detail}")


async def _timed(rest: Rest, client: httpx.AsyncClient, method: str, url: str, headers: dict[str, str],
                 body: Any = None) -> httpx.Response | None:
    t0 = time.perf_counter()
    try:
        r = await client.request(method, url, headers=headers, json=body)
    except Exception as e:
        rest.error(f"{method} exception", f"{url}: {type(e).__name__}: {e}")
        return None
    finally:
        rest.requests += 1
    ms = (time.perf_counter() - t0) * 1000
    if not 200 <= r.status_code < 300:
        rest.error(f"{method} {r.status_code}", f"{url}: {r.text[:200]}")
        return None
    r.elapsed_ms = ms  # type: ignore[attr-defined]
    return r


async def _poll(cfg: SoakConfig, rest: Rest, client: httpx.AsyncClient, sid: str, headers: dict[str, str],
                offset: float, t_start: float, t_measure: float, t_end: float) -> None:
    url = f"/api/v1/sessions/{sid}"
    next_poll = t_start + offset
    next_patch = t_start + offset + cfg.patch_every_s / 2
    k = 0
    while True:
        now = time.monotonic()
        if now >= t_end:
            return
        await asyncio.sleep(max(0.0, min(next_poll, next_patch) - now))
        now = time.monotonic()
        if now >= t_end:
            return
        measuring = now >= t_measure
        if now >= next_patch:
            next_patch = max(next_patch + cfg.patch_every_s, now)
            body = {cfg.patch_param: cfg.patch_values[k % 2]}
            k += 1
            r = await _timed(rest, client, "PATCH", f"{url}/params", headers, body)
            if r is not None and measuring:
                rest.patch_ms.append(r.elapsed_ms)  # type: ignore[attr-defined]
        if now >= next_poll:
            next_poll = max(next_poll + cfg.poll_every_s, now)
            r = await _timed(rest, client, "GET", url, headers)
            if r is not None:
                info = r.json()
                if info.get("status") != "running":
                    rest.error("session not running", f"{sid}: {info.get('status')} {info.get('error')}")
                if measuring:
                    rest.get_ms.append(r.elapsed_ms)  # type: ignore[attr-defined]
                    mark = (time.monotonic(), int(info["step"]), float(info["sim_time"]))
                    rest.first.setdefault(sid, mark)
                    rest.last[sid] = mark
            r = await _timed(rest, client, "GET", f"{url}/metrics", headers)
            if r is not None and measuring:
                rest.metrics_ms.append(r.elapsed_ms)  # type: ignore[attr-defined]


def _create_sessions(cfg: SoakConfig, base: str) -> dict[str, dict[str, str]]:
    """Session id -> headers for its requests (the control token once the API hands one out)."""
    out: dict[str, dict[str, str]] = {}
    with httpx.Client(base_url=base, timeout=30) as c:
        for _ in range(cfg.sessions):
            r = c.post("/api/v1/sessions", json={"preset": cfg.preset, "robots": cfg.robots, "speed": cfg.speed})
            if r.status_code != 201:
                raise RuntimeError(f"POST /sessions answered {r.status_code}: {r.text[:300]}")
            body = r.json()
            token = body.get("token")
            out[body["id"]] = {"Authorization": f"Bearer {token}"} if token else {}
    return out


def _ms(v: float | None) -> float | None:
    return None if v is None else round(v, 2)


def run_soak(cfg: SoakConfig, log: Any = print) -> dict[str, Any]:
    """Run the soak; returns every figure (``errors`` is the total the exit code follows)."""
    with tempfile.TemporaryDirectory(prefix="swarmlab-soak-") as tmp:
        server = Server(cfg, Path(tmp))
        viewers: Viewers | None = None
        rest = Rest()
        rss_series: list[tuple[float, int]] = []
        rss_start = rss_end = 0
        cpu_start = cpu_end = 0.0
        t0 = time.monotonic()
        try:
            server.wait_up()
            sessions = _create_sessions(cfg, server.base)
            log(f"server up, {len(sessions)} sessions of {cfg.robots} robots ({cfg.preset}, speed {cfg.speed:g}) "
                f"in {time.monotonic() - t0:.1f} s; running {cfg.run_s:.0f} s, warm-up {cfg.warmup:.0f} s")
            ws_base = f"ws://127.0.0.1:{server.api_port}/viewer"
            watched = list(sessions)[:cfg.sessions if cfg.viewers is None else cfg.viewers]
            viewers = Viewers({sid: f"{ws_base}/{sid}" for sid in watched})

            t_start = time.monotonic()
            t_measure, t_end = t_start + cfg.warmup, t_start + cfg.run_s

            async def main() -> None:
                limits = httpx.Limits(max_connections=64, max_keepalive_connections=64)
                async with httpx.AsyncClient(base_url=server.base, timeout=30, limits=limits) as client:
                    n = len(sessions)
                    polls = [_poll(cfg, rest, client, sid, h, i * cfg.poll_every_s / n, t_start, t_measure, t_end)
                             for i, (sid, h) in enumerate(sessions.items())]

                    async def sample_rss() -> None:
                        nonlocal rss_start, cpu_start
                        await asyncio.sleep(max(0.0, t_measure - time.monotonic()))
                        assert viewers is not None
                        viewers.measuring.set()
                        rss_start, cpu_start = server.rss(), server.cpu()
                        rss_series.append((round(time.monotonic() - t_start, 1), rss_start))
                        log(f"warm-up done: RSS {rss_start / 2**20:.1f} MiB")
                        while time.monotonic() < t_end - 5:
                            await asyncio.sleep(min(10.0, t_end - 5 - time.monotonic()))
                            rss_series.append((round(time.monotonic() - t_start, 1), server.rss()))
                    await asyncio.gather(*polls, sample_rss())

            asyncio.run(main())
            rss_end, cpu_end = server.rss(), server.cpu()
            rss_series.append((round(time.monotonic() - t_start, 1), rss_end))
            measured_s = time.monotonic() - t_measure
        finally:
            if viewers is not None:
                viewers.close()
            server.stop()
        log_errors = server.log_errors()
        load = os.getloadavg()

    # -- figures ------------------------------------------------------------
    errors = Counter(rest.errors)
    examples = list(rest.examples)
    vstats = list(viewers.stats.values()) if viewers is not None else []
    for v in vstats:
        if v.error:
            errors["websocket"] += 1
            examples.append(f"viewer {v.session}: {v.error}")
        elif v.measured_messages == 0:
            errors["viewer got no frames"] += 1
            examples.append(f"viewer {v.session}: no frames after the warm-up ({v.messages} before)")
    if log_errors:
        errors["server log"] += len(log_errors)
        examples.extend(f"server log: {ln[:200]}" for ln in log_errors[:5])
    if server.exit_code != 0:
        errors["server stop"] += 1
        examples.append(f"SIGTERM: exit code {server.exit_code} (None: did not stop within 20 s)")

    sps, factor, asked = [], [], []
    for sid, (w0, s0, t0_) in rest.first.items():
        w1, s1, t1 = rest.last[sid]
        if w1 - w0 > 0 and s1 > s0:
            sps.append((s1 - s0) / (w1 - w0))
            factor.append((t1 - t0_) / (w1 - w0))
            asked.append(cfg.speed * (s1 - s0) / (t1 - t0_))  # speed x steps per simulated second
    frames = [v.measured_messages / measured_s for v in vstats]
    kbps = [v.measured_bytes / measured_s / 1000 for v in vstats]
    growth = 100.0 * (rss_end - rss_start) / rss_start if rss_start else None
    return {
        "config": {**asdict(cfg), "warmup_s": cfg.warmup},
        "errors": sum(errors.values()),
        "error_kinds": dict(errors),
        "error_examples": examples[:20],
        "requests": rest.requests,
        "measured_s": round(measured_s, 1),
        "latency_ms": {
            "get_session": {"p50": _ms(percentile(rest.get_ms, 50)), "p99": _ms(percentile(rest.get_ms, 99)),
                            "n": len(rest.get_ms)},
            "get_metrics": {"p50": _ms(percentile(rest.metrics_ms, 50)),
                            "p99": _ms(percentile(rest.metrics_ms, 99)), "n": len(rest.metrics_ms)},
            "patch_params": {"p50": _ms(percentile(rest.patch_ms, 50)), "p99": _ms(percentile(rest.patch_ms, 99)),
                             "n": len(rest.patch_ms)},
        },
        "steps_per_s": {"asked": round(statistics.median(asked), 2) if asked else None,
                        "min": round(min(sps), 2) if sps else None,
                        "median": round(statistics.median(sps), 2) if sps else None,
                        "sessions": len(sps),
                        "real_time_factor_min": round(min(factor), 3) if factor else None,
                        "real_time_factor_median": round(statistics.median(factor), 3) if factor else None},
        "viewers": {"clients": len(vstats), "with_frames": sum(v.measured_messages > 0 for v in vstats),
                    "messages_per_s_min": round(min(frames), 2) if frames else None,
                    "messages_per_s_median": round(statistics.median(frames), 2) if frames else None,
                    "kB_per_s_min": round(min(kbps), 1) if kbps else None,
                    "kB_per_s_median": round(statistics.median(kbps), 1) if kbps else None,
                    "per_client": {v.session: {"messages": v.messages, "bytes": v.bytes,
                                               "measured_messages": v.measured_messages,
                                               "measured_bytes": v.measured_bytes, "error": v.error}
                                   for v in vstats}},
        "rss_mib": {"start": round(rss_start / 2**20, 1), "end": round(rss_end / 2**20, 1),
                    "growth_pct": None if growth is None else round(growth, 2),
                    "series": [(t, round(b / 2**20, 1)) for t, b in rss_series]},
        "sigterm": {"exit_code": server.exit_code,
                    "stop_s": None if server.stop_s is None else round(server.stop_s, 2)},
        "server_cores": round((cpu_end - cpu_start) / measured_s, 2) if measured_s > 0 else None,
        "load_average": [round(x, 2) for x in load],
        "cpu_count": os.cpu_count(),
    }


def table(fig: dict[str, Any]) -> str:
    lat, sps, v, rss = fig["latency_ms"], fig["steps_per_s"], fig["viewers"], fig["rss_mib"]
    c = fig["config"]
    rows = [
        ("run", f"{c['minutes']:g} min, warm-up {c['warmup_s']:.0f} s, measured {fig['measured_s']} s"),
        ("load", f"{c['sessions']} sessions x {c['robots']} robots ({c['preset']}, speed {c['speed']:g}), "
                 f"{v['clients']} viewers, {fig['requests']} requests"),
        ("errors", f"{fig['errors']} {fig['error_kinds'] or ''}"),
        ("GET /sessions/{id}", f"p50 {lat['get_session']['p50']} ms, p99 {lat['get_session']['p99']} ms "
                               f"(n={lat['get_session']['n']})"),
        ("GET .../metrics", f"p50 {lat['get_metrics']['p50']} ms, p99 {lat['get_metrics']['p99']} ms"),
        ("PATCH .../params", f"p50 {lat['patch_params']['p50']} ms, p99 {lat['patch_params']['p99']} ms "
                             f"(n={lat['patch_params']['n']})"),
        ("steps/s per session", f"min {sps['min']}, median {sps['median']} (asked {sps['asked']}; "
                                f"real-time factor min {sps['real_time_factor_min']})"),
        ("viewer ws messages/s", f"min {v['messages_per_s_min']}, median {v['messages_per_s_median']} "
                            f"({v['with_frames']}/{v['clients']} clients got frames)"),
        ("viewer kB/s", f"min {v['kB_per_s_min']}, median {v['kB_per_s_median']}"),
        ("server RSS", f"{rss['start']} MiB after warm-up -> {rss['end']} MiB at the end "
                       f"({rss['growth_pct']}%, limit {c['max_growth']:g}%)"),
        ("SIGTERM", f"exit code {fig['sigterm']['exit_code']} in {fig['sigterm']['stop_s']} s"),
        ("server CPU", f"{fig['server_cores']} cores while measured"),
        ("load average", f"{fig['load_average']} on {fig['cpu_count']} cores"),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {val}" for k, val in rows]
    lines.extend(f"  ! {e}" for e in fig["error_examples"])
    return "\n".join(lines)


def failed(fig: dict[str, Any], max_growth: float) -> bool:
    growth = fig["rss_mib"]["growth_pct"]
    return fig["errors"] > 0 or growth is None or growth > max_growth


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    d = SoakConfig()
    ap.add_argument("--minutes", type=float, default=d.minutes)
    ap.add_argument("--sessions", type=int, default=d.sessions)
    ap.add_argument("--robots", type=int, default=d.robots)
    ap.add_argument("--preset", default=d.preset)
    ap.add_argument("--speed", type=float, default=d.speed, help="x real time, every session")
    ap.add_argument("--warmup", type=float, default=None, help="seconds not measured (default 10%%, at most 60)")
    ap.add_argument("--poll-every", type=float, default=d.poll_every_s, help="s between GETs of each session")
    ap.add_argument("--patch-every", type=float, default=d.patch_every_s, help="s between PATCHes of each session")
    ap.add_argument("--patch-param", default=d.patch_param, help="the Params field the PATCHes toggle")
    ap.add_argument("--patch-values", type=float, nargs=2, default=d.patch_values)
    ap.add_argument("--viewers", type=int, default=None, help="viewer clients (default: one per session)")
    ap.add_argument("--frame-rate", type=float, default=None, help="the server's viewer frame rate")
    ap.add_argument("--max-growth", type=float, default=d.max_growth, help="RSS growth allowed, percent")
    ap.add_argument("--json", help="write every figure to this file")
    a = ap.parse_args(argv)
    cfg = SoakConfig(minutes=a.minutes, sessions=a.sessions, robots=a.robots, preset=a.preset, speed=a.speed,
                     warmup_s=a.warmup, poll_every_s=a.poll_every, patch_every_s=a.patch_every,
                     patch_param=a.patch_param, patch_values=tuple(a.patch_values), viewers=a.viewers,
                     frame_rate=a.frame_rate, max_growth=a.max_growth)
    fig = run_soak(cfg)
    print(table(fig))
    if a.json:
        Path(a.json).write_text(json.dumps(fig, indent=2) + "\n")
    return 1 if failed(fig, cfg.max_growth) else 0


if __name__ == "__main__":
    sys.exit(main())
