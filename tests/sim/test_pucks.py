"""Typed pucks, random puck sets, the scoop and carry grippers, the camera."""

import math

import numpy as np
import pytest

from app.sim import camera, puck_metrics
from app.sim.interface import Command
from app.sim.spec import Camera, WorldSpec
from tests.helpers import wheels_sim, world

MU_MG = 0.5 * 0.05 * 9.81  # floor friction of one 50 g puck


def _line_of_pucks(x0: float, k: int) -> list[dict]:
    """Two pucks side by side in the scoop of a robot at (x0, 0) heading +x, then a line ahead."""
    out = []
    for i in range(k):
        if i < 2:
            y = (i - 0.5) * 0.042 if k > 1 else 0.0
            out.append({"kind": "puck", "center": (x0 + 0.082, y)})
        else:
            out.append({"kind": "puck", "center": (x0 + 0.082 + 0.042 * (i - 1), 0.0)})
    return out


def _scoop_sim(k: int):
    spec = world([(-0.6, 0.0)], [0.0], size=1.87, model="srv1", objects=_line_of_pucks(-0.6, k),
                 gripper={"kind": "scoop"}, ir_sees_pucks=False)
    return wheels_sim(spec, 0.1, 0.1, substeps=2)


def test_puck_sets_are_placed_at_random_apart_with_their_types():
    spec = world([(0.0, 0.0)], size=1.0, puck_sets=[{"count": 40, "colour": 0}, {"count": 25, "colour": 2}])
    sim = wheels_sim(spec, 0.0, 0.0)
    pos, types, on_floor = sim.pucks.state()
    assert pos.shape == (65, 2) and on_floor.all()
    assert np.bincount(types).tolist() == [40, 0, 25]
    assert np.abs(pos).max() < 0.5 - 0.02
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1)) + np.eye(65)
    assert d.min() > 0.04
    again = wheels_sim(spec, 0.0, 0.0).pucks.positions()
    assert np.array_equal(again, pos)  # same seed, same places


def test_randomly_placed_robots_keep_clear_of_puck_sets():
    spec = WorldSpec.model_validate({"arena": {"width": 1.0, "height": 1.0}, "robot_model": "srv1", "robots": 10,
                                     "puck_sets": [{"count": 80}]})
    sim = wheels_sim(spec, 0.0, 0.0)
    d = np.hypot(*(sim.swarm.pos[:, None, :] - sim.pucks.positions()[None, :, :]).transpose(2, 0, 1))
    assert d.min() > sim.model.radius + 0.02


def test_unknown_puck_set_key_is_rejected():
    with pytest.raises(ValueError, match="colur"):
        WorldSpec.model_validate({"arena": {"width": 1, "height": 1}, "puck_sets": [{"count": 3, "colur": 1}]})


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_scoop_pushes_pucks_and_its_switch_reads_their_friction(k):
    sim = _scoop_sim(k)
    start = sim.pucks.positions().copy()
    forces = []
    for _ in range(60):
        sim.step()
        forces.append(sim.pucks.scoop_force[0])
    moved = sim.pucks.positions() - start
    assert (moved[:, 0] > 0.4).all()  # every puck went along with the robot (60 steps at 10 cm/s)
    assert np.abs(moved[:, 1]).max() < 0.03
    assert np.median(forces[20:]) == pytest.approx(k * MU_MG, rel=0.1)


def test_scoop_switch_threshold_trips_with_three_pucks_not_two():
    from app.behaviours.bhd import BHDParams

    thr = BHDParams().switch_force
    med = {}
    for k in (2, 3):
        sim = _scoop_sim(k)
        for _ in range(40):
            sim.step()
        med[k] = sim.pucks.scoop_force[0]
    assert med[2] < thr < med[3]


