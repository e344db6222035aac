import math

import numpy as np
import pytest

from tests.helpers import wheels_sim, world

# Each model at the step of its study: s-bot 0.1 s (2 substeps), e-puck 32 ms.
STEPPING = {"sbot": (0.1, 2), "epuck": (0.032, 1)}
PENETRATION = 0.0025  # a quarter of the 1 cm wall


@pytest.mark.parametrize("model", ["sbot", "epuck"])
def test_robot_driven_at_full_speed_into_wall_never_crosses_it(model):
    dt, sub = STEPPING[model]
    sim = wheels_sim(world([(0.5, 0.0)], [0.0], model=model), 1.0, 1.0, dt=dt, substeps=sub)  # clamped
    limit = 1.0 - sim.model.radius + PENETRATION
    for _ in range(1000):
        sim.step()
        assert abs(sim.swarm.pos[0, 0]) <= limit
        assert abs(sim.swarm.pos[0, 1]) <= limit
    assert sim.swarm.pos[0, 0] > limit - 0.005  # it did reach the wall and press on it
    assert sim.swarm.travelled[0] > 0.45


@pytest.mark.parametrize("model", ["sbot", "epuck"])
def test_equal_wheel_speeds_move_straight_at_commanded_speed(model):
    sim = wheels_sim(world([(-0.5, 0.0)], [0.3], model=model), 0.0, 0.0)
    v = 0.9 * sim.model.max_speed
    sim.params = sim.validate_params({"left": v, "right": v})
    sim.step()  # let the motor reach speed
    start, t0 = sim.swarm.pos[0].copy(), sim.time
    for _ in range(30):
        sim.step()
    moved = sim.swarm.pos[0] - start
    speed = np.hypot(*moved) / (sim.time - t0)
    assert speed == pytest.approx(v, rel=0.02)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(0.3, abs=0.01)
    assert sim.swarm.heading[0] == pytest.approx(0.3, abs=0.01)


def test_opposite_wheel_speeds_turn_in_place():
    sim = wheels_sim(world([(0.0, 0.0)], [0.0]), -0.02, 0.02)
    start = sim.swarm.pos[0].copy()
    for _ in range(20):
        sim.step()
    assert np.hypot(*(sim.swarm.pos[0] - start)) < 0.001
    expected = 20 * 0.1 * 2 * 0.02 / sim.model.wheel_base
    assert sim.swarm.heading[0] == pytest.approx(expected, rel=0.05)


def test_robots_push_but_do_not_pass_through_each_other():
    sim = wheels_sim(world([(-0.2, 0.0), (0.2, 0.02)], [0.0, math.pi]), 0.03, 0.03, substeps=2)
    for _ in range(300):
        sim.step()
        d = np.hypot(*(sim.swarm.pos[0] - sim.swarm.pos[1]))
        assert d >= 2 * sim.model.radius - PENETRATION
    assert abs(sim.swarm.pos[0, 1] - sim.swarm.pos[1, 1]) > 0.03  # they slid past each other
