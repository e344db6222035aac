import math

import numpy as np
import pytest
from pydantic import ValidationError

from app.sim.commands import AddRobots, KillRobots, RemoveBarrier, SetParams
from app.sim.simulation import ScheduledCommand, Simulation
from tests.helpers import ConstantWheels, WheelsParams, wheels_sim, world


def test_killed_robot_stops_goes_dark_and_stays_as_an_obstacle():
    sim = wheels_sim(world([(0.0, 0.0), (-0.3, 0.0)], [0.0, 0.0]), 0.02, 0.02)
    sim.step()
    sim.submit(KillRobots([0]))
    sim.step()
    where = sim.swarm.pos[0].copy()
    for _ in range(200):
        sim.step()
    assert not sim.swarm.alive[0]
    assert np.all(sim.swarm.led[0] == 0) and np.all(sim.swarm.led[1] == 200)
    # the live robot drove into the dead one and was blocked: it is still a body
    assert sim.swarm.pos[1, 0] < sim.swarm.pos[0, 0] - 2 * sim.model.radius + 0.003
    # its stopped motors resist: pushed far less than the 0.4 m the live robot would have driven
    assert np.hypot(*(sim.swarm.pos[0] - where)) < 0.2
    obs = sim.behaviour.last_obs
    assert obs.ir[0].max() == 0  # no longer senses
    assert obs.ir[1].max() > 0.5 and obs.ir_robot[1].max() == 0  # seen as an obstacle, not a robot
    assert obs.sound[1].sum() == 0  # no longer emits
    assert sim.metrics()["robots_alive"] == 1


def test_added_robots_get_new_ids_and_free_places():
    sim = wheels_sim(world([(0.0, 0.0)]), 0.0, 0.0)
    sim.submit(AddRobots(count=30))
    sim.submit(AddRobots(count=1, positions=[(0.5, 0.5)], headings=[1.0]))
    sim.step()
    assert sim.swarm.ids.tolist() == list(range(32))
    assert sim.swarm.pos[31] == pytest.approx([0.5, 0.5], abs=1e-3)
    d = np.hypot(*(sim.swarm.pos[:, None] - sim.swarm.pos[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, 1.0)
    assert d.min() >= 2 * sim.model.radius - 1e-3
    assert np.all(np.abs(sim.swarm.pos) < 1.0 - sim.model.radius + 1e-3)
    assert len(sim.mem.seen) == 32  # the behaviour's memory grew with the swarm
    assert [e["kind"] for e in sim.command_log] == ["add_robots", "add_robots"]
    assert sim.command_log[1]["robot_ids"] == [31]


def test_live_param_change_applies_between_steps_and_is_logged():
    sim = wheels_sim(world([(0.0, 0.0)]), 0.0, 0.0)
    for _ in range(5):
        sim.step()
    sim.submit(SetParams({"left": 0.01, "right": 0.01}))
    assert sim.params.left == 0.0  # not before the next step
    sim.step()
    assert sim.params.left == 0.01
    assert sim.command_log == [{"step": 5, "kind": "set_params", "values": {"left": 0.01, "right": 0.01}}]


def test_bad_live_changes_are_rejected_when_submitted():
    sim = wheels_sim(world([(0.0, 0.0)]), 0.0, 0.0)
    with pytest.raises(KeyError, match="bogus"):
        sim.submit(SetParams({"bogus": 1}))
    with pytest.raises(ValidationError, match="left"):
        sim.submit(SetParams({"left": "fast"}))
    with pytest.raises(KeyError, match="7"):
        sim.submit(KillRobots([7]))
    with pytest.raises(KeyError, match="nope"):
        sim.submit(RemoveBarrier("nope"))
    with pytest.raises(ValueError, match="count"):
        sim.submit(AddRobots(count=0))
    assert not sim._queue


def test_removing_a_barrier_lets_robots_through():
    spec = world([(-0.3, 0.0)], [0.0], barriers=[{"id": "gate", "start": (0.0, -1.0), "end": (0.0, 1.0)}])
    sim = wheels_sim(spec, 0.03, 0.03, substeps=2)
    for _ in range(200):
        sim.step()
    assert sim.swarm.pos[0, 0] < 0.0
    sim.submit(RemoveBarrier("gate"))
    for _ in range(200):
        sim.step()
    assert sim.swarm.pos[0, 0] > 0.1
    assert sim.barriers == []


def test_scheduled_events_fire_at_their_step():
    sched = [ScheduledCommand(step=3, command=KillRobots([1]))]
    sim = Simulation(world([(0.0, 0.0), (0.5, 0.0)]), ConstantWheels(), WheelsParams(), seed=0, dt=0.1,
                     schedule=sched)
    for _ in range(3):
        sim.step()
    assert sim.swarm.alive.all()
    sim.step()
    assert sim.swarm.alive.tolist() == [True, False]
    assert sim.command_log[0]["step"] == 3


def test_metrics_are_sampled_every_k_steps_into_csv():
    sim = wheels_sim(world([(0.0, 0.0)], [0.0]), 0.02, 0.02)
    sim.run(25)
    csv = sim.recorder.to_csv().splitlines()
    assert csv[0] == "step,time_s,robots_alive,mean_x"
    assert [int(r.split(",")[0]) for r in csv[1:]] == [0, 10, 20, 25]
    assert float(csv[-1].split(",")[1]) == pytest.approx(2.5)
    meta = sim.metadata()
    assert meta["seed"] == 0 and meta["params"] == {"left": 0.02, "right": 0.02}
    assert meta["steps"] == 25 and "app_version" in meta


def test_crowded_arena_is_a_clear_error():
    from app.sim.spec import WorldSpec

    spec = WorldSpec.model_validate({"arena": {"width": 0.3, "height": 0.3}, "robots": 200})
    with pytest.raises(ValueError, match="free places"):
        Simulation(spec, ConstantWheels(), WheelsParams(), seed=0, dt=0.1)


def test_random_placement_is_inside_and_apart():
    from app.sim.spec import WorldSpec

    spec = WorldSpec.model_validate({
        "arena": {"width": 1.0, "height": 1.0}, "robots": 100,
        "obstacles": [{"kind": "cylinder", "center": (0.0, 0.0), "radius": 0.2}],
    })
    sim = Simulation(spec, ConstantWheels(), WheelsParams(), seed=3, dt=0.1)
    pos = sim.swarm.pos
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) > 0.2 + sim.model.radius)
    assert np.all(np.abs(pos) < 0.5)
    assert not math.isnan(pos.sum())


def test_random_placement_keeps_clear_of_movable_objects():
    from app.sim.spec import WorldSpec

    spec = WorldSpec.model_validate({
        "arena": {"width": 0.6, "height": 0.6}, "robots": 40,
        "objects": [{"kind": "puck", "center": (0.0, 0.0), "radius": 0.1}],
    })
    sim = Simulation(spec, ConstantWheels(), WheelsParams(), seed=1, dt=0.1)
    assert np.all(np.hypot(*sim.swarm.pos.T) >= 0.1 + sim.model.radius)
