import dataclasses
import math

import numpy as np
import pytest

from app.sim import sensors
from app.sim.geometry import build_static_geometry
from app.sim.models import MODELS
from app.sim.sensors import neighbour_pairs, vector_sum
from tests.helpers import wheels_sim, world

SBOT = MODELS["sbot"]
QUIET_SBOT = dataclasses.replace(SBOT, ir_noise=0.0)


def _ir(positions, headings, model=QUIET_SBOT, **extra):
    spec = world(positions, headings, **extra)
    geom = build_static_geometry(spec, (1.0, 1.0))
    pos, head = np.asarray(positions, float), np.asarray(headings, float)
    return sensors.ir_proximity(pos, head, np.ones(len(pos), bool), model, geom, np.random.default_rng(0))


def test_wall_between_two_robots_removes_their_neighbour_pair():
    barrier = {"barriers": [{"id": "wall", "start": (0.0, -0.5), "end": (0.0, 0.5)}]}
    sim = wheels_sim(world([(-0.2, 0.0), (0.2, 0.0), (-0.2, 0.2)], **barrier), 0, 0)
    alive = np.ones(3, bool)
    pairs = neighbour_pairs(sim.swarm.pos, alive, 1.0, sim.geometry.occluders)
    heard = {(int(i), int(j)) for i, j in zip(pairs.i, pairs.j, strict=True)}
    assert (0, 2) in heard and (2, 0) in heard
    assert (0, 1) not in heard and (1, 0) not in heard and (1, 2) not in heard
    sim.geometry.remove_barrier("wall")
    pairs = neighbour_pairs(sim.swarm.pos, alive, 1.0, sim.geometry.occluders)
    assert pairs.count == 6  # every ordered pair of three robots


def test_neighbour_pairs_respect_range_and_report_bearing():
    pos = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.6]])
    pairs = neighbour_pairs(pos, np.ones(3, bool), 0.5)
    assert pairs.count == 2
    k = int(np.flatnonzero((pairs.i == 0) & (pairs.j == 1))[0])
    assert pairs.d[k] == pytest.approx(0.3)
    assert pairs.bearing[k] == pytest.approx(0.0)
    assert pairs.per_robot(3).tolist() == [1, 1, 0]


def _sound_at_origin(sources, heading=0.0):
    pos = np.array([(0.0, 0.0), *sources])
    head = np.full(len(pos), heading)
    return sensors.sound(pos, head, np.ones(len(pos), bool), SBOT)[0]


def test_sound_aliasing_one_near_robot_reads_like_a_far_cluster():
    near_one = _sound_at_origin([(0.4, 0.0)])  # intensity 0.6
    far_three = _sound_at_origin([(0.8, 0.0), (0.8, 0.01), (0.8, -0.01)])  # 3 x 0.2
    np.testing.assert_allclose(near_one, far_three, atol=2e-3)
    # two equal sources at equal distance pull the robot to their midpoint (Fig. 4.2)
    split = vector_sum(_sound_at_origin([(0.5, 0.5), (0.5, -0.5)])[None], np.asarray(SBOT.mic_angles))[0]
    assert abs(split[1]) < 1e-9 and split[0] > 0


def test_sound_falls_with_distance_and_rises_with_count():
    mag = [np.hypot(*vector_sum(_sound_at_origin([(d, 0.0)])[None], np.asarray(SBOT.mic_angles))[0])
           for d in (0.2, 0.5, 0.9, 1.1)]
    assert mag[0] > mag[1] > mag[2] > 0 and mag[3] == 0
    one = _sound_at_origin([(0.5, 0.0)]).sum()
    two = _sound_at_origin([(0.5, 0.0), (0.5, 0.05)]).sum()
    assert two > 1.9 * one


def test_sound_microphones_are_directional():
    left_source = _sound_at_origin([(0.0, 0.5)])  # +90 degrees: the mics at 45 and 135 hear it
    mics = np.degrees(SBOT.mic_angles)
    assert left_source[np.isclose(mics, 45)] > 0 and left_source[np.isclose(mics, 135)] > 0
    assert left_source[np.isclose(mics, 225)] == 0 and left_source[np.isclose(mics, 315)] == 0


