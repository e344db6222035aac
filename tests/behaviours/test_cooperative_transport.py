"""Cooperative transport: red-light approach, grips as joints, red LEDs, chains, delivery."""

import math

import numpy as np
import pytest

from app.behaviours.base import BLUE, RED
from app.behaviours.cooperative_transport import (
    ALIGN,
    APPROACH,
    PULL,
    SEARCH,
    CooperativeTransport,
    CooperativeTransportParams,
    nest_bearing,
)
from app.sim import light
from app.sim.models import MODELS
from app.sim.simulation import Simulation
from tests.helpers import world

SB = MODELS["swarmbot"]
MASS = 1.5 * SB.motor_force / (0.5 * 9.81)


def _sim(positions, headings, obj_at=(0.0, 0.0), nest_at=(1.2, 0.0), steps=0):
    spec = world(positions, headings, size=3.0, model="swarmbot",
                 objects=[{"kind": "puck", "center": obj_at, "radius": 0.1, "mass": MASS}],
                 zones=[{"kind": "nest", "center": nest_at, "radius": 0.3},
                        {"kind": "light", "center": (1.45, 0.0), "radius": 0.05}])
    sim = Simulation(spec, CooperativeTransport(), CooperativeTransportParams(), seed=0, dt=0.1, substeps=4,
                     metrics_every=10)
    for _ in range(steps):
        sim.step()
    return sim


@pytest.mark.parametrize("bearing", [0.0, 1.0, -2.0, 3.0])
def test_nest_bearing_from_the_upward_cells(bearing):
    lamp = np.array([[2.0 * math.cos(bearing), 2.0 * math.sin(bearing)]])
    got = nest_bearing(light.goal_light(np.zeros((1, 2)), np.zeros(1), lamp))[0]
    assert abs((got - bearing + math.pi) % (2 * math.pi) - math.pi) < 0.1


def test_red_camera_sees_the_object_and_red_robots_not_itself():
    pos = np.array([[0.0, 0.0], [0.5, 0.0]])
    srcs = np.array([[0.0, 1.0], [0.5, 0.0]])
    got = light.red_camera(pos, np.zeros(2), srcs, np.array([0.1, SB.radius]), self_index=np.array([-1, 1]))
    assert got[0, 1] == pytest.approx(0.5 - SB.radius)  # the red robot is nearer than the object
    assert got[0, 0] == pytest.approx(0.0)
    assert got[1, 1] == pytest.approx(math.hypot(0.5, 1.0) - 0.1)  # robot 1 does not see itself
    far = light.red_camera(np.array([[0.0, 0.0]]), np.zeros(1), np.array([[2.0, 0.0]]), np.array([0.1]))
    assert np.isinf(far[0, 1])


def test_a_blue_robot_approaches_grips_turns_red_and_cannot_move_it_alone():
    sim = _sim([(-0.5, 0.0)], [0.3])
    sim.step()
    assert sim.mem.state[0] == APPROACH and sim.swarm.led[0].tolist() == list(BLUE)
    for _ in range(150):
        sim.step()
    assert sim.mem.state[0] in (ALIGN, PULL)
    assert sim.mem.joint[0] is not None and sim.mem.grip_object[0] == 0
    assert sim.swarm.led[0].tolist() == list(RED)
    for _ in range(200):
        sim.step()
    assert sim.metrics()["object_moved_m"] < 0.01  # 1 N against 1.5 N of floor friction


def test_a_robot_reaching_a_red_robot_grips_it_and_joins_the_transport():
    r = SB.radius
    sim = _sim([(-0.1 - r - 0.005, 0.0), (-0.1 - 3 * r - 0.012, 0.0)], [0.0, 0.0], steps=30)
    assert sim.mem.grip_object.tolist() == [0, 0]  # the second gripped the first, a chain to the object
    assert sim.metrics()["n_gripping"] == 2.0


def test_a_group_delivers_the_object_and_it_reappears_for_the_next():
    r = SB.radius
    ring = [(-0.1 - r - 0.004) * np.array([math.cos(a), math.sin(a)]) for a in (0.0, 2.1, -2.1)]
    sim = _sim([tuple(p) for p in ring], [0.0, 2.1, -2.1], steps=3)
    assert sim.metrics()["n_gripping"] == 3.0
    for _ in range(300):
        sim.step()
        if sim.mem.transported:
            break
    m = sim.metrics()
    assert m["objects_transported"] == 1.0 and 0 < m["time_to_nest_s"] < 30
    assert m["object_moved_m"] < 0.01  # back where it started
    assert (sim.mem.joint == None).all() and (sim.mem.state == SEARCH).all()  # noqa: E711
    assert len(sim.physics.space.constraints) == 2 * 3 + 2  # the grips are gone: motors and floor friction only
