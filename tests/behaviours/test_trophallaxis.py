"""Trophallaxis (001 Sec. 12.5): the eq. 12.4 exchange conserves nectar, the
update on a hand example, walls block the exchange, pickup and drop, sticky
slow-down, eq. 12.6, hop counts, faulty robots, fields."""

import math

import numpy as np
import pytest

from app.behaviours.base import BLUE, RED
from app.behaviours.trophallaxis import (
    Trophallaxis,
    TrophallaxisParams,
    adaptive_consumption,
    best_neighbour,
    exchange,
    hop_update,
    nectar_update,
)
from app.sim.commands import SetParams
from app.sim.sensors import Pairs
from app.sim.simulation import Simulation
from tests.helpers import world


def _pairs(edges):
    e = np.asarray(edges, dtype=np.intp).reshape(-1, 2)
    i = np.concatenate([e[:, 0], e[:, 1]])
    j = np.concatenate([e[:, 1], e[:, 0]])
    return Pairs(i=i, j=j, d=np.ones(len(i)), bearing=np.zeros(len(i)))


def _sim(positions, headings=None, size=0.6, **kw):
    params = kw.pop("params", {})
    spec = world(positions, headings, size=size, model="jasmine", **kw)
    return Simulation(spec, Trophallaxis(), TrophallaxisParams(**params), seed=0, dt=0.1, substeps=2,
                      metrics_every=10)


def test_update_on_a_hand_example():
    # a line 0 - 1 - 2; degrees 1, 2, 1: pair weights min(D, 1/3) = D = 0.1
    x = np.array([10.0, 0.0, 4.0])
    new, dx = nectar_update(x, np.full(3, 0.1), np.array([0.0, 0.0, 2.0]), _pairs([(0, 1), (1, 2)]), 0.1)
    np.testing.assert_allclose(dx, [-1.0, 1.4, -0.4])
    np.testing.assert_allclose(new, [8.0, 1.4, 5.2])  # (1 - c) x + a + D sum (x_k - x_j)


def test_richer_robot_donates_a_fraction_of_the_difference_capped_for_stability():
    # D = 0.5 would overshoot at robot 1 (two neighbours): the pair weight is 1 / (1 + 2)
    dx = exchange(np.array([9.0, 0.0, 0.0]), _pairs([(0, 1), (1, 2)]), 0.5, 3)
    np.testing.assert_allclose(dx, [-3.0, 3.0, 0.0])
    dx = exchange(np.array([9.0, 1.0]), _pairs([(0, 1)]), 0.25, 2)
    np.testing.assert_allclose(dx, [-2.0, 2.0])


def test_exchange_conserves_nectar_over_random_sparse_pairs():
    rng = np.random.default_rng(3)
    n = 500
    e = rng.integers(0, n, (3000, 2))
    e = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0)
    x = rng.exponential(50.0, (n, 2))
    pairs = _pairs(e)
    dx = exchange(x, pairs, np.array([0.3, 0.1]), n)
    assert np.abs(dx.sum(axis=0)).max() < 1e-9 * x.sum()
    assert np.abs(dx).sum() > 1.0  # it did move nectar
    new, _ = nectar_update(x, np.zeros((n, 2)), np.zeros((n, 2)), pairs, 0.3)
    np.testing.assert_allclose(new.sum(axis=0), x.sum(axis=0), rtol=1e-12)
    assert new.min() >= 0.0  # the cap keeps every value between its neighbours' (no overshoot)


def test_exchange_conserves_in_a_running_swarm_with_consumption_and_addition_off():
    rng = np.random.default_rng(0)
    pos = [(float(a), float(b)) for a, b in rng.uniform(-0.2, 0.2, (40, 2))]
    pos = [p for k, p in enumerate(pos) if all(math.dist(p, q) > 0.035 for q in pos[:k])]
    sim = _sim(pos, params=dict(c1=0.0, c2=0.0, a1=0.0, a2=0.0, D1=0.3, D2=0.3))
    sim.mem.x = rng.exponential(10.0, (len(pos), 2))
    total = sim.mem.x.sum(axis=0).copy()
    spread = sim.mem.x.std(axis=0)
    sim.run(100)
    np.testing.assert_allclose(sim.mem.x.sum(axis=0), total, rtol=1e-12)
    assert np.all(sim.mem.x.std(axis=0) < 0.5 * spread)  # it mixed
    assert sim.metrics()["exchange_error"] < 1e-9


@pytest.mark.parametrize("wall, heard", [(False, True), (True, False)])
def test_walls_block_the_exchange(wall, heard):
    barriers = [{"id": "w", "start": (0.0, -0.2), "end": (0.0, 0.2)}] if wall else []
    # robot 0 has a false-positive dirt sensor: it adds a_1 every step
    sim = _sim([(-0.03, 0.0), (0.03, 0.0)], [math.pi, 0.0], barriers=barriers,
               params=dict(false_positive_id=0, speed=0.05, motion_noise=0.0, p_turn=0.0))
    sim.run(5)
    assert sim.mem.x[0, 0] > 1.0
    assert bool(sim.mem.x[1, 0] > 0.1) is heard
    if wall:
        assert sim.mem.x[1, 0] == 0.0