def test_ir_front_robot_lights_the_front_sector_most():
    total, robots = _ir([(0.0, 0.0), (0.08, 0.0)], [0.0, 0.0])
    assert np.argmax(total[0]) == 0  # sensor 0 looks straight ahead
    assert total[0, 0] == pytest.approx(sensors.response(np.array(0.08 - 2 * SBOT.radius), SBOT))
    assert robots[0, 0] == pytest.approx(total[0, 0])
    back = np.abs(sensors.wrap(np.asarray(SBOT.ir_angles) - math.pi)) < math.pi / 2
    assert np.all(total[0, back] == 0)


def test_ir_robot_to_the_left_is_seen_on_the_left_in_the_robot_frame():
    # the observer faces +y; a robot at -x is on its left (+90 degrees)
    total, _ = _ir([(0.0, 0.0), (-0.08, 0.0)], [math.pi / 2, 0.0])
    best = SBOT.ir_angles[int(np.argmax(total[0]))]
    assert abs(sensors.wrap(np.array(best - math.pi / 2))) < math.radians(13)


def test_ir_sees_walls_but_not_as_robots_and_nothing_in_the_open():
    total, robots = _ir([(0.0, 0.0), (0.95, 0.0)], [0.0, math.pi])  # the second faces away from the wall
    assert np.all(total[0] == 0)
    wall_side = np.abs(sensors.wrap(np.asarray(SBOT.ir_angles) - math.pi)) < 0.25
    assert total[1, wall_side].max() > 0.1
    assert np.all(robots[1] == 0)


def test_ir_noise_is_bounded_by_five_percent():
    total, _ = _ir([(0.0, 0.0)], [0.0], model=SBOT)
    assert total.max() <= 0.05 and total.min() >= 0


def test_powered_down_robot_is_an_obstacle_but_not_a_robot():
    spec = world([(0.0, 0.0), (0.08, 0.0)], [0.0, 0.0])
    geom = build_static_geometry(spec, (1.0, 1.0))
    pos = np.array([[0.0, 0.0], [0.08, 0.0]])
    total, robots = sensors.ir_proximity(pos, np.zeros(2), np.array([True, False]), QUIET_SBOT, geom,
                                         np.random.default_rng(0))
    assert total[0].max() > 0.1 and robots[0].max() == 0
    assert np.all(total[1] == 0)  # it no longer senses


def test_ground_reports_the_zone_under_each_robot():
    zones = [{"kind": "nest", "center": (0.5, 0.5), "radius": 0.2},
             {"kind": "dirt", "shape": "rect", "center": (-0.5, 0.0), "size": (0.4, 0.2)}]
    spec = world([(0.5, 0.6), (-0.6, 0.05), (0.0, 0.0)], zones=zones)
    assert sensors.ground(np.asarray(spec.placement.positions), spec.zones).tolist() == [0, 1, -1]


def test_puck_in_front_is_an_obstacle_but_not_a_robot():
    spec = world([(0.0, 0.0)], [0.0], objects=[{"kind": "puck", "center": (0.07, 0.0), "radius": 0.02}])
    sim = wheels_sim(spec, 0.0, 0.0)
    obs = sim.observe()
    assert int(np.argmax(obs.ir[0])) == 0 and obs.ir[0, 0] > 0.2
    assert obs.ir_robot[0].max() == 0


def test_box_arena_cast_matches_segment_ray_cast():
    from app.sim.geometry import ray_cast

    spec = world([(0.0, 0.0)], obstacles=[{"kind": "cylinder", "center": (0.5, 0.5), "radius": 0.1}])
    geom = build_static_geometry(spec, (1.0, 1.0))
    rng = np.random.default_rng(3)
    origins = rng.uniform(-0.99, 0.99, (500, 2))
    a = rng.uniform(-math.pi, math.pi, 500)
    a[:4] = [0.0, math.pi / 2, math.pi, -math.pi / 2]  # axis-aligned rays
    dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
    np.testing.assert_allclose(geom.cast(origins, dirs, 0.3), ray_cast(origins, dirs, geom.sensed, 0.3), atol=1e-9)
