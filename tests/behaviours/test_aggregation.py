"""The aggregation FSM of 002, Algorithm 1, on hand-placed robots."""

import math

import numpy as np
import pytest

from app.behaviours.aggregation import APPROACH, REPEL, WAIT, Aggregation, AggregationParams
from app.sim.simulation import Simulation
from tests.helpers import world


def sim_of(positions, headings, **params):
    return Simulation(world(positions, headings), Aggregation(), AggregationParams(**params), seed=0, dt=0.1,
                      substeps=2)


def test_approach_turns_toward_the_sound_and_closes_in():
    sim = sim_of([(0.0, 0.0), (0.5, 0.0)], [math.pi / 2, 0.0], p_leave=0.0)
    sim.mem.state[1] = WAIT  # a waiting robot to approach
    start = np.hypot(*(sim.swarm.pos[0] - sim.swarm.pos[1]))
    for _ in range(150):
        sim.step()
    assert np.hypot(*(sim.swarm.pos[0] - sim.swarm.pos[1])) < start - 0.3


def test_robot_close_stops_an_approaching_robot_within_10cm():
    sim = sim_of([(0.0, 0.0), (0.3, 0.0)], [0.0, 0.0], p_leave=0.0)
    sim.mem.state[1] = WAIT
    for _ in range(200):
        sim.step()
    assert sim.mem.state.tolist() == [WAIT, WAIT]
    assert np.hypot(*(sim.swarm.pos[0] - sim.swarm.pos[1])) < 0.10 + 1e-3


def test_waiting_robot_does_not_move_and_leaves_with_p_leave():
    sim = sim_of([(0.0, 0.0), (0.07, 0.0)], [0.0, 0.0], p_leave=1.0, p_return=0.0)
    sim.mem.state[:] = WAIT
    where = sim.swarm.pos.copy()
    sim.step()  # waits this step, the transition takes effect on the next
    assert np.allclose(sim.swarm.pos, where, atol=1e-4)
    assert sim.mem.state.tolist() == [REPEL, REPEL] and sim.mem.wait_exits == 2


def test_repel_moves_away_from_the_sound():
    sim = sim_of([(0.0, 0.0), (0.3, 0.0)], [0.0, 0.0], p_leave=0.0, p_return=0.0)
    sim.mem.state[:] = [REPEL, WAIT]
    for _ in range(200):
        sim.step()
    assert sim.swarm.pos[0, 0] < -0.2
    assert sim.mem.state[0] == REPEL


def test_lone_robot_below_noise_threshold_drives_straight():
    sim = sim_of([(-0.9, 0.0)], [0.0], avoid_threshold=0.5)  # above what IR noise alone can reach
    for _ in range(100):
        sim.step()
    assert sim.swarm.pos[0] == pytest.approx([-0.9 + 0.3, 0.0], abs=0.01)


def test_leds_show_the_state():
    sim = sim_of([(0.0, 0.0), (0.5, 0.5), (-0.5, -0.5)], [0.0] * 3, p_leave=0.0, p_return=0.0)
    sim.mem.state[:] = [APPROACH, REPEL, WAIT]
    sim.step()
    colours = {tuple(c) for c in sim.swarm.led.tolist()}
    assert len(colours) == 3