def test_scoop_holds_two_pucks_through_a_turn():
    sim = _scoop_sim(2)
    for _ in range(10):
        sim.step()
    sim.params = sim.validate_params({"left": 0.05, "right": 0.1})  # a left arc
    for _ in range(40):
        sim.step()
    h = sim.swarm.heading[0]
    front = sim.swarm.pos[0] + 0.082 * np.array([math.cos(h), math.sin(h)])
    assert np.hypot(*(sim.pucks.positions() - front).T).max() < 0.05


def _carry_sim(positions, headings, objects, push=True):
    spec = world(positions, headings, size=1.87, model="srv1", objects=objects,
                 gripper={"kind": "carry", "robots_push_pucks": push}, ir_sees_pucks=False)
    return wheels_sim(spec, 0.0, 0.0, substeps=2)


def _cmd(n, pick=None, drop=None):
    return Command(left=np.zeros(n), right=np.zeros(n), pick=pick, drop=drop)


def test_pick_takes_the_puck_in_front_off_the_floor_and_drop_puts_it_back_in_front():
    sim = _carry_sim([(0.0, 0.0)], [0.0], [{"kind": "puck", "center": (0.09, 0.0)},
                                           {"kind": "puck", "center": (-0.09, 0.0), "colour": 1}])
    assert sim.pucks.contact(sim.swarm.pos, sim.swarm.heading).tolist() == [0]
    sim.pucks.after_physics(_cmd(1, pick=np.ones(1, bool)), sim.swarm)
    assert sim.swarm.carrying.tolist() == [0] and sim.pucks.on_floor.tolist() == [False, True]
    assert sim.observe().ir is not None
    sim.params = sim.validate_params({"left": 0.1, "right": 0.1})
    for _ in range(20):
        sim.step()
    x = sim.swarm.pos[0, 0]
    assert x > 0.15
    assert sim.pucks.positions()[0, 0] == pytest.approx(x + sim.model.radius + 0.02, abs=1e-6)  # rides in front
    assert sim.pucks.positions()[1, 0] == pytest.approx(-0.09, abs=1e-3)  # the other one stayed behind
    sim.pucks.after_physics(_cmd(1, drop=np.ones(1, bool)), sim.swarm)
    assert sim.swarm.carrying.tolist() == [-1] and sim.pucks.on_floor.all()
    assert sim.pucks.positions()[0, 0] == pytest.approx(x + sim.model.radius + 0.023, abs=1e-3)


def test_pick_ignores_pucks_behind_and_out_of_reach():
    sim = _carry_sim([(0.0, 0.0)], [0.0], [{"kind": "puck", "center": (-0.09, 0.0)},
                                           {"kind": "puck", "center": (0.2, 0.0)}])
    sim.pucks.after_physics(_cmd(1, pick=np.ones(1, bool)), sim.swarm)
    assert sim.swarm.carrying.tolist() == [-1] and sim.pucks.on_floor.all()


def test_two_robots_on_one_puck_only_one_gets_it():
    sim = _carry_sim([(-0.085, 0.0), (0.085, 0.0)], [0.0, math.pi], [{"kind": "puck", "center": (0.0, 0.0)}])
    sim.pucks.after_physics(_cmd(2, pick=np.ones(2, bool)), sim.swarm)
    assert sorted(sim.swarm.carrying.tolist()) == [-1, 0]


def test_drop_into_a_wall_is_refused():
    sim = _carry_sim([(0.876, 0.0)], [0.0], [{"kind": "puck", "center": (0.7, 0.3)}])  # body 1 mm off the wall
    sim.swarm.carrying[:] = 0
    sim.pucks.on_floor[0] = False
    sim.pucks.after_physics(_cmd(1, drop=np.ones(1, bool)), sim.swarm)
    assert sim.swarm.carrying.tolist() == [0]


