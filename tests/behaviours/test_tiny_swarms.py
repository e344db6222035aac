"""Every behaviour runs with no robot and with one (a session may be created with robots=0 and
filled later): found probing the API after the fuzz, trophallaxis' exchange failed on an empty swarm."""

from __future__ import annotations

import numpy as np
import pytest

from app.behaviours import registry
from app.presets import build_simulation, list_presets
from app.sim.commands import AddRobots


def first_preset(name: str):
    return next(p for p in list_presets() if p.behaviour == name)


@pytest.mark.parametrize("robots", [0, 1])
@pytest.mark.parametrize("name", sorted(registry()))
def test_a_behaviour_runs_with_no_robot_or_one_and_takes_robots_added_later(name, robots):
    sim = build_simulation(first_preset(name), robots=robots)
    for _ in range(10):
        sim.step()
    sim.apply_now(AddRobots(count=2, positions=[], headings=[]))
    for _ in range(10):
        sim.step()
    assert sim.swarm.n == robots + 2 and np.isfinite(sim.swarm.pos).all() and np.isfinite(sim.swarm.heading).all()
