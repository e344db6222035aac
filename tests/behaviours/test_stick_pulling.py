"""Stick pulling: lift and wait, time out, a second robot completes the pull."""

import math

from app.behaviours.stick_pulling import LEAVE, PULL, SEARCH, STATE_LEDS, WAIT, StickPulling, StickPullingParams
from app.sim.simulation import Simulation
from tests.helpers import world

STICK = {"kind": "stick", "center": (0.0, 0.0), "radius": 0.01}


def _sim(positions, headings, **params):
    spec = world(positions, headings, size=1.0, model="epuck", zones=[STICK])
    return Simulation(spec, StickPulling(), StickPullingParams(**params), seed=0, dt=0.1, substeps=2, metrics_every=10)


def test_a_lone_robot_lifts_the_stick_waits_and_gives_up_after_the_gripping_time():
    sim = _sim([(-0.075, 0.0)], [0.0], grip_time=2.0, p_turn=0.0)
    sim.step()
    sim.step()
    assert sim.mem.state[0] == WAIT and sim.mem.holding[0] == 0
    sim.step()
    assert sim.swarm.led[0].tolist() == STATE_LEDS[WAIT].tolist()
    start = sim.swarm.pos[0].copy()
    for _ in range(30):
        sim.step()
        if sim.mem.state[0] != WAIT:
            break
    assert math.dist(start, sim.swarm.pos[0]) < 1e-3  # motors stopped while waiting
    assert sim.mem.state[0] == LEAVE and sim.mem.timeouts == 1 and sim.mem.pulled == 0
    assert 20 <= sim.step_count <= 23  # about 2 s of waiting


def test_a_second_robot_completes_the_pull_and_the_first_lets_go():
    sim = _sim([(-0.075, 0.0), (0.4, 0.0)], [0.0, math.pi], grip_time=60.0, p_turn=0.0)
    sim.step()
    sim.step()
    assert sim.mem.state.tolist() == [WAIT, SEARCH]
    states = set()
    for _ in range(60):
        sim.step()
        states.add(tuple(sim.mem.state.tolist()))
        if sim.mem.pulled:
            break
    assert sim.mem.pulled == 1 and sim.mem.collaborations == 1
    assert tuple(sim.mem.state.tolist()) == (LEAVE, PULL)
    for _ in range(40):
        sim.step()
    assert sim.mem.holding.tolist() == [-1, -1] and not sim.mem.sticks.taken.any()  # back in its hole
    m = sim.metrics()
    assert m["sticks_pulled"] == 1.0 and m["pulled_per_minute"] > 0 and m["timeouts"] == 0.0