def test_random_picks_and_drops_conserve_pucks():
    rng = np.random.default_rng(4)
    spec = WorldSpec.model_validate({
        "arena": {"width": 1.0, "height": 1.0, "corner_radius": 0.1, "wall_thickness": 0.05}, "robot_model": "srv1",
        "robots": 8,
        "gripper": {"kind": "carry"}, "ir_sees_pucks": False, "puck_sets": [{"count": 60, "colour": 0},
                                                                            {"count": 20, "colour": 1}]})
    sim = wheels_sim(spec, 0.1, 0.12, substeps=2)
    picked = 0
    for _ in range(400):
        sim.step()
        before = int((sim.swarm.carrying >= 0).sum())
        sim.pucks.after_physics(_cmd(8, pick=rng.random(8) < 0.3, drop=rng.random(8) < 0.1), sim.swarm)
        picked += max(0, int((sim.swarm.carrying >= 0).sum()) - before)
        carried = sim.swarm.carrying[sim.swarm.carrying >= 0]
        assert len(set(carried.tolist())) == len(carried)  # no puck in two grippers
        assert sim.pucks.on_floor.sum() + len(carried) == 80
        assert not sim.pucks.on_floor[carried].any()
        pos = sim.pucks.positions()[sim.pucks.on_floor]
        # no floor puck leaves the arena (a carried one rides ahead); robots driven into the walls at full
        # force press pucks up to ~14 mm into them, hence the puck presets' 5 cm walls
        assert np.abs(pos).max() < 0.5 - 0.02 + 0.02
    assert picked > 20
    assert np.bincount(sim.pucks.types).tolist() == [60, 20]


def test_robots_that_do_not_push_pucks_pass_over_them():
    sim = _carry_sim([(-0.3, 0.0)], [0.0], [{"kind": "puck", "center": (0.0, 0.0)}], push=False)
    sim.params = sim.validate_params({"left": 0.1, "right": 0.1})
    for _ in range(60):
        sim.step()
    assert sim.swarm.pos[0, 0] > 0.2
    assert sim.pucks.positions()[0] == pytest.approx([0.0, 0.0], abs=1e-6)


def test_ir_ignores_low_pucks_when_told_and_carried_pucks_always():
    objs = [{"kind": "puck", "center": (0.09, 0.0)}]
    low = world([(0.0, 0.0)], [0.0], model="srv1", objects=objs, ir_sees_pucks=False)
    assert wheels_sim(low, 0, 0).observe().ir[0].max() < 0.06  # noise only
    sim = _carry_sim([(0.0, 0.0)], [0.0], objs)
    sim.pucks.after_physics(_cmd(1, pick=np.ones(1, bool)), sim.swarm)
    assert sim.pucks.positions()[0, 0] == pytest.approx(0.078)
    seen = wheels_sim(world([(0.0, 0.0)], [0.0], model="srv1", objects=objs), 0, 0).observe().ir[0, 0]
    assert seen > 0.3


def _view(robot, heading, pucks, types=None, cam=None, occluders=None):
    pucks = np.asarray(pucks, float)
    return camera.view(np.asarray([robot], float), np.asarray([heading]), np.ones(1, bool), np.arange(len(pucks)),
                       pucks, np.asarray(types if types is not None else [0] * len(pucks)),
                       cam or Camera(fov=math.radians(120), range=0.6), occluders)


def test_camera_sees_what_is_in_its_cone_and_not_behind_or_beyond():
    v = _view((0, 0), 0.0, [(0.3, 0.0), (0.3, 0.3), (0.2, 0.5), (-0.3, 0.0), (0.7, 0.0), (0.0, 0.3)])
    assert sorted(v.j.tolist()) == [0, 1]  # 45 deg is in a 120 deg cone; 68 deg, behind, too far, 90 deg are not
    k = v.j.tolist().index(1)
    assert v.bearing[k] == pytest.approx(math.pi / 4) and v.d[k] == pytest.approx(math.hypot(0.3, 0.3))
    turned = _view((0, 0), math.pi, [(0.3, 0.0), (-0.3, 0.0)])
    assert turned.j.tolist() == [1] and turned.bearing[0] == pytest.approx(0.0, abs=1e-9)


