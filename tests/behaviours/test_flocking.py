"""Flocking (003): the message sensing with per-robot emitter range, the
Listing 4.7 sector law, Listing 4.8 avoidance, the controller's choices,
Reynolds mode, the goal and the metrics, on hand-placed e-pucks."""

import math

import numpy as np
import pytest

from app.behaviours.flocking import (
    Flocking,
    FlockingParams,
    clockwise_degrees,
    communication_groups,
    current_links,
    object_detection,
    sector_speeds,
    side_sensors,
)
from app.sim.commands import AddRobots, KillRobots, RemoveBarrier
from app.sim.models import MODELS
from app.sim.range_bearing import Emitters, receive
from app.sim.simulation import Simulation
from tests.helpers import world

EPUCK = MODELS["epuck"]
BARRIER = {"barriers": [{"id": "wall", "start": (0.0, -1.0), "end": (0.0, 1.0)}]}


def sim_of(positions, headings=None, size=3.0, extra=None, **params):
    spec = world(positions, headings, size=size, model="epuck", **(extra or {}))
    return Simulation(spec, Flocking(), FlockingParams(**params), seed=0, dt=0.032, substeps=2, metrics_every=10)


def links(msgs):
    return {(int(i), int(j)) for i, j in zip(msgs.i, msgs.j, strict=True)}


# -- sensing ---------------------------------------------------------------
def test_the_senders_range_decides_so_links_can_be_one_way():
    pos = np.array([[0.0, 0.0], [0.45, 0.0]])
    msgs = receive(pos, np.zeros(2), np.ones(2, bool), Emitters(range=np.array([0.6, 0.3])))
    assert links(msgs) == {(1, 0)}  # 1 hears 0 (0 reaches 0.6 m); 0 does not hear 1 (0.3 m)
    assert msgs.distance[0] == pytest.approx(0.45)
    assert msgs.strength[0] == pytest.approx(1 / 0.45**2)


def test_direction_is_in_the_receivers_frame_and_payload_is_the_senders_heading():
    pos = np.array([[0.0, 0.0], [0.0, 0.3]])
    head = np.array([math.pi / 2, 1.0])  # robot 0 faces +y: robot 1 is straight ahead
    msgs = receive(pos, head, np.ones(2, bool), Emitters(range=np.full(2, 1.0)))
    k = int(np.flatnonzero(msgs.i == 0)[0])
    assert msgs.direction[k] == pytest.approx(0.0, abs=1e-12)
    assert msgs.heading[k] == pytest.approx(1.0)
    k = int(np.flatnonzero(msgs.i == 1)[0])
    assert msgs.direction[k] == pytest.approx(wrap := (-math.pi / 2 - 1.0 + math.pi) % (2 * math.pi) - math.pi)
    assert -math.pi <= wrap < math.pi


def test_walls_block_infrared_and_radio_passes_through():
    sim = sim_of([(-0.3, 0.0), (0.3, 0.0), (-0.3, 0.4)], extra=BARRIER)
    pos, alive = sim.swarm.pos, sim.swarm.alive
    ir = receive(pos, sim.swarm.heading, alive, Emitters(range=np.full(3, 2.0)), sim.geometry.occluders)
    assert links(ir) == {(0, 2), (2, 0)}
    radio = receive(pos, sim.swarm.heading, alive, Emitters(range=np.full(3, 2.0), through_walls=True),
                    sim.geometry.occluders)
    assert len(links(radio)) == 6
    sim.submit(RemoveBarrier("wall"))
    sim.step()
    ir = receive(pos, sim.swarm.heading, alive, Emitters(range=np.full(3, 2.0)), sim.geometry.occluders)
    assert len(links(ir)) == 6


