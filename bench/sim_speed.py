"""Simulation speed: steps per second, real-time factor and where the time
goes, for 20 to 10000 robots covering 15% of the arena, against a raw-pymunk
floor measured in the same run.

The floor is the same bodies and joints (a PhysicsWorld built from the
warmed-up swarm's poses) stepped with batch I/O, with no sensing and no
behaviour; the two are timed in alternating rounds and the medians compared,
so a change in machine load falls on both. Physics slows as a swarm ages and robots jam, so every figure is
taken at steady state, after the same warm-up of simulated time.

    .venv/bin/python bench/sim_speed.py [--sizes 20,100,1000,10000] [--warmup-s 60]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from app.presets import build_simulation, load_preset
from app.sim.physics import PhysicsWorld


def timed_steps(step, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return (time.perf_counter() - t0) / steps


def floor_world(sim) -> tuple[PhysicsWorld, np.ndarray, np.ndarray]:
    """The raw-pymunk floor for this swarm: the same bodies and joints, built
    from the warmed-up poses, driven at full speed with fixed random turns."""
    world = PhysicsWorld(sim.world, sim.half_size, sim.model, sim.dt, sim.substeps)
    world.add_robots(sim.swarm.pos, sim.swarm.heading)
    world.robot_state()
    rng = np.random.default_rng(0)
    forward = np.full(sim.swarm.n, sim.model.max_speed)
    turn = rng.uniform(-0.5, 0.5, sim.swarm.n) * sim.model.max_turn_rate
    return world, forward, turn


def side_by_side(sim, min_time: float, rounds: int = 3) -> tuple[float, float]:
    """Seconds per step of the full simulation and of its floor, timed in
    alternating rounds (so a change in machine load hits both), medians."""
    world, forward, turn = floor_world(sim)

    def floor_step() -> None:
        world.step(forward, turn)
        world.robot_state()

    probe = timed_steps(sim.step, 3)
    steps = max(10, int(min_time / rounds / probe))
    sim.timings.__init__()
    full, floor = [], []
    for _ in range(rounds):
        full.append(timed_steps(sim.step, steps))
        floor.append(timed_steps(floor_step, steps))
    return statistics.median(full), statistics.median(floor)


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
            per_step, floor_step = side_by_side(sim, args.min_time)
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