def test_camera_does_not_see_through_walls():
    wall = np.array([[0.15, -1.0, 0.15, 1.0]])
    assert _view((0, 0), 0.0, [(0.3, 0.0), (0.1, 0.0)], occluders=wall).j.tolist() == [1]


def test_local_map_clusters_transitively_by_type_per_robot():
    pucks = [(0.3, 0.0), (0.35, 0.0), (0.40, 0.0), (0.45, 0.0), (0.3, 0.2), (0.3, -0.2)]
    types = [0, 0, 0, 1, 0, 1]
    v = _view((0, 0), 0.0, pucks, types)
    lm = camera.local_map(v, 1, len(pucks), 0.06)
    got = sorted((int(t), int(s)) for t, s in zip(lm.type, lm.size, strict=True))
    assert got == [(0, 1), (0, 3), (1, 1), (1, 1)]  # the chain of three reds; the green at its end is apart
    big = int(np.argmax(lm.size))
    assert lm.nearest[big] == 0 and lm.centroid[big] == pytest.approx([0.35, 0.0])
    # a second robot that sees only part of the chain clusters only what it sees
    pos = np.array([[0.0, 0.0], [0.375, 0.3]])
    v2 = camera.view(pos, np.array([0.0, -math.pi / 2]), np.ones(2, bool), np.arange(6), np.asarray(pucks),
                     np.asarray(types), Camera(fov=math.radians(60), range=0.33))
    lm2 = camera.local_map(v2, 2, 6, 0.06)
    assert set(lm2.robot.tolist()) == {0, 1}


def test_percentage_completion_and_segregation():
    pos = np.array([[0, 0], [0.05, 0], [0.1, 0], [1, 1], [1, 1.05], [2, 2]], float)
    types = np.array([0, 0, 0, 1, 1, 0])
    pc = puck_metrics.percentage_completion(pos, types, 0.06, np.array([4, 2]))
    assert pc == pytest.approx(100 * (3 / 4 + 2 / 2) / 2)
    assert puck_metrics.same_type_neighbour_fraction(pos[:5], types[:5], k=1) == 1.0
    mixed = np.array([0, 1, 0, 1, 0])
    line = np.array([[0.05 * i, 0] for i in range(5)], float)
    assert puck_metrics.same_type_neighbour_fraction(line, mixed, k=2) < 0.5


def test_drop_goes_beside_a_puck_already_in_front_not_onto_it():
    sim = _carry_sim([(0.0, 0.0)], [0.0], [{"kind": "puck", "center": (0.5, 0.5)},
                                           {"kind": "puck", "center": (0.081, 0.0)}])
    sim.swarm.carrying[:] = 0
    sim.pucks.on_floor[0] = False
    sim.pucks.after_physics(_cmd(1, drop=np.ones(1, bool)), sim.swarm)
    assert sim.swarm.carrying.tolist() == [-1]
    p = sim.pucks.positions()
    assert np.hypot(*(p[0] - p[1])) >= 0.04
    assert np.hypot(*p[0]) == pytest.approx(0.081, abs=1e-6)  # at the body's front, turned to the side


def test_a_puck_whose_carrier_is_gone_goes_back_on_the_floor():
    sim = _carry_sim([(0.0, 0.0), (0.5, 0.5)], [0.0, 0.0], [{"kind": "puck", "center": (0.09, 0.0)}])
    sim.pucks.after_physics(_cmd(2, pick=np.array([True, False])), sim.swarm)
    assert sim.swarm.carrying.tolist() == [0, -1]
    where = sim.pucks.positions()[0].copy()
    sim.swarm.carrying[0] = -1  # as if robot 0 had been taken out of the arena with its row
    sim.pucks.after_physics(_cmd(2), sim.swarm)
    assert sim.pucks.on_floor.all()
    assert sim.pucks.positions()[0] == pytest.approx(where)
    assert sim.pucks.floor()[0].tolist() == [0]