def test_pick_up_on_dirt_and_drop_on_the_dump_with_leds():
    zones = [{"kind": "dirt", "center": (-0.1, 0.0), "radius": 0.03},
             {"kind": "dump", "center": (0.1, 0.0), "radius": 0.03}]
    sim = _sim([(-0.1, 0.0)], [0.0], zones=zones, params=dict(dirt_particles=3, motion_noise=0.0, p_turn=0.0))
    sim.step()
    assert sim.mem.loaded[0] and sim.metrics()["dirt_remaining"] == 2.0
    sim.step()
    assert sim.swarm.led[0].tolist() == list(BLUE)
    sim2 = _sim([(0.1, 0.0)], [0.0], zones=zones, params=dict(dirt_particles=3))
    sim2.mem.loaded[:] = True
    sim2.step()
    m = sim2.metrics()
    assert not sim2.mem.loaded[0] and m["dirt_delivered"] == 1.0 and m["delivered_dump_0"] == 1.0
    sim2.step()
    assert sim2.swarm.led[0].tolist() == list(RED)
    assert sim2.mem.x[0, 1] > 0.5  # a_2 added on the dump


def test_a_dirt_zone_gives_no_more_particles_than_it_holds():
    zones = [{"kind": "dirt", "center": (0.0, 0.0), "radius": 0.08}]
    pos = [(-0.04, 0.0), (0.0, 0.0), (0.04, 0.0), (0.0, 0.04)]
    sim = _sim(pos, zones=zones, params=dict(dirt_particles=2))
    sim.step()
    assert sim.mem.loaded.sum() == 2 and sim.metrics()["dirt_remaining"] == 0.0
    sim.step()
    assert sim.mem.x[:, 0].max() < 1.5  # an empty dirt zone adds no more a_1


def test_sticky_zones_slow_robots_down():
    sticky = [{"kind": "sticky", "shape": "rect", "center": (0.0, 0.1), "size": (0.5, 0.1)}]
    sim = _sim([(0.0, 0.1), (0.0, -0.1)], [0.0, 0.0], zones=sticky,
               params=dict(sticky_speed=0.2, motion_noise=0.0, p_turn=0.0))
    sim.step()
    start = sim.swarm.pos.copy()
    sim.run(10)
    d = np.linalg.norm(sim.swarm.pos - start, axis=1)
    assert d[0] < 0.3 * d[1] and d[1] > 0.05


def test_adaptive_consumption_eq_12_6():
    c = adaptive_consumption(0.01, 10.0, np.array([0.0, 0.05, 0.1, 0.2]), 0.1)
    np.testing.assert_allclose(c, [0.11, 0.06, 0.01, 0.01])
    np.testing.assert_allclose(adaptive_consumption(0.01, 0.0, np.array([0.0]), 0.1), [0.01])


def test_hop_counts_and_best_neighbour():
    # a line 0 - 1 - 2 - 3, robot 0 on the target
    pairs = _pairs([(0, 1), (1, 2), (2, 3)])
    h = np.full((4, 1), 99.0)
    src = np.array([[True], [False], [False], [False]])
    for _ in range(4):
        h = hop_update(h, pairs, src, 99)
    assert h[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]
    assert hop_update(np.zeros((2, 1)), _pairs(np.zeros((0, 2))), np.zeros((2, 1), bool), 7)[:, 0].tolist() == [7, 7]
    value = np.array([5.0, 1.0, 3.0, 2.0, 0.5, 9.0])  # per directed pair (i = 0, 1, 2, 1, 2, 3)
    best = best_neighbour(pairs, value, 5)
    assert best.tolist() == [0, 3, 2, 5, -1]


def test_a_liar_reports_its_high_value_and_false_positives_add_dirt_nectar():
    sim = _sim([(-0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)], params=dict(liar_id=1, liar_value=500.0,
                                                                       false_positive_fraction=0.34))
    sim.run(3)
    assert sim.mem.x[1].tolist() == [500.0, 500.0]
    assert sim.mem.x[0, 0] > 2.0 and sim.mem.x[2, 0] == 0.0  # robot 0 (lowest id) has the false positive
    sim.apply_now(SetParams({"liar_id": -1}))
    sim.run(3)
    assert sim.mem.x[1, 0] < 500.0  # no longer lying: it consumes


def test_fields_are_grids_over_the_arena_and_the_x2_map_peaks_at_the_dump():
    zones = [{"kind": "dump", "center": (0.2, 0.2), "radius": 0.05}]
    pos = [(0.2, 0.2), (0.14, 0.2), (0.08, 0.2), (-0.2, -0.2)]
    sim = _sim(pos, zones=zones, params=dict(speed=0.05))
    sim.run(20)
    f = sim.fields()
    for name in ("x1_map", "x2_map", "loaded_density", "unloaded_density"):
        assert f[name].ndim == 2
    g = f["x2_map"]
    ny, nx = g.shape
    assert g[int(0.9 * ny), int(0.9 * nx)] > 0 and g[int(0.1 * ny), int(0.1 * nx)] == 0.0
    assert np.unravel_index(np.argmax(g), g.shape)[1] > nx // 2
    sim.params = TrophallaxisParams(mode="hop_count", speed=0.05)
    sim.run(60)  # the map is recomputed after map_interval steps
    f = sim.fields()
    assert "hop2_map" in f and f["hop2_map"].min() == 0.0