def test_bounding_box_prefilter_gives_exactly_the_full_line_of_sight_test():
    from app.presets import build_simulation, load_preset
    from app.sim.geometry import segments_cross
    from app.sim.range_bearing import line_of_sight_blocked

    occ = build_simulation(load_preset("flocking-splinter"), seed=0).geometry.occluders
    rng = np.random.default_rng(3)
    p, q = rng.uniform(-1.5, 1.5, (2, 4000, 2))
    q = p + (q - p) * rng.uniform(0, 1, (4000, 1))  # short and long segments
    fast = line_of_sight_blocked(p, q, occ)
    assert fast.tolist() == segments_cross(p, q, occ).tolist()
    assert 0.1 < fast.mean() < 0.9


def test_dead_robots_neither_send_nor_receive():
    pos = np.array([[0.0, 0.0], [0.2, 0.0], [0.0, 0.2]])
    alive = np.array([True, False, True])
    msgs = receive(pos, np.zeros(3), alive, Emitters(range=np.full(3, 1.0)))
    assert links(msgs) == {(0, 2), (2, 0)}


def test_ranked_gives_nearest_and_second_nearest_sender():
    pos = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.3], [-0.9, 0.0]])
    msgs = receive(pos, np.zeros(4), np.ones(4, bool), Emitters(range=np.full(4, 2.0)))
    near, second = msgs.ranked(4, 2)
    assert msgs.j[near[0]] == 2 and msgs.j[second[0]] == 1
    lone = receive(pos[:2], np.zeros(2), np.ones(2, bool), Emitters(range=np.full(2, 2.0)))
    assert lone.ranked(2, 2)[1].tolist() == [-1, -1]


# -- Listing 4.7 and 4.8 -----------------------------------------------------
@pytest.mark.parametrize("theta, left, right", [
    (0.0, 1.0, 1.0),  # exactly 0 falls through: straight
    (4.0, 1.0, 1.0),  # dead band (AE = 8)
    (356.0, 1.0, 1.0),
    (45.0, 1.0, 1 - 37 / 82),  # sector 5
    (90.0, 1.0, 0.0),  # sector 4 starts at 90
    (135.0, 1.0, -0.5),
    (180.0, -1.0, 1.0),  # sector 3
    (225.0, -0.5, 1.0),
    (270.0, 1.0, 1.0),  # exactly 270 falls through
    (300.0, 1 + (8 + 300 - 360) / 82, 1.0),  # sector 2
    (352.0, 1.0, 1.0),  # exactly 360 - AE falls through
])
def test_sector_law_of_listing_4_7(theta, left, right):
    sl, sr = sector_speeds(np.array([theta]), 8.0, 1.0)
    assert sl[0] == pytest.approx(left) and sr[0] == pytest.approx(right)


