"""Command line: ``swarmlab presets``, ``swarmlab run``, ``swarmlab sweep`` and ``swarmlab serve``.

Errors in what the user typed (unknown preset, unknown parameter, bad value)
print one line naming it and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from app.presets import MAX_STEPS, PresetError, build_simulation, format_validation_error, list_presets, load_preset
from app.sim.atomic import write_text_atomic

EXIT_USAGE = 2


class CliError(Exception):
    pass


def _parse_value(text: str) -> Any:
    """``--set`` values: JSON where it parses (numbers, true/false, lists), else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _parse_sets(items: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise CliError(f"--set expects name=value, got {item!r}")
        out[name.strip()] = _parse_value(value.strip())
    return out


def _custom_dir() -> Path:
    """Custom presets posted to a server with this data dir (SWARMLAB_DATA_DIR) run here too."""
    from app.live.custom_presets import custom_dir
    from app.settings import Settings

    return custom_dir(Settings())


def cmd_presets(args: argparse.Namespace) -> int:
    presets = list_presets(_custom_dir())
    if args.json:
        print(json.dumps([
            {"id": p.id, "version": p.version, "behaviour": p.behaviour,
             "description": p.description, "reference": p.reference}
            for p in presets
        ], indent=2))
    else:
        width = max(len(p.id) for p in presets)
        for p in presets:
            print(f"{p.id:<{width}}  {p.description}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    preset = load_preset(args.preset, _custom_dir())
    steps = preset.steps if args.steps is None else args.steps
    if not 1 <= steps <= MAX_STEPS:
        raise CliError(f"--steps must be between 1 and {MAX_STEPS}")
    if args.seed is not None and not 0 <= args.seed < 2**63:
        raise CliError("--seed must be between 0 and 2**63 - 1")
    sim = build_simulation(preset, seed=args.seed, robots=args.robots, overrides=_parse_sets(args.set))
    t0 = time.perf_counter()
    if args.json or args.quiet:
        final = sim.run(steps)
    else:
        from tqdm import tqdm

        with tqdm(total=steps, unit="step", file=sys.stderr, mininterval=0.5) as bar:
            final = sim.run(steps, progress=bar)
    wall = time.perf_counter() - t0
    if args.out:
        sim.recorder.write(args.out, sim.metadata())
    sps = steps / wall if wall > 0 else math.inf
    if args.json:
        print(json.dumps({
            "preset": preset.id, "seed": sim.seed, "steps": steps, "robots": sim.swarm.n,
            "metrics": final, "wall_time_s": wall, "steps_per_second": sps,
            "real_time_factor": sps * sim.dt, "out": args.out,
        }))
    else:
        print(f"{preset.id}  seed {sim.seed}  {steps} steps  {sim.swarm.n} robots  "
              f"{wall:.1f} s wall  {sps:.0f} steps/s  {sps * sim.dt:.0f}x real time")
        width = max(len(k) for k in final)
        for k, v in final.items():
            print(f"  {k:<{width}}  {v:.6g}")
        if args.out:
            print(f"metrics written to {args.out} (and {Path(args.out).with_suffix('.meta.json')})")
    return 0


def _parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    grid: dict[str, list[Any]] = {}
    for item in items:
        name, eq, values = item.partition("=")
        if not eq or not name.strip() or not values.strip():
            raise CliError(f"--grid expects name=v1,v2,..., got {item!r}")
        grid[name.strip()] = [_parse_value(v.strip()) for v in values.split(",")]
    return grid


def cmd_sweep(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from app.live.errors import LabError
    from app.settings import Settings
    from app.sweeps.backends import make_backend
    from app.sweeps.inline import run_inline
    from app.sweeps.results import runs_csv, series_csv, summary_csv
    from app.sweeps.spec import SweepRequest, ready_sweeps, resolve

    settings = Settings()
    is_ready = args.name in ready_sweeps()
    seeds: int | list[int] | None = None
    if args.seeds is not None:
        seeds = [int(s) for s in args.seeds.split(",")] if "," in args.seeds else int(args.seeds)
    try:
        request = SweepRequest(sweep=args.name if is_ready else None, preset=None if is_ready else args.name,
                               grid=_parse_grid(args.grid) or None, seeds=seeds, steps=args.steps,
                               metrics_every=args.metrics_every)
        spec = resolve(request, settings)
    except ValidationError as e:
        raise CliError(format_validation_error(e)) from None
    except LabError as e:
        raise CliError(e.message) from None
    backend_name = args.backend or ("dask" if args.scheduler else settings.backend)
    try:
        backend = make_backend(backend_name, workers=args.workers or settings.sweep_workers,
                               scheduler=args.scheduler or settings.dask_scheduler, retries=settings.sweep_retries)
    except ValueError as e:
        raise CliError(str(e)) from None
    grid_desc = " x ".join(f"{k}[{len(v)}]" for k, v in spec.grid.items()) or "no grid"
    print(f"sweep {spec.sweep or spec.preset}: {grid_desc} x {len(spec.seeds)} seeds = {spec.total} runs of "
          f"{spec.steps} steps on {backend_name}", file=sys.stderr)
    t0 = time.perf_counter()
    if args.quiet:
        runs = run_inline(spec, backend)
    else:
        from tqdm import tqdm

        with tqdm(total=spec.total, unit="run", file=sys.stderr, mininterval=0.5) as bar:
            runs = run_inline(spec, backend, bar)
    wall = time.perf_counter() - t0
    grid = list(spec.grid)
    # whole files or none: an interrupted sweep never leaves a truncated CSV (app/sim/atomic.py)
    write_text_atomic(args.out, runs_csv(grid, runs))
    if args.series_out:
        write_text_atomic(args.series_out, series_csv(grid, runs))
    if args.summary_out:
        write_text_atomic(args.summary_out, summary_csv(grid, runs))
    if args.plot:
        from app.sweeps.plot import PlotError, choose, plot

        try:
            png = plot(spec.grid, runs, *choose(spec, runs, args.metric, args.param, args.group),
                       title=spec.sweep or spec.preset, kind=args.plot_kind)
        except PlotError as e:
            raise CliError(f"--plot: {e}") from None
        Path(args.plot).write_bytes(png)
    done = sum(r["state"] == "done" for r in runs)
    failed = [r for r in runs if r["state"] == "failed"]
    print(f"{done} runs done, {len(failed)} failed, {wall:.1f} s wall; results in {args.out}")
    for r in failed[:5]:
        print(f"  run {r['index']} {r['values']} seed {r['seed']} failed: {r['error']}", file=sys.stderr)
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmlab", description="Swarm Lab: swarm robotics experiments")
    sub = p.add_subparsers(dest="command", required=True)
    pr = sub.add_parser("presets", help="list the preset experiments")
    pr.add_argument("--json", action="store_true", help="id, version, behaviour, description, reference")
    pr.set_defaults(func=cmd_presets)
    rn = sub.add_parser("run", help="run a preset headless and print its final metrics")
    rn.add_argument("preset")
    rn.add_argument("--seed", type=int, help="random seed (default: the preset's)")
    rn.add_argument("--steps", type=int, help="steps to run (default: the preset's)")
    rn.add_argument("--robots", type=int, help="robot count (default: the preset's)")
    rn.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a behaviour parameter")
    rn.add_argument("--out", help="write the metric time series as CSV (and a .meta.json beside it)")
    rn.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    rn.add_argument("--quiet", action="store_true", help="no progress bar")
    rn.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="run a preset over a grid of parameters and seeds, write one CSV row per run")
    sw.add_argument("name", metavar="PRESET", help="a preset, or a ready sweep in sweeps/ (aggregation-systematic)")
    sw.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                    help="values of a Params field or a world field (robots, arena_size, arena_width, arena_height)")
    sw.add_argument("--seeds", help="a count N (seeds 0..N-1) or a list a,b,c (default: the preset's seed)")
    sw.add_argument("--steps", type=int, help="steps of every run (default: the preset's)")
    sw.add_argument("--metrics-every", type=int, help="metric sampling interval in steps (default: the preset's)")
    sw.add_argument("--workers", type=int, help="local pool processes (default: one per core)")
    sw.add_argument("--backend", choices=["local", "dask"], help="default: dask if a scheduler is given, else local")
    sw.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (dask backend)")
    sw.add_argument("--out", default="sweep-results.csv", help="one row per run (default sweep-results.csv)")
    sw.add_argument("--series-out", help="also write the long-format metric time series here")
    sw.add_argument("--summary-out", help="also write median and quartiles per grid point here")
    sw.add_argument("--plot", help="also write a box plot PNG here")
    sw.add_argument("--metric", help="the plot's metric")
    sw.add_argument("--param", help="the plot's x-axis grid parameter")
    sw.add_argument("--group", help="the plot's panel (box) or line (median) grid parameter")
    sw.add_argument("--plot-kind", choices=["box", "median"], default="box",
                    help="box: quartiles, whiskers min/max; median: one line per --group value")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)
    sv = sub.add_parser("serve", help="start the REST API and the browser viewer")
    sv.add_argument("--host", help="address to listen on (default 127.0.0.1; 0.0.0.0 for a classroom network)")
    sv.add_argument("--api-port", type=int, help="port of the API and the viewer pages (default 8000)")
    sv.add_argument("--viewer-port", type=int, help="port of the viewer pages alone (default 8080)")
    sv.add_argument("--preset", help="start one session of this preset at once")
    sv.add_argument("--speed", help='speed factor of that session (x real time, or "max")')
    sv.add_argument("--no-viewer", action="store_true", help="API only")
    sv.set_defaults(func=cmd_serve)
    return p


def cmd_serve(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from app.live.errors import LabError
    from app.serve import PortInUse, serve
    from app.settings import Settings

    given = {"host": args.host, "api_port": args.api_port, "viewer_port": args.viewer_port}
    try:
        settings = Settings(**{k: v for k, v in given.items() if v is not None},
                            **({"viewer": False} if args.no_viewer else {}))
    except ValidationError as e:
        raise CliError(str(e.errors()[0]["loc"][0]) + ": " + e.errors()[0]["msg"]) from None
    speed: float | str | None = None
    if args.speed is not None:
        speed = "max" if args.speed == "max" else _parse_value(args.speed)
    preset = args.preset or settings.default_preset
    try:
        return serve(settings, preset, speed)
    except LabError as e:
        raise CliError(e.message) from None
    except PortInUse as e:
        raise CliError(str(e)) from None



def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (PresetError, CliError) as e:
        print(f"swarmlab: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ValueError as e:  # e.g. a crowded arena that cannot hold the robots
        print(f"swarmlab: error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
