"""Unit checks of the puck behaviours: BHD's switch and avoidance, the
Deneubourg pick/drop rule, ProbSeek's pick-up and deposit, CacheCons'
cache memory and homing."""

import math

import numpy as np
import pytest

from app.behaviours.bhd import AVOID, BACKUP, BHD, BHDParams
from app.behaviours.cachecons import CacheCons, CacheConsParams, update_caches
from app.behaviours.deneubourg import Deneubourg, DeneubourgParams
from app.behaviours.probseek import ProbSeek, ProbSeekParams
from app.sim.camera import LocalMap
from app.sim.interface import Observation
from app.sim.models import get_model
from app.sim.simulation import Simulation
from app.sim.spec import WorldSpec
from tests.sim.test_pucks import _line_of_pucks


def _world(positions, headings, objects, gripper, camera=None, size=1.87):
    return WorldSpec.model_validate({
        "arena": {"width": size, "height": size, "wall_thickness": 0.05}, "robot_model": "srv1",
        "robots": len(positions), "ir_sees_pucks": False, "gripper": gripper, "camera": camera, "objects": objects,
        "placement": {"mode": "positions", "positions": positions, "headings": headings}})


def _sim(spec, behaviour, params, seed=0):
    return Simulation(spec, behaviour, params, seed=seed, dt=0.1, substeps=2, metrics_every=50)


@pytest.mark.parametrize("k, trips", [(2, False), (3, True)])
def test_bhd_backs_off_from_three_pucks_not_two_and_leaves_them(k, trips):
    spec = _world([(-0.6, 0.0)], [0.0], _line_of_pucks(-0.6, k), {"kind": "scoop"})
    sim = _sim(spec, BHD(), BHDParams())
    states = []
    for _ in range(60):
        sim.step()
        states.append(int(sim.mem.state[0]))
    assert (BACKUP in states) is trips
    assert (sim.mem.deposits > 0) is trips
    if trips:
        front = sim.swarm.pos[0] + 0.082 * np.array([math.cos(sim.swarm.heading[0]), math.sin(sim.swarm.heading[0])])
        assert np.hypot(*(sim.pucks.positions() - front).T).min() > 0.03  # the pucks stayed behind
        assert sim.metrics()["completion_pct"] == pytest.approx(100.0)  # one cluster of k


def test_bhd_turns_away_from_a_wall_and_does_not_stick():
    spec = _world([(0.7, 0.0)], [0.0], [], {"kind": "scoop"})
    sim = _sim(spec, BHD(), BHDParams())
    seen = set()
    for _ in range(400):
        sim.step()
        seen.add(int(sim.mem.state[0]))
        assert sim.swarm.pos[0, 0] < 0.935 - sim.model.radius + 0.005
    assert AVOID in seen
    assert sim.swarm.travelled[0] > 2.0  # kept driving: not jammed against the wall
    sim.step()
    if sim.mem.state[0] == AVOID:
        assert sim.swarm.led[0].tolist() == [255, 200, 0]


def _obs(n, contact_type, carrying):
    m = get_model("srv1")
    return Observation(step=0, time=0.0, dt=0.1, model=m, pos=np.zeros((n, 2)), heading=np.zeros(n),
                       alive=np.ones(n, bool), ir=np.zeros((n, len(m.ir_angles))),
                       puck_contact=np.where(contact_type >= 0, 0, -1), puck_contact_type=contact_type,
                       carrying=carrying)


def test_deneubourg_pick_and_drop_follow_the_equations_per_type():
    n = 20000
    params = DeneubourgParams(memory_steps=50)
    beh = Deneubourg()
    rng = np.random.default_rng(1)
    # unladen on a type-0 item, 25 of 50 remembered steps met type 0 (+ this one): f = 26/50
    mem = beh.init(n, params, rng)
    mem.met[:, :25] = 0
    mem.cursor = 25
    cmd = beh.step(_obs(n, np.zeros(n, np.int64), np.full(n, -1)), mem, params, rng)
    f = 26 / 50
    p = (params.k1 / (params.k1 + f)) ** 2
    assert cmd.pick.mean() == pytest.approx(p, abs=4 * math.sqrt(p / n))
    assert not cmd.drop.any()
    # laden with type 1, half of memory met type 1: f = 25/50
    mem = beh.init(n, params, rng)
    mem.met[:, :25] = 1
    mem.cursor = 25
    cmd = beh.step(_obs(n, np.full(n, -1), np.ones(n, np.int64)), mem, params, rng)
    p = (0.5 / (params.k2 + 0.5)) ** 2
    assert cmd.drop.mean() == pytest.approx(p, abs=4 * math.sqrt(p / n))
    assert not cmd.pick.any()
    # sorting: f counts only the carried type; memory full of type 0 never drops a type-1 puck
    mem = beh.init(n, params, rng)
    mem.met[:] = 0
    cmd = beh.step(_obs(n, np.full(n, -1), np.ones(n, np.int64)), mem, params, rng)
    assert not cmd.drop.any()
    # a lone item (nothing else met) is picked with (k1 / (k1 + 1/50))^2
    mem = beh.init(n, params, rng)
    cmd = beh.step(_obs(n, np.zeros(n, np.int64), np.full(n, -1)), mem, params, rng)
    p = (params.k1 / (params.k1 + 1 / 50)) ** 2
    assert cmd.pick.mean() == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / n))


