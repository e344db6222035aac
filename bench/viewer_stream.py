"""What streaming a session to browsers costs the server.

For 100, 1000 and 10000 robots (random walk at 15% coverage) and 1 and 10
headless websocket clients (a separate process, so their CPU is not counted),
a viewer sends frames at the rate its stream plan allows (30 Hz up to the
per-browser byte budget). Printed per configuration: the plan (mode, rate),
server CPU per frame (process CPU time while framing, the simulation step
excluded), the share of one core at that rate, bytes per frame and per second
received by each client, and the simulation's own step cost beside it.

Target (issue 3): 1000 robots to 30 viewers at 30 Hz within 25% of one core.

    .venv/bin/python bench/viewer_stream.py [--seconds 4] [--clients 1,10,30] [--robots 100,1000,10000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
import time

from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.stream import plan
from app.ui.viewer import SessionViewer

CLIENT = textwrap.dedent("""
    import asyncio, json, sys, time
    import websockets
    port, k, seconds, warmup = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    async def one(stats):
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["viser-v1.1.1"], max_size=None) as ws:
            start = time.monotonic()
            while True:
                left = start + warmup + seconds - time.monotonic()
                if left <= 0:
                    return
                try:
                    msg = await asyncio.wait_for(ws.recv(), timeout=left)
                except asyncio.TimeoutError:
                    return
                if time.monotonic() - start >= warmup:
                    stats[0] += len(msg)
                    stats[1] += 1
    async def main():
        stats = [[0, 0] for _ in range(k)]
        await asyncio.gather(*(one(s) for s in stats))
        print(json.dumps(stats))
    asyncio.run(main())
""")


def measure(robots: int, clients: int, seconds: float, settings: Settings) -> dict[str, float]:
    manager = SessionManager(settings)
    session = manager.create("random-walk", robots=robots, running=False, speed="max")
    viewer = SessionViewer(session, manager, settings, stream=False)
    stream = plan(robots, settings.frame_rate, settings.stream_budget)
    warmup = 1.5
    proc = subprocess.Popen([sys.executable, "-c", CLIENT, str(viewer.port), str(clients), str(seconds),
                             str(warmup)], stdout=subprocess.PIPE, text=True)
    # headless clients never send viser's hello, so get_clients() stays empty: give them time to connect
    time.sleep(1.0)
    period = 1.0 / stream.rate
    frames = 0
    frame_cpu = step_wall = 0.0
    end = time.monotonic() + warmup + seconds
    measuring_from = time.monotonic() + warmup
    while time.monotonic() < end:
        t0 = time.perf_counter()
        session.step(1)  # the robots move between frames, as in a live run
        t1 = time.perf_counter()
        c0 = time.process_time()
        viewer.frame()
        # the websocket thread serialises and sends after frame() returns: count its CPU until the next frame
        sleep = max(0.0, period - (time.perf_counter() - t0))
        time.sleep(sleep)
        c1 = time.process_time()
        if time.monotonic() >= measuring_from:
            frames += 1
            frame_cpu += c1 - c0
            step_wall += t1 - t0
    out = json.loads(proc.communicate(timeout=30)[0])
    viewer.close()
    manager.close()
    received = sum(b for b, _ in out) / max(1, len(out))
    return {
        "robots": robots, "clients": clients, "mode": stream.mode, "rate_hz": stream.rate, "frames": frames,
        "cpu_ms_per_frame": 1000 * frame_cpu / max(1, frames),
        "core_share": frame_cpu / max(1e-9, frames * period),
        "bytes_per_frame": received / max(1, frames),
        "bytes_per_s_per_client": received / seconds,
        "sim_step_ms": 1000 * step_wall / max(1, frames),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--clients", default="1,10,30")
    ap.add_argument("--robots", default="100,1000,10000")
    args = ap.parse_args()
    settings = Settings(max_robots_per_session=20000, viewer=True)
    print(f"frame rate {settings.frame_rate} Hz, budget {settings.stream_budget / 1e6:.1f} MB/s per browser")
    print("| robots | clients | mode | rate (Hz) | server CPU / frame (ms) | share of one core | "
          "bytes / frame / client | MB/s / client | sim step (ms) |")
    print("| ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for n in (int(x) for x in args.robots.split(",")):
        for k in (int(x) for x in args.clients.split(",")):
            r = measure(n, k, args.seconds, settings)
            print(f"| {n} | {k} | {r['mode']} | {r['rate_hz']:.1f} | {r['cpu_ms_per_frame']:.2f} | "
                  f"{r['core_share']:.1%} | {r['bytes_per_frame']:.0f} | {r['bytes_per_s_per_client'] / 1e6:.2f} | "
                  f"{r['sim_step_ms']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
