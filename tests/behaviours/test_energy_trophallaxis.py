"""Energy trophallaxis (001 Sec. 12.5.8): transfers conserve energy and go
from richer to poorer, the swarm's energy changes by exactly charged minus
consumed, charging and working, the honest blinking LED, navigation by blink
frequency, the liar who cannot lie, the station tracer, fields and bad input."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from app.behaviours.base import BLUE, GREEN, OFF, RED, YELLOW
from app.behaviours.energy_trophallaxis import (
    EnergyTrophallaxis,
    EnergyTrophallaxisParams,
    axis_position,
    blink_frequency,
    trail_contrast,
    transfer,
)
from app.sim.commands import AddRobots, SetParams
from app.sim.fields import DensityGrid
from app.sim.sensors import Pairs
from app.sim.simulation import Simulation
from tests.helpers import world

DOCK = {"kind": "dock", "center": (-0.2, -0.2), "radius": 0.05}
WORK = {"kind": "work", "center": (0.2, 0.2), "radius": 0.06}


def _pairs(edges):
    e = np.asarray(edges, dtype=np.intp).reshape(-1, 2)
    i = np.concatenate([e[:, 0], e[:, 1]])
    j = np.concatenate([e[:, 1], e[:, 0]])
    return Pairs(i=i, j=j, d=np.full(len(i), 0.03), bearing=np.zeros(len(i)))


def _sim(positions, headings=None, size=0.6, energy=None, seed=0, **kw):
    params = kw.pop("params", {})
    spec = world(positions, headings, size=size, model="jasmine", **kw)
    sim = Simulation(spec, EnergyTrophallaxis(), EnergyTrophallaxisParams(**params), seed=seed, dt=0.1,
                     substeps=2, metrics_every=10)
    if energy is not None:
        sim.mem.energy = np.asarray(energy, dtype=float)
        sim.mem.shown = sim.mem.energy.copy()
        sim.mem.seeking = sim.mem.energy < sim.params.theta_recharge
    return sim


def _scatter(n, rng, half=0.2, gap=0.035):
    pos = []
    while len(pos) < n:
        p = tuple(float(v) for v in rng.uniform(-half, half, 2))
        if all(math.dist(p, q) > gap for q in pos):
            pos.append(p)
    return pos


def test_transfer_on_a_hand_example_carries_station_energy_in_proportion():
    # a line 0 - 1 - 2; degrees 1, 2, 1: pair weights min(D, 1/3) = D = 0.1
    e = np.array([10.0, 0.0, 4.0])
    q = np.array([10.0, 0.0, 0.0])  # robot 0's energy all came from a station, robot 2's none
    de, dq, moved = transfer(e, q, _pairs([(0, 1), (1, 2)]), 0.1)
    np.testing.assert_allclose(de, [-1.0, 1.4, -0.4])
    np.testing.assert_allclose(dq, [-1.0, 1.0, 0.0])  # robot 1 got 1.0 of station energy, 0.4 of other
    assert moved == pytest.approx(1.4)


def test_transfer_conserves_energy_gives_only_to_the_poorer_and_never_overshoots():
    rng = np.random.default_rng(3)
    n = 400
    e_ = rng.integers(0, n, (2500, 2))
    edges = np.unique(np.sort(e_[e_[:, 0] != e_[:, 1]], axis=1), axis=0)
    pairs = _pairs(edges)
    e = rng.uniform(0.0, 100.0, n)
    q = e * rng.uniform(0.0, 1.0, n)
    de, dq, moved = transfer(e, q, pairs, 0.5)
    assert abs(de.sum()) < 1e-9 * e.sum() and abs(dq.sum()) < 1e-9 * e.sum()
    assert moved > 100.0
    new = e + de
    assert new.min() >= e.min() - 1e-12 and new.max() <= e.max() + 1e-12
    # every robot ends between its own value and its neighbours' extremes: a convex mix, never past them
    nb_min = np.full(n, np.inf)
    nb_max = np.full(n, -np.inf)
    np.minimum.at(nb_min, pairs.i, e[pairs.j])
    np.maximum.at(nb_max, pairs.i, e[pairs.j])
    has = np.isfinite(nb_min)
    assert np.all(new[has] >= np.minimum(e, nb_min)[has] - 1e-9)
    assert np.all(new[has] <= np.maximum(e, nb_max)[has] + 1e-9)
    assert np.all(q + dq <= new + 1e-9) and np.all(q + dq >= -1e-9)  # the tracer stays within the energy


def test_the_swarms_energy_changes_by_exactly_charged_minus_consumed():
    rng = np.random.default_rng(1)
    pos = _scatter(40, rng)
    sim = _sim([*pos, (-0.2, -0.2), (0.2, 0.2)], zones=[DOCK, WORK], energy=rng.uniform(0, 100, 42),
               params=dict(D=0.3, transfer_range=0.06))
    last = None
    for _ in range(150):
        total = sim.mem.energy.sum()
        before = sim.metrics()
        sim.step()
        after = sim.metrics()
        charged = after["charged_total"] - before["charged_total"]
        delta = charged - (after["consumed_total"] - before["consumed_total"])
        assert sim.mem.energy.sum() - total == pytest.approx(delta, abs=1e-9)
        last = after
    assert last["charged_total"] > 10.0 and last["consumed_total"] > 10.0 and last["transferred_total"] > 50.0
    assert last["work_energy"] > 0.0
    assert last["conservation_error"] < 1e-9
    assert np.all(sim.mem.energy >= 0.0) and np.all(sim.mem.energy <= 100.0)
    np.testing.assert_allclose(sim.swarm.energy, sim.mem.energy)  # the core's column mirrors it


def test_charging_on_a_dock_and_working_on_the_working_site():
    sim = _sim([(-0.2, -0.2), (0.2, 0.2), (0.0, 0.25)], [0.0, 0.0, 0.0], zones=[DOCK, WORK],
               energy=[10.0, 80.0, 80.0], params=dict(motion_noise=0.0, p_turn=0.0))
    sim.step()  # robots learn which zone they are on after the first physics step
    start = sim.swarm.pos.copy()
    e0 = sim.mem.energy.copy()
    sim.run(10)
    p = sim.params
    assert sim.mem.energy[0] - e0[0] == pytest.approx(10 * (p.charge_power - p.consumption) * 0.1)
    assert sim.mem.energy[1] - e0[1] == pytest.approx(-10 * (p.consumption + p.work_power) * 0.1)
    assert sim.mem.energy[2] - e0[2] == pytest.approx(-10 * p.consumption * 0.1)
    moved = np.linalg.norm(sim.swarm.pos - start, axis=1)
    assert moved[0] < 1e-3 and moved[1] < 1e-3 and moved[2] > 0.05  # docked: charging, working
    assert sim.mem.visited.tolist() == [True, False, False]
    m = sim.metrics()
    assert m["work_energy"] == pytest.approx(11 * p.work_power * 0.1)
    assert m["charging_fraction"] == pytest.approx(1 / 3) and m["working_fraction"] == pytest.approx(1 / 3)
    colours = {tuple(c) for c in sim.swarm.led.tolist()}
    assert colours <= {BLUE, YELLOW, GREEN, OFF}


def test_charging_stops_at_capacity():
    sim = _sim([(-0.2, -0.2)], zones=[DOCK], energy=[99.5], params=dict(consumption=0.0))
    sim.run(5)
    assert sim.mem.energy[0] == pytest.approx(100.0) and sim.metrics()["charged_total"] == pytest.approx(0.5)


def test_the_led_blinks_at_a_frequency_that_rises_with_energy():
    energies = [0.0, 25.0, 50.0, 100.0]
    np.testing.assert_allclose(blink_frequency(np.array(energies), EnergyTrophallaxisParams()), [0, 0.5, 1.0, 2.0])
    pos = [(-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2), (0.2, 0.2)]  # far apart: no transfers
    sim = _sim(pos, energy=energies, params=dict(consumption=0.0, theta_recharge=0.0, recharge_margin=0.0,
                                                 speed=0.01))
    lit = []
    for _ in range(200):  # 20 s
        sim.step()
        lit.append(sim.swarm.led.any(axis=1))
    on = np.asarray(lit)
    cycles = (on[1:] & ~on[:-1]).sum(axis=0)  # switch-ons
    assert cycles[0] == 0 and not on[:, 0].any()  # empty: dark
    assert cycles[1:].tolist() == pytest.approx([10, 20, 40], abs=1)  # 0.5, 1, 2 Hz over 20 s
    assert {tuple(c) for c in sim.swarm.led[1:].tolist()} <= {GREEN, OFF}


def _choice(own, params=None):
    # robot 0 at the origin; a fast blinker (90) above, a slow one (5) below, seen but out of transfer range
    sim = _sim([(0.0, 0.0), (0.0, 0.07), (0.0, -0.07)], [0.0, 0.0, 0.0], energy=[own, 90.0, 5.0],
               params=dict(tau=1, motion_noise=0.0, p_turn=0.0, consumption=0.0, **(params or {})))
    before = float(sim.mem.goal[0])
    sim.step()
    return before, float(sim.mem.goal[0])


def test_hungry_robots_turn_toward_fast_blinkers_rich_ones_toward_slow():
    assert _choice(20.0)[1] == pytest.approx(math.pi / 2, abs=1e-9)  # below theta_recharge (30): the fast one
    assert _choice(60.0)[1] == pytest.approx(-math.pi / 2, abs=1e-9)  # rich: the slow one
    assert _choice(95.0)[1] == pytest.approx(-math.pi / 2, abs=1e-9)
    # 'absolute': a rich robot follows only blinkers below f(theta_recharge): 5 counts
    assert _choice(60.0, dict(follow="absolute"))[1] == pytest.approx(-math.pi / 2, abs=1e-9)
    before, after = _choice(20.0, dict(mode="random"))  # random walkers ignore the LEDs
    assert after == pytest.approx(before, abs=1e-9)


def test_absolute_following_ignores_blinkers_on_the_robots_own_side_of_theta():
    # rich robot 0 (60) sees only a robot at 40: slower than itself, but above theta_recharge (30)
    for follow, turns in (("relative", True), ("absolute", False)):
        sim = _sim([(0.0, 0.0), (0.0, 0.07)], [0.0, 0.0], energy=[60.0, 40.0],
                   params=dict(tau=1, motion_noise=0.0, p_turn=0.0, consumption=0.0, follow=follow))
        before = float(sim.mem.goal[0])
        sim.step()
        assert bool(sim.mem.goal[0] == pytest.approx(math.pi / 2, abs=1e-9)) is turns
        if not turns:
            assert sim.mem.goal[0] == pytest.approx(before, abs=1e-9)


def test_seeking_lasts_until_theta_plus_the_margin():
    sim = _sim([(-0.2, -0.2)], zones=[DOCK], energy=[25.0],
               params=dict(theta_recharge=30.0, recharge_margin=20.0, charge_power=10.0, consumption=0.0))
    seeking = []
    for _ in range(30):
        sim.step()
        seeking.append(bool(sim.mem.seeking[0]))
    e_at = 25.0 + np.arange(1, 31) * 1.0
    np.testing.assert_array_equal(seeking, e_at < 50.0)  # still seeking above 30, until 50


def test_poorer_robots_drive_slower_and_an_empty_one_stands_still():
    pos = [(-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2)]
    sim = _sim(pos, [0.0, math.pi / 2, 0.0], energy=[100.0, 20.0, 0.0], params=dict(motion_noise=0.0, p_turn=0.0))
    sim.step()
    start = sim.swarm.pos.copy()
    sim.run(10)
    d = np.linalg.norm(sim.swarm.pos - start, axis=1)
    assert d[0] > 1.5 * d[1] > 0.0 and d[2] == pytest.approx(0.0, abs=1e-4)
    assert sim.metrics()["depleted_fraction"] == pytest.approx(1 / 3)


def test_a_liar_cannot_claim_under_the_honest_signal_and_can_on_a_software_led():
    rng = np.random.default_rng(5)
    pos = _scatter(30, rng)
    runs = {}
    for name, params in {"plain": {}, "liar": dict(liar_id=0), "claimed": dict(liar_id=0, signal="claimed")}.items():
        sim = _sim([*pos, (-0.2, -0.2)], zones=[DOCK, WORK], energy=np.linspace(5, 95, 31), params=params)
        sim.run(120)
        runs[name] = sim
    honest, plain, claimed = runs["liar"], runs["plain"], runs["claimed"]
    np.testing.assert_array_equal(honest.mem.shown, honest.mem.energy)  # what it shows is what it holds
    assert honest.metrics()["liar_claim_error"] == 0.0
    assert honest.recorder.series() == plain.recorder.series()  # the setting changes nothing at all
    assert claimed.mem.shown[0] == 100.0 and claimed.mem.energy[0] < 100.0
    assert claimed.metrics()["liar_claim_error"] > 0.0
    assert claimed.recorder.series() != plain.recorder.series()
    claimed.apply_now(SetParams({"signal": "honest"}))
    claimed.step()
    assert claimed.mem.shown[0] == claimed.mem.energy[0]


def test_station_energy_reaches_the_work_through_a_robot_that_never_charged():
    # a chain: robot 0 charging on the dock, robot 1 between, robot 2 working; 4 cm apart, transfer range 4.5 cm
    zones = [{"kind": "dock", "center": (0.0, 0.0), "radius": 0.02},
             {"kind": "work", "center": (0.08, 0.0), "radius": 0.02}]
    sim = _sim([(0.0, 0.0), (0.04, 0.0), (0.08, 0.0)], [0.0, math.pi / 2, 0.0], zones=zones,
               energy=[50.0, 50.0, 50.0], params=dict(speed=0.005, motion_noise=0.0, p_turn=0.0, theta_recharge=10.0))
    sim.run(200)
    m = sim.metrics()
    assert sim.mem.visited.tolist() == [True, False, False]
    assert sim.mem.q[2] > 1.0  # robot 2 holds station energy, passed on by robot 1
    assert m["work_from_station_never_charged"] > 5.0 and m["never_charged_work_share"] == pytest.approx(1.0)
    no_transfer = _sim([(0.0, 0.0), (0.04, 0.0), (0.08, 0.0)], [0.0, math.pi / 2, 0.0], zones=zones,
                       energy=[50.0, 50.0, 50.0],
                       params=dict(speed=0.005, motion_noise=0.0, p_turn=0.0, theta_recharge=10.0, D=0.0))
    no_transfer.run(200)
    assert no_transfer.metrics()["work_from_station"] == 0.0


def test_params_reject_energies_beyond_the_capacity_naming_the_field():
    for name in ("theta_recharge", "E0", "liar_energy"):
        with pytest.raises(ValidationError, match=name):
            EnergyTrophallaxisParams(**{name: 150.0})
    with pytest.raises(ValidationError, match="E_max"):
        EnergyTrophallaxisParams(E_max=-1.0)
    assert EnergyTrophallaxisParams(theta_recharge=95.0, recharge_margin=20.0).theta_full == 100.0


def test_fields_are_cumulative_grids_and_trail_contrast_reads_the_corridor():
    sim = _sim([(-0.2, -0.2), (0.0, 0.0), (0.2, 0.2)], zones=[DOCK, WORK])
    sim.run(10)
    f = sim.fields()
    for name in ("trail_density", "rich_density", "hungry_density", "robot_density"):
        assert f[name].ndim == 2 and f[name].shape == f["robot_density"].shape
    assert f["trail_density"].sum() == pytest.approx(1.0)
    assert axis_position(sim, np.array([[-0.2, -0.2], [0.1, 0.1], [0.2, 0.2]])) == pytest.approx(0.75)
    assert axis_position(sim, np.zeros((0, 2))) == 0.0
    grid = DensityGrid(sim.half_size)
    assert trail_contrast(sim, grid, 0.15) == 0.0  # nothing counted yet
    side = np.linspace(-0.2975, 0.2975, 120)  # 10 x 10 points in every 5 cm cell
    grid.add(np.stack(np.meshgrid(side, side), -1).reshape(-1, 2))
    assert trail_contrast(sim, grid, 0.15) == pytest.approx(1.0)  # spread evenly
    diagonal = np.linspace(-0.15, 0.15, 50)
    grid.add(np.repeat(np.stack([diagonal, diagonal], 1), 100, axis=0))
    assert trail_contrast(sim, grid, 0.15) > 2.0  # robots on the station-work line


def test_robots_added_later_start_with_E0_and_a_seeking_robot_shows_red():
    sim = _sim([(0.0, 0.0)], energy=[10.0], params=dict(E0=42.0, speed=0.01))
    sim.apply_now(AddRobots(count=2))
    assert sim.mem.energy.tolist() == [10.0, 42.0, 42.0] and sim.mem.seeking.tolist() == [True, False, False]
    colours = set()
    for _ in range(20):
        sim.step()
        colours.add(tuple(sim.swarm.led[0].tolist()))
    assert colours == {RED, OFF}
