"""Robots killed, removed and added mid-run, for one preset of every
behaviour: the run goes on and every per-robot array stays one row a robot."""

from __future__ import annotations

import numpy as np
import pytest

from app.presets import build_simulation, list_presets
from app.sim.commands import AddRobots, KillRobots, RemoveRobots


def _one_preset_per_behaviour() -> list[str]:
    seen: dict[str, str] = {}
    for p in list_presets():
        if p.world.robots >= 3:
            seen.setdefault(p.behaviour, p.id)
    return sorted(seen.values())


@pytest.mark.parametrize("preset_id", _one_preset_per_behaviour())
def test_kill_remove_and_add_mid_run_keep_rows_consistent(preset_id):
    from app.presets import load_preset

    sim = build_simulation(load_preset(preset_id))
    sim.run(120)
    ids = sim.swarm.ids.tolist()
    sim.apply_now(RemoveRobots([ids[0], ids[2]]))
    sim.apply_now(KillRobots([ids[1]]))
    sim.apply_now(AddRobots(count=2))
    sim.run(120)
    sim.apply_now(RemoveRobots([ids[1]]))
    sim.run(60)
    n = sim.swarm.n
    assert n == len(ids) - 3 + 2 and ids[0] not in sim.swarm.ids and ids[1] not in sim.swarm.ids
    assert sim.physics.robot_state()[0].shape == (n, 2)
    for name, value in vars(sim.mem).items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] in (n + 1, n + 3, len(ids)):
            pytest.fail(f"{preset_id}: memory field {name} has {value.shape[0]} rows for {n} robots")
    assert all(np.isfinite(v) for v in sim.metrics().values())
