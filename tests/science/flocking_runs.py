"""The runs the flocking study checks (003, Ch. 5), as picklable functions so
that the science tests run them on a process pool, all at once."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.batch import Job, run_job
from app.behaviours.flocking import communication_groups
from app.presets import build_simulation, load_preset


def series_run(preset: str, seed: int, steps: int | None = None, overrides: dict[str, Any] | None = None) -> dict:
    return run_job(Job(preset, seed, steps, overrides or {}))


def splinter_run(seed: int, after_s: float = 40.0, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """flocking-splinter: groups before the barrier goes (and links across
    it: there must be none), then the steps until one group, at most ``after_s``."""
    preset = load_preset("flocking-splinter")
    sim = build_simulation(preset, seed=seed, overrides=overrides)
    removal = sim._schedule[0].step
    left = sim.swarm.pos[:, 0] < 0.0  # the barrier is x = 0; robots cannot cross it while it stands
    crossing = 0
    groups_before = []
    while sim.step_count < removal:
        sim.step()
        i, j = sim.mem.links[:2]
        crossing += int(np.count_nonzero(left[i] != left[j]))
        if sim.step_count % 25 == 0:
            groups_before.append(int(communication_groups(sim.swarm.n, sim.mem.links, sim.swarm.alive).max() + 1))
    side_ok = bool(np.all((sim.swarm.pos[:, 0] < 0.0) == left))
    merge = all_heard = -1
    for k in range(round(after_s / sim.dt)):
        sim.step()
        if merge < 0 and communication_groups(sim.swarm.n, sim.mem.links, sim.swarm.alive).max() == 0:
            merge = k + 1
        if all_heard < 0 and np.all(sim.mem.heard == sim.swarm.n - 1):
            all_heard = k + 1
        if merge >= 0 and all_heard >= 0:
            break
    return {"seed": seed, "groups_before": groups_before, "crossing_links": crossing, "sides_kept": side_ok,
            "merge_steps": merge, "all_heard_steps": all_heard, "dt": sim.dt}


def failure_run(seed: int, window_s: float = 20.0, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """flocking-failure: messages from or to the dead after the kill (none
    allowed), and over the last ``window_s`` the share of samples in which
    every live robot hears exactly the other live robots of its group."""
    preset = load_preset("flocking-failure")
    sim = build_simulation(preset, seed=seed, overrides=overrides)
    kill = sim._schedule[0].step
    steps = preset.steps
    window = round(window_s / sim.dt)
    dead_heard = 0
    settled = []
    heard_live = []
    while sim.step_count < steps:
        sim.step()
        if sim.step_count <= kill:
            continue
        alive = sim.swarm.alive
        i, j = sim.mem.links[:2]
        dead_heard += int(np.count_nonzero(~alive[i] | ~alive[j]))
        if sim.step_count > steps - window:
            labels = communication_groups(sim.swarm.n, sim.mem.links, alive)
            size = np.bincount(labels[alive])
            settled.append(bool(np.all(sim.mem.heard[alive] == size[labels[alive]] - 1)))
            heard_live.append(sim.mem.heard[alive].tolist())
    labels = communication_groups(sim.swarm.n, sim.mem.links, sim.swarm.alive)
    return {"seed": seed, "dead_heard": dead_heard, "settled_fraction": float(np.mean(settled)),
            "final_heard": heard_live[-1], "final_groups": int(labels.max() + 1),
            "alive": int(sim.swarm.n_alive), "dead_rows_heard_after_kill": dead_heard}
