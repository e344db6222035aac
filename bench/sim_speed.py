"""Simulation speed: steps per second, real-time factor and where the time
goes, for 20 to 10000 robots covering 15% of the arena, against a raw-pymunk
floor measured in the same run.

The floor is the same bodies and joints (a PhysicsWorld built from the
warmed-up swarm's poses) stepped with batch I/O, with no sensing and no
behaviour. Physics slows as a swarm ages and robots jam, so every figure is
taken at steady state, after the same warm-up of simulated time.

    .venv/bin/python bench/sim_speed.py [--sizes 20,100,1000,10000] [--warmup-s 60]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from app.presets import build_simulation, load_preset
from app.sim.physics import PhysicsWorld


def measure(sim, min_time: float, min_steps: int) -> tuple[int, float]:
    sim.timings.__init__()
    steps, t0 = 0, time.perf_counter()
    while steps < min_steps or time.perf_counter() - t0 < min_time:
        sim.step()
        steps += 1
    return steps, time.perf_counter() - t0


def floor(sim, steps: int) -> float:
    """Seconds per step of the raw-pymunk floor for this swarm."""
    world = PhysicsWorld(sim.world, sim.half_size, sim.model, sim.dt, sim.substeps)
    world.add_robots(sim.swarm.pos, sim.swarm.heading)
    world.robot_state()
    rng = np.random.default_rng(0)
    forward = np.full(sim.swarm.n, sim.model.max_speed)
    turn = rng.uniform(-0.5, 0.5, sim.swarm.n) * sim.model.max_turn_rate
    world.step(forward, turn)
    t0 = time.perf_counter()
    for _ in range(steps):
        world.step(forward, turn)
        world.robot_state()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,100,1000,10000")
    ap.add_argument("--behaviours", default="random_walk,aggregation")
    ap.add_argument("--warmup-s", type=float, default=60.0, help="simulated seconds before timing")
    ap.add_argument("--min-time", type=float, default=3.0, help="wall seconds to time at least")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    base = load_preset("random-walk")
    rows = []
    header = (f"{'behaviour':<12} {'N':>6} {'steps/s':>9} {'x real':>8} {'floor/s':>9} {'ratio':>6}  "
              f"{'physics':>7} {'sensing':>7} {'behav.':>7} {'other':>6}")
    if not args.json:
        print(f"dt {base.dt} s, substeps {base.substeps}, 15% coverage, warm-up {args.warmup_s:.0f} s simulated")
        print(header)
    for behaviour in args.behaviours.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            preset = base.model_copy(update={"behaviour": behaviour, "params": {}})
            sim = build_simulation(preset, robots=n, seed=1)
            for _ in range(round(args.warmup_s / sim.dt)):
                sim.step()
            steps, wall = measure(sim, args.min_time, 20)
            per_step = wall / steps
            floor_step = floor(sim, max(20, min(steps, 2000)))
            split = sim.timings.split()
            row = {"behaviour": behaviour, "robots": n, "steps_per_s": 1 / per_step,
                   "real_time_factor": sim.dt / per_step, "floor_steps_per_s": 1 / floor_step,
                   "ratio_to_floor": per_step / floor_step, **{f"share_{k}": v for k, v in split.items()}}
            rows.append(row)
            if not args.json:
                print(f"{behaviour:<12} {n:>6} {row['steps_per_s']:>9.0f} {row['real_time_factor']:>8.1f} "
                      f"{row['floor_steps_per_s']:>9.0f} {row['ratio_to_floor']:>6.2f}  "
                      f"{split['physics']:>7.0%} {split['sensing']:>7.0%} {split['behaviour']:>7.0%} "
                      f"{split['other']:>6.0%}", flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