def test_target_angle_is_clockwise_degrees_from_ahead():
    vec = np.array([[1.0, 0.0], [0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [0.0, 0.0]])
    assert clockwise_degrees(vec).tolist() == pytest.approx([0.0, 90.0, 270.0, 180.0, 0.0])


def test_object_detection_of_listing_4_8():
    left_obs = np.array([False, True, False, True])
    right_obs = np.array([False, False, True, True])
    left, right = object_detection(left_obs, right_obs, 0.5)
    assert left.tolist() == [0.5, 1.0, 0.0, -0.5]
    assert right.tolist() == [0.5, 0.0, 1.0, -0.5]


def test_epuck_side_groups_are_ps0_to_ps2_and_ps5_to_ps7():
    right, left = side_sensors(EPUCK.ir_angles)
    assert right.tolist() == [0, 1, 2] and left.tolist() == [5, 6, 7]


# -- the controller --------------------------------------------------------
def _one_step(positions, headings, ranges, **params):
    sim = sim_of(positions, headings, **params)
    sim.mem.range[:] = ranges
    cmd = sim.behaviour.step(sim.observe(), sim.mem, sim.params, sim.rng_behaviour)
    return sim, cmd


def test_far_neighbour_is_steered_toward_with_leds_off():
    sim, cmd = _one_step([(0.0, 0.0), (0.1, 0.34)], [0.0, 0.0], 1.0)  # ahead-left, 0.354 m
    assert sim.mem.steering[0] and np.all(cmd.led[0] == 0)
    assert cmd.left[0] < cmd.right[0]  # turns left, toward it
    sim, cmd = _one_step([(0.0, 0.0), (0.0, 0.35)], [0.0, 0.0], 1.0)  # exactly abeam: theta = 270
    assert sim.mem.steering[0] and cmd.left[0] == cmd.right[0]  # falls through Listing 4.7: straight


def test_near_neighbour_is_not_steered_toward_leds_on():
    sim, cmd = _one_step([(0.0, 0.0), (0.0, 0.30)], [0.0, 0.0], 1.0)  # within 0.316 m: 1/r^2 > 10
    assert not sim.mem.steering[0] and np.any(cmd.led[0] > 0)
    assert cmd.left[0] == pytest.approx(cmd.right[0])  # objectDetection, nothing sensed: straight on


def test_with_more_than_align_threshold_heard_steer_to_the_second_nearest():
    # nearest 0.4 m on the left, second 0.6 m on the right
    sim, cmd = _one_step([(0.0, 0.0), (0.0, 0.4), (0.0, -0.6)], [0.0, 0.0, 0.0], 1.0)
    assert sim.mem.heard[0] == 2
    assert cmd.left[0] > cmd.right[0]  # turns right, to the second nearest
    sim, cmd = _one_step([(0.0, 0.0), (0.0, 0.4), (0.0, -0.6)], [0.0, 0.0, 0.0], 1.0, align_threshold=2)
    assert cmd.left[0] == pytest.approx(cmd.right[0])  # 2 heard, not > 2, not == 1: no target, straight


def test_lone_robot_drives_straight_at_wheel_speed():
    sim = sim_of([(-1.0, 0.0)], [0.0])
    for _ in range(100):
        sim.step()
    assert sim.swarm.pos[0] == pytest.approx([-1.0 + 100 * 0.032 * 0.6 * EPUCK.max_speed, 0.0], abs=0.01)
    assert sim.mem.range[0] == pytest.approx(0.3)  # nothing heard: the range is left as it was


def test_obstacle_on_the_right_turns_left_and_clips_at_top_speed():
    _sim, cmd = _one_step([(1.5 - 0.035 - 0.02, 0.0)], [math.pi / 2 - 0.3], 0.3)  # wall ahead-right
    assert cmd.left[0] == pytest.approx(0.0)
    assert cmd.right[0] == pytest.approx(EPUCK.max_speed)  # 2 WS = 1.2 x top speed, clipped


def test_emitter_range_grows_with_robots_heard_plus_one():
    sim = sim_of([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2), (0.2, 0.2)], emitter_range=0.3)
    sim.step()
    assert sim.mem.heard.tolist() == [3, 3, 3, 3]
    assert sim.mem.range.tolist() == pytest.approx([1.2] * 4)
    capped = sim_of([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2), (0.2, 0.2)], max_range=0.5)
    capped.step()
    assert capped.behaviour.emitters(capped.mem, capped.params).range.tolist() == pytest.approx([0.5] * 4)


def test_reynolds_alignment_turns_toward_the_neighbours_heading():
    # neighbours far apart (no separation), heading 75 degrees left of robot 0's: it turns left
    pos = [(0.0, 0.0), (0.0, 0.8), (0.8, 0.8)]
    sim, cmd = _one_step(pos, [0.0, 1.3, 1.3], 2.0, mode="reynolds", cohesion_weight=0.0,
                         separation_weight=0.0)
    assert sim.mem.steering[0] and cmd.left[0] < cmd.right[0]
    sim, cmd = _one_step(pos, [0.0, -1.3, -1.3], 2.0, mode="reynolds", cohesion_weight=0.0,
                         separation_weight=0.0)
    assert cmd.left[0] > cmd.right[0]


