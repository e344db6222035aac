"""Kube & Zhang box pushing: transition cues (eqs. 1-3), Table 1, the subtask
controllers on small scripted worlds."""

import math

import numpy as np
import pytest

from app.behaviours.box_pushing import (
    BACKWARD,
    FIND_BOX,
    FORWARD,
    IDLE,
    LEFT_ROTATE,
    LEFT_TURN,
    MOVE_TO_BOX,
    PUSH,
    PUSH_TO_GOAL,
    RIGHT_ROTATE,
    RIGHT_TURN,
    STOP,
    STOP_CMD,
    SUBTASK_LEDS,
    BoxPushing,
    BoxPushingParams,
    _table,
    _wheels,
    transitions,
)
from app.sim.light import lit_box_mass
from app.sim.models import MODELS
from app.sim.simulation import Simulation
from tests.helpers import world

KUBE = MODELS["kube"]
T, F = True, False


def _cues(*rows):
    return np.array(rows, dtype=bool)


def test_forward_links_concatenate_the_cues():
    # FL_1 = box; FL_2 = box & contact; FL_3 = FL_2 & motion; FL_4 = FL_3 & goal -> STOP
    sub = np.array([FIND_BOX, MOVE_TO_BOX, PUSH, PUSH_TO_GOAL], dtype=np.int8)
    sc = _cues([T, F, F, F], [T, T, F, F], [T, T, T, F], [T, T, T, T])
    assert transitions(sub, sc, 4).tolist() == [MOVE_TO_BOX, PUSH, PUSH_TO_GOAL, STOP]


def test_repeat_links_hold_while_the_new_cue_is_false():
    sub = np.array([FIND_BOX, MOVE_TO_BOX, PUSH, PUSH_TO_GOAL], dtype=np.int8)
    sc = _cues([F, T, T, T], [T, F, T, T], [T, T, F, T], [T, T, T, F])
    assert transitions(sub, sc, 4).tolist() == [FIND_BOX, MOVE_TO_BOX, PUSH, PUSH_TO_GOAL]


def test_backward_links_fire_when_the_previous_forward_cue_fails():
    sub = np.array([MOVE_TO_BOX, PUSH, PUSH_TO_GOAL, STOP, PUSH], dtype=np.int8)
    # light off in MOVE-TO-BOX; contact lost in PUSH; motion lost in PUSH-TO-GOAL; goal lost in STOP;
    # and the box lost in PUSH (one link per step: back to MOVE-TO-BOX first)
    sc = _cues([F, F, F, F], [T, F, T, T], [T, T, F, T], [T, T, T, F], [F, F, F, F])
    assert transitions(sub, sc, 4).tolist() == [FIND_BOX, MOVE_TO_BOX, PUSH, PUSH_TO_GOAL, MOVE_TO_BOX]


def test_a_shorter_chain_stops_after_its_last_subtask():
    sub = np.array([MOVE_TO_BOX, STOP, STOP], dtype=np.int8)
    sc = _cues([T, T, F, F], [T, T, F, F], [T, F, F, F])
    assert transitions(sub, sc, 2).tolist() == [STOP, STOP, MOVE_TO_BOX]


def test_table_1_stimulus_response_mappings():
    lr = (np.array([F, F, T, T]), np.array([F, T, F, T]))  # 00, 01, 10, 11
    assert _table(*lr, "avoid").tolist() == [IDLE, LEFT_TURN, RIGHT_TURN, RIGHT_TURN]
    assert _table(*lr, "contact").tolist() == [IDLE, LEFT_ROTATE, RIGHT_ROTATE, RIGHT_ROTATE]
    assert _table(*lr, "seek").tolist() == [IDLE, RIGHT_TURN, LEFT_TURN, FORWARD]


def test_motion_commands_as_wheel_speeds():
    cmd = np.array([FORWARD, BACKWARD, LEFT_TURN, RIGHT_TURN, LEFT_ROTATE, RIGHT_ROTATE, STOP_CMD], dtype=np.int8)
    left, right = _wheels(cmd, np.full(len(cmd), 0.1), 0.2)
    assert left.tolist() == pytest.approx([0.1, -0.1, 0.02, 0.1, -0.1, 0.1, 0.0])
    assert right.tolist() == pytest.approx([0.1, -0.1, 0.1, 0.02, 0.1, -0.1, 0.0])


