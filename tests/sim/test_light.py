"""The box-pushing senses (app/sim/light.py) and the heavy box's physics."""

import math

import numpy as np
import pytest

from app.sim import light
from app.sim.models import MODELS
from tests.helpers import wheels_sim, world

KUBE = MODELS["kube"]
BOX_MASS = light.lit_box_mass(KUBE)
BOX = {"kind": "box", "center": (0.0, 0.0), "size": (0.406, 0.406), "mass": BOX_MASS}


def _pushers(k: int, steps: int = 100):
    """k kube robots side by side against the box's -x face, driving at full speed."""
    ys = [0.0] if k == 1 else np.linspace(-0.13 if k <= 3 else -0.17, 0.13 if k <= 3 else 0.17, k)
    spec = world([(-0.203 - KUBE.radius - 0.001, float(y)) for y in ys], [0.0] * k, size=3.0, model="kube",
                 objects=[BOX])
    sim = wheels_sim(spec, KUBE.max_speed, KUBE.max_speed, dt=0.1, substeps=4)
    for _ in range(steps):
        sim.step()
    return sim


def test_box_mass_makes_floor_friction_two_and_a_half_drive_forces():
    assert math.isclose(BOX_MASS, 2.5 * KUBE.motor_force / (0.5 * 9.81))
    assert 0.76 < BOX_MASS < 0.77


@pytest.mark.parametrize("k", [1, 2])
def test_one_or_two_robots_cannot_move_the_box(k):
    sim = _pushers(k)
    pos, _ = sim.physics.object_state()
    assert np.hypot(*pos[0]) < 0.005
    assert np.all(np.abs(sim.swarm.pos[:, 0] + 0.264) < 0.01)  # stalled against it


@pytest.mark.parametrize("k", [3, 4])
def test_three_or_more_robots_push_the_box(k):
    sim = _pushers(k)
    pos, _ = sim.physics.object_state()
    assert pos[0, 0] > 0.8  # 10 s at up to 12 cm/s
    assert abs(pos[0, 1]) < 0.05


def test_box_photocells_cross_four_times_ambient_at_the_detection_range():
    pos = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    r = light.BOX_DETECT_RANGE
    lamps = np.array([[r, 0.0]])
    axis = light.PHOTOCELL_ANGLES[0]
    head = np.array([-axis, -axis + math.pi, -axis + 0.5 * light.PHOTOCELL_HALF_FOV])
    read = light.box_light(pos, head, lamps)
    assert read[0, 0] == pytest.approx(4.0)  # left cell on its axis at the range
    assert read[1].tolist() == [1.0, 1.0]  # box behind: ambient only
    assert 1.0 < read[2, 0] < 4.0  # off axis: dimmer
    near = light.box_light(np.array([[1.0, 0.0]]), np.array([0.0]), lamps)
    assert near[0, 0] > 4.0 and near[0, 1] > 4.0  # closer, straight ahead: both cells on


def test_walls_shade_the_box_light():
    spec = world([(-0.5, 0.0)], [0.0], model="kube", objects=[{**BOX, "center": (0.5, 0.0)}],
                 barriers=[{"id": "wall", "start": (0.0, -0.5), "end": (0.0, 0.5)}])
    sim = wheels_sim(spec, 0.0, 0.0)
    occ = sim.geometry.occluders
    assert light.box_light(sim.swarm.pos, sim.swarm.heading, light.box_lamps(sim), occ)[0].tolist() == [1.0, 1.0]
    sim.geometry.remove_barrier("wall")
    assert light.box_light(sim.swarm.pos, sim.swarm.heading, light.box_lamps(sim), sim.geometry.occluders).min() > 4


@pytest.mark.parametrize("bearing, brighter", [(0.0, "front"), (math.pi / 2, "left"), (-math.pi / 2, "right"),
                                               (math.pi, "rear")])
def test_upward_cells_tell_the_goal_direction(bearing, brighter):
    lamp = np.array([[3.0 * math.cos(bearing), 3.0 * math.sin(bearing)]])
    fl, rl, rr, fr = light.goal_light(np.zeros((1, 2)), np.zeros(1), lamp)[0]
    pairs = {"front": fl + fr, "rear": rl + rr, "left": fl + rl, "right": fr + rr}
    opposite = {"front": "rear", "rear": "front", "left": "right", "right": "left"}[brighter]
    assert pairs[brighter] > 1.05 * pairs[opposite]
    below = light.goal_light(np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2)))[0]
    assert np.allclose(below, below[0]) and below[0] > fl  # straight below: all four alike, brightest


def test_touch_closes_on_the_box_a_robot_and_a_wall_but_not_behind():
    r = KUBE.radius
    spec = world([(-0.203 - r - 0.002, 0.0), (-0.203 - r - 0.002, 0.4), (0.7, 0.4), (1.0 - r - 0.002, -0.5),
                  (0.7 + 2 * r + 0.002, 0.4)], [0.0, math.pi, 0.0, 0.0, math.pi / 2], model="kube", objects=[BOX])
    sim = wheels_sim(spec, 0.0, 0.0)
    got = light.touch(sim.swarm.pos, sim.swarm.heading, KUBE, sim)
    # facing the box; box behind; robot ahead; wall ahead; robot beside (outside the bumper arc)
    assert got.tolist() == [True, False, True, True, False]


def test_idle_wheel_reads_ground_speed_not_wheel_speed():
    free = wheels_sim(world([(0.0, 0.0)], [0.5], model="kube", size=3.0), 0.1, 0.1, dt=0.1, substeps=4)
    for _ in range(5):
        free.step()
    obs = free.observe()
    assert obs.idle_wheel is None  # not declared by the test behaviour
    assert light.idle_wheel(free.physics.robot_velocity(), free.swarm.heading)[0] == pytest.approx(0.1, rel=0.02)
    stuck = _pushers(1, steps=20)
    assert abs(light.idle_wheel(stuck.physics.robot_velocity(), stuck.swarm.heading)[0]) < 0.005