CAMERA = {"fov": 2.1, "range": 0.6}
# a cluster of three 75 cm ahead, a lone puck on the way
CLUSTER_AND_LONE = [{"kind": "puck", "center": (0.75, -0.05)}, {"kind": "puck", "center": (0.75, 0.0)},
                    {"kind": "puck", "center": (0.75, 0.05)}, {"kind": "puck", "center": (0.3, 0.05)}]


def test_probseek_takes_the_lone_puck_to_the_cluster():
    spec = _world([(0.0, 0.0)], [0.0], CLUSTER_AND_LONE, {"kind": "carry"}, CAMERA)
    sim = _sim(spec, ProbSeek(), ProbSeekParams(K1=100.0, K2=0.01))  # accept every candidate
    assert sim.metrics()["largest_cluster"] == 3
    picked = False
    for _ in range(600):
        sim.step()
        picked |= bool(sim.swarm.carrying[0] == 3)
        if picked and sim.swarm.carrying[0] < 0 and sim.metrics()["largest_cluster"] == 4:
            break
    assert picked
    m = sim.metrics()
    assert m["largest_cluster"] == 4 and m["completion_pct"] == 100.0 and m["deposits"] >= 1


def test_probseek_rejects_with_the_rule_a_big_cluster_is_not_a_pick_up_target():
    spec = _world([(0.0, 0.0)], [0.0], CLUSTER_AND_LONE[:3], {"kind": "carry"}, CAMERA)
    sim = _sim(spec, ProbSeek(), ProbSeekParams(K1=1e-3))  # p_pick(3) ~ 1e-7
    for _ in range(200):
        sim.step()
        assert sim.mem.state[0] != 1  # never PU_TARGET


def _lm(robot, type_, size, centroid):
    k = len(robot)
    return LocalMap(label=np.zeros(0, np.int64), robot=np.asarray(robot), type=np.asarray(type_),
                    size=np.asarray(size), centroid=np.asarray(centroid, float), nearest=np.arange(k),
                    nearest_d=np.ones(k), nearest_bearing=np.zeros(k))


def test_cache_memory_keeps_the_largest_and_caches_of_types_stay_apart():
    p = CacheConsParams()
    cache = np.zeros((2, 16, 2))
    size = np.zeros((2, 16), np.int64)
    update_caches(_lm([0, 0, 1], [0, 1, 0], [3, 2, 5], [(1, 0), (-1, 0), (0, 1)]), cache, size, p)
    assert size[0, :2].tolist() == [3, 2] and cache[0, 0].tolist() == [1, 0] and size[1, 0] == 5
    # smaller type-0 cluster elsewhere: m_0 = max(m_0, 2) keeps the cache
    update_caches(_lm([0], [0], [2], [(0, -1)]), cache, size, p)
    assert size[0, 0] == 3 and cache[0, 0].tolist() == [1, 0]
    # its own cache cluster seen again, grown: the point follows its centroid
    update_caches(_lm([0], [0], [4], [(1.05, 0)]), cache, size, p)
    assert size[0, 0] == 4 and cache[0, 0].tolist() == [1.05, 0]
    # a type-1 cluster larger than m_1 but 30 cm from the larger type-0 cache: rejected
    update_caches(_lm([0], [1], [3], [(1.05, 0.3)]), cache, size, p)
    assert size[0, 1] == 2 and cache[0, 1].tolist() == [-1, 0]
    # larger than that type-0 cache: it replaces it
    update_caches(_lm([0], [1], [6], [(1.05, 0.3)]), cache, size, p)
    assert size[0, 1] == 6 and size[0, 0] == 0


def test_cachecons_carrier_homes_to_its_cache_and_deposits_there():
    spec = _world([(0.5, 0.0)], [0.0], [{"kind": "puck", "center": (-0.5, 0.0)},
                                        {"kind": "puck", "center": (-0.5, 0.05)}], {"kind": "carry"}, CAMERA)
    sim = _sim(spec, CacheCons(), CacheConsParams())
    sim.mem.cache[0, 0] = (-0.5, 0.0)
    sim.mem.size[0, 0] = 1
    sim.swarm.carrying[0] = 1
    sim.pucks.on_floor[1] = False
    sim.pucks._shapes[1].filter = __import__("app.sim.pucks", fromlist=["CARRIED"]).CARRIED
    for _ in range(300):
        sim.step()
        if sim.swarm.carrying[0] < 0:
            break
    assert sim.swarm.carrying[0] < 0
    pos = sim.pucks.positions()
    assert np.hypot(*(pos[1] - pos[0])) < 0.07  # dropped against the cache's puck
    assert sim.metrics()["largest_cluster"] == 2