def _sim(positions, headings, box_at=(0.0, 0.0), goal_at=None, steps=0, **params):
    extra = {"objects": [{"kind": "box", "center": box_at, "size": (0.406, 0.406), "mass": lit_box_mass(KUBE)}]}
    if goal_at is not None:
        extra["zones"] = [{"kind": "light", "center": goal_at, "radius": 0.5}]
    sim = Simulation(world(positions, headings, size=4.0, model="kube", **extra), BoxPushing(),
                     BoxPushingParams(**params), seed=0, dt=0.1, substeps=4, metrics_every=10)
    for _ in range(steps):
        sim.step()
    return sim


def test_a_robot_facing_the_lit_box_seeks_it_touches_it_and_pushes():
    sim = _sim([(-1.2, 0.1)], [0.2], push_timeout=0.0)
    seen = []
    for _ in range(150):
        sim.step()
        seen.append(int(sim.mem.subtask[0]))
    assert seen[0] == MOVE_TO_BOX  # ?box at once
    assert PUSH in seen  # reached a side: ?box-contact
    assert seen[-1] == PUSH  # the box is too heavy: no ?motion, it keeps pushing
    assert sim.mem.push_speed[0] == 1.0  # speed raised to the top while nothing moved
    assert sim.metrics()["robots_in_contact"] == 1.0
    assert sim.metrics()["box_moved_m"] < 0.01
    assert sim.swarm.led[0].tolist() == SUBTASK_LEDS[PUSH].tolist()


def test_box_behind_the_robot_means_find_box_random_walk():
    sim = _sim([(-1.2, 0.0)], [math.pi], steps=5)
    assert sim.mem.subtask[0] == FIND_BOX
    assert sim.swarm.led[0].tolist() == SUBTASK_LEDS[FIND_BOX].tolist()
    assert sim.metrics()["time_to_find_box_s"] == -1.0


def test_a_stalled_push_is_released_after_the_timeout():
    sim = _sim([(-0.203 - KUBE.radius - 0.001, 0.0)], [0.0], push_timeout=3.0, steps=80)
    assert sim.mem.releases >= 1
    assert sim.metrics()["releases"] >= 1.0


def test_three_robots_push_the_box_toward_a_goal_ahead():
    x = -0.203 - KUBE.radius - 0.001
    sim = _sim([(x, -0.13), (x, 0.0), (x, 0.13)], [0.0, 0.0, 0.0], goal_at=(1.8, 0.0), steps=100)
    m = sim.metrics()
    assert m["box_displacement_to_goal_m"] > 0.5
    assert m["n_push_to_goal"] + m["n_stop"] >= 2  # moving, goal ahead: PUSH-TO-GOAL


def test_a_pusher_with_the_goal_behind_lets_go():
    x = -0.203 - KUBE.radius - 0.001
    sim = _sim([(x, -0.13), (x, 0.0), (x, 0.13)], [0.0, 0.0, 0.0], goal_at=(-1.8, 0.0), steps=60)
    assert sim.mem.releases >= 2
    assert sim.metrics()["box_displacement_to_goal_m"] < 0.1


def _obs(ir, step=0):
    from app.sim.interface import Observation

    n = len(ir)
    return Observation(step=step, time=step * 0.1, dt=0.1, model=KUBE, pos=np.zeros((n, 2)), heading=np.zeros(n),
                       alive=np.ones(n, bool), ir=np.asarray(ir, float), box_light=np.ones((n, 2)),
                       goal_light=np.ones((n, 4)), touch=np.zeros(n, bool), idle_wheel=np.zeros(n))


def test_contact_keeps_its_rotation_until_the_near_bits_clear():
    b, p, rng = BoxPushing(), BoxPushingParams(p_turn=0.0), np.random.default_rng(0)
    mem = b.init(1, p, rng)
    spins = []
    for k, ir in enumerate([(0.9, 0.85), (0.7, 0.9), (0.85, 0.7), (0.1, 0.1), (0.7, 0.9)]):
        cmd = b.step(_obs([ir], k), mem, p, rng)
        spins.append(float(np.sign(cmd.right[0] - cmd.left[0])))
    # 11 -> right-rotate, held through 01 and 10; free; then 01 -> left-rotate afresh
    assert spins == [-1.0, -1.0, -1.0, 0.0, 1.0]