def test_reynolds_separation_turns_away_from_a_close_neighbour():
    _sim, cmd = _one_step([(0.0, 0.0), (0.1, 0.1)], [0.0, 0.0], 1.0, mode="reynolds", alignment_weight=0.0,
                         cohesion_weight=0.0)  # neighbour ahead-left, 14 cm
    assert cmd.left[0] > cmd.right[0]  # turns right, away


def test_goal_draws_a_lone_robot_to_the_point():
    sim = sim_of([(-1.0, -1.0)], [math.pi], goal_enabled=True, goal_x=0.8, goal_y=0.8)
    for _ in range(1500):
        sim.step()
    assert np.hypot(*(sim.swarm.pos[0] - [0.8, 0.8])) < 0.3


# -- failure, metrics and fields ---------------------------------------------
def test_a_powered_down_robot_is_never_heard_again():
    sim = sim_of([(0.0, 0.0), (0.3, 0.0), (0.0, 0.3), (0.3, 0.3)])
    for _ in range(20):
        sim.step()
    assert sim.mem.heard.tolist() == [3, 3, 3, 3]
    sim.submit(KillRobots([2]))
    for _ in range(100):
        sim.step()
        i, j = sim.mem.links[:2]
        assert 2 not in set(i.tolist()) | set(j.tolist())
    assert sim.mem.heard[[0, 1, 3]].max() <= 2
    m = sim.metrics()
    assert m["robots_alive"] == 3 and m["max_robots_heard"] <= 2


def test_groups_are_components_of_two_way_links_without_the_dead():
    alive = np.array([True, True, True, True, False])
    # 0 <-> 1 two-way, 2 -> 3 one-way only, 4 dead (links to it ignored)
    i = np.array([0, 1, 3, 4, 0])
    j = np.array([1, 0, 2, 0, 4])
    labels = communication_groups(5, (i, j), alive)
    assert labels.tolist() == [0, 0, 1, 2, -1]


def test_metrics_before_and_after_flocking():
    sim = sim_of([(-1.0, -1.0), (1.0, 1.0)])
    m = sim.metrics()
    assert m["groups"] == 2 and m["time_to_flock_s"] == -1.0 and m["largest_group_fraction"] == 0.5
    close = sim_of([(0.0, 0.0), (0.2, 0.0)], [0.5, 0.5])
    close.step()
    m = close.metrics()
    assert m["groups"] == 1 and m["time_to_flock_s"] == 0.0 and m["time_to_all_heard_s"] == 0.0
    assert m["mean_robots_heard"] == 1.0 and m["polarisation"] == pytest.approx(1.0)
    assert m["cohesion_m"] == pytest.approx(0.1, abs=0.01)


def test_links_follow_their_robots_when_rows_move_between_steps():
    ids_then = np.array([0, 1, 2, 3])
    links = (np.array([0, 1, 3, 2]), np.array([1, 0, 2, 3]), ids_then)  # 0 <-> 1, 2 <-> 3
    assert [x.tolist() for x in current_links(links, ids_then)] == [[0, 1, 3, 2], [1, 0, 2, 3]]
    ids_now = np.array([0, 2, 3, 4])  # robot 1 removed, robot 4 added: 2 and 3 moved up a row
    i, j = current_links(links, ids_now)
    assert (i.tolist(), j.tolist()) == ([2, 1], [1, 2])


def test_metrics_after_robots_are_added_between_steps():
    sim = sim_of([(0.0, 0.0), (0.2, 0.0)])
    sim.step()
    sim._apply(AddRobots(count=1, positions=[(1.2, 1.2)]))  # between steps, as a live session does
    m = sim.metrics()
    assert m["robots_alive"] == 3 and m["groups"] == 2 and m["largest_group_fraction"] == pytest.approx(2 / 3)
