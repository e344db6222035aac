"""Energy homeostasis (001 Sec. 12.6): the energy account, the role switches
(thresholds, priorities with inertness, the collective instinct), the
two-line docking, the strategies' slot choice, death as an obstacle, the
metrics of eqs. 12.7-12.8, the dock slots and the coverage grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from app.behaviours.energy_homeostasis import (
    CHARGE,
    LANDMARK,
    ROLE_LEDS,
    SEARCH,
    WAIT,
    WORK,
    EnergyHomeostasis,
    EnergyHomeostasisParams,
)
from app.presets import load_preset
from app.sim.coverage import CoverageGrid, kinetic_cover_time, kinetic_coverage
from app.sim.docks import dock_slots, second_line
from app.sim.simulation import Simulation
from app.sim.spec import WorldSpec, Zone

DOCK = Zone(id="dock", kind="dock", shape="rect", center=(-0.665, 0.0), size=(0.04, 0.40), slots=5)


def _sim(positions, energy=None, headings=None, seed=0, **params) -> Simulation:
    base = load_preset("homeostasis-best-20").world.model_dump()
    base.update(robots=len(positions), placement={"mode": "positions", "positions": positions,
                                                   "headings": headings or [0.0]})
    sim = Simulation(WorldSpec.model_validate(base), EnergyHomeostasis(), EnergyHomeostasisParams(**params),
                     seed=seed, dt=0.05, substeps=2, metrics_every=20)
    if energy is not None:
        sim.mem.energy[:] = energy
    return sim


def test_params_keep_the_thresholds_in_order_and_name_the_field():
    with pytest.raises(ValidationError, match=r"th_hungry \(171.0\) must be at least th_crit \(175.0\)"):
        EnergyHomeostasisParams(th_crit=175.0)
    with pytest.raises(ValidationError, match="E_init_low"):
        EnergyHomeostasisParams(E_init_low=110.0)
    with pytest.raises(ValidationError, match="busy_range"):
        EnergyHomeostasisParams(busy_range=0.1, dock_signal_range=0.2)
    with pytest.raises(ValidationError, match="strategy"):
        EnergyHomeostasisParams(strategy="greedy")
    p = EnergyHomeostasisParams()
    assert (p.th_dead, p.th_crit, p.th_hungry, p.th_recharged) == (120.0, 140.0, 171.0, 181.0)
    assert p.drain_rate == p.charge_rate  # Jasmine: charging and discharging at the same rate


def test_slots_only_on_docks_and_laid_along_the_dock():
    with pytest.raises(ValidationError, match="slots"):
        Zone(kind="nest", center=(0.0, 0.0), radius=0.1, slots=3)
    s = dock_slots([DOCK, Zone(kind="nest", center=(0.3, 0.0), radius=0.1),
                    Zone(kind="dock", center=(0.5, 0.4), radius=0.1, slots=4)])
    assert s.count == 9 and s.dock.tolist() == [0] * 5 + [1] * 4
    assert np.allclose(s.pos[:5, 0], -0.665) and np.allclose(s.pos[:5, 1], [-0.16, -0.08, 0.0, 0.08, 0.16])
    assert np.allclose(np.hypot(*(s.pos[5:] - [0.5, 0.4]).T), 0.05)
    assert np.allclose(s.inward[0], [1.0, 0.0])
    a, b = second_line(s, 0.15, 0.1)
    assert np.allclose(a[0], [-0.515, -0.26]) and np.allclose(b[0], [-0.515, 0.26])
    world = {"arena": {"width": 1, "height": 1}, "zones": [{"kind": "dock", "center": [0, 0], "radius": 0.1,
                                                          "slots": 0}]}
    with pytest.raises(ValidationError, match=r"zones\.0\.slots"):
        WorldSpec.model_validate(world)


def test_working_robots_spend_drain_rate_and_a_hungry_robot_waits_for_its_priorities():
    sim = _sim([(0.3, 0.0)], energy=175.0, drain_rate=0.25)
    sim.run(200)  # 10 s
    assert sim.mem.energy[0] == pytest.approx(175.0 - 0.25 * 10, abs=1e-6) and sim.mem.role[0] == WORK
    assert sim.mem.prio_work[0] == pytest.approx(0.05 * 10, abs=0.01)  # rising stepwise above th_hungry
    # hungry after 2 s; then prioSearchTask climbs at inertness 0.2/s past prioWorkTask (0.6): 3 s more
    sim = _sim([(0.3, 0.0)], energy=171.5, drain_rate=0.25, prio_work_rate=1.0)
    sim.run(80)  # 4 s: hungry after 2 s, prioSearchTask 0.4 < prioWorkTask 0.6
    assert sim.mem.role[0] == WORK and sim.mem.prio_search[0] == pytest.approx(0.4, abs=0.02)
    sim.run(30)  # 5.5 s: 0.7 > 0.6
    assert sim.mem.role[0] == SEARCH


def test_a_critical_robot_drops_its_task_at_once():
    sim = _sim([(0.3, 0.0)], energy=140.2, inertness=0.001)
    sim.run(40)  # 2 s: 139.7
    assert sim.mem.role[0] == SEARCH and sim.mem.slot[0] >= 0  # best: a free slot, straight away


def test_a_searching_robot_docks_charges_and_leaves_full_or_satisfied():
    out = {}
    for instinct in (False, True):
        sim = _sim([(0.0, 0.1)], energy=139.0, collective_instinct=instinct, drain_rate=1.0, charge_rate=1.0,
                   th_satisfied=174.0)
        docked_at = left_at = None
        for k in range(3000):
            sim.step()
            if docked_at is None and sim.mem.role[0] == CHARGE:
                docked_at = k
                e_docked = sim.mem.energy[0]
            if docked_at is not None and sim.mem.role[0] == WORK:
                left_at = k
                break
        assert docked_at is not None and left_at is not None
        slot_pos = sim.mem.world["slots"].pos[:, :]
        assert e_docked > 120.0 and np.min(np.hypot(*(slot_pos - sim.swarm.pos[0]).T)) < 0.02
        out[instinct] = (left_at - docked_at) * sim.dt, sim.mem.energy[0]
    (t_full, e_full), (t_sat, e_sat) = out[False], out[True]
    assert e_full == pytest.approx(181.0, abs=0.1) and e_sat == pytest.approx(174.0, abs=1.2)
    assert t_full - t_sat == pytest.approx(181.0 - 174.0, abs=1.0)  # the collective instinct frees the slot sooner


def test_best_gives_the_only_free_slot_to_the_hungriest_and_the_other_works_on():
    slots = dock_slots([DOCK]).pos
    sim = _sim([(0.2, 0.3), (0.2, -0.3), *map(tuple, slots[:4])], energy=175.0)
    mem = sim.mem
    mem.role[2:], mem.slot[2:], mem.slot[:2] = CHARGE, [0, 1, 2, 3], -1
    mem.role[:2], mem.energy[:2], mem.prio_search[:2], mem.prio_work[:2] = WORK, [165.0, 160.0], 1.0, 0.6
    sim.step()
    assert mem.role[1] == SEARCH and mem.slot[1] == 4  # the hungrier
    assert mem.role[0] == WORK and mem.slot[0] == -1  # not critical: works until a slot frees
    mem.energy[0] = 139.9  # critical: it goes to the dock to wait, without a slot
    sim.step()
    assert mem.role[0] == SEARCH and mem.slot[0] == -1 and mem.has_goal[0]


def test_worst_robot_hears_busy_and_waits_at_the_second_line_spending_less():
    # robot 0 charging in slot 2, robot 1 arrives looking for a dock, every other slot free:
    # it hears the busy broadcast first (0.5 m), then a free slot's direct signal (0.2 m), and docks
    sim = _sim([(-0.665, 0.0), (-0.1, 0.0)], energy=[150.0, 150.0], strategy="worst", inertness=10.0)
    sim.step()
    mem = sim.mem
    mem.role[0], mem.slot[0] = CHARGE, 2
    mem.role[1] = SEARCH
    mem.has_goal[1] = True
    mem.goal[1] = (-0.515, 0.0)
    seen = set()
    for _ in range(400):
        sim.step()
        seen.add(int(mem.role[1]))
        if mem.role[1] == CHARGE:
            break
    assert WAIT in seen and mem.role[1] == CHARGE and mem.slot[1] != 2


def test_waiting_spends_wait_drain_of_the_working_rate_and_holds_the_second_line():
    slots = dock_slots([DOCK]).pos
    sim = _sim([*map(tuple, slots), (-0.515, 0.3)], energy=150.0, wait_drain=0.2, drain_rate=0.5)
    mem = sim.mem
    mem.role[:5], mem.slot[:5], mem.role[5] = CHARGE, np.arange(5), WAIT
    sim.run(200)  # 10 s, every slot busy
    assert mem.role[5] == WAIT and mem.energy[5] == pytest.approx(150.0 - 0.2 * 0.5 * 10, abs=1e-6)
    assert abs(sim.swarm.pos[5, 0] - -0.515) < 0.03 and abs(sim.swarm.pos[5, 1]) <= 0.27  # on the line


def test_an_exhausted_robot_dies_stays_put_as_an_obstacle_with_leds_off_and_counts():
    sim = _sim([(0.3, 0.0), (-0.3, 0.2)], energy=[120.3, 175.0])
    sim.run(40)  # 2 s at 0.25/s: robot 0 reaches 120
    assert not sim.swarm.alive[0] and sim.mem.dead[0] and sim.swarm.alive[1]
    p0 = sim.swarm.pos[0].copy()
    t0 = sim.mem.t_role[0].copy()
    sim.run(100)
    assert np.allclose(sim.swarm.pos[0], p0, atol=1e-3) and np.array_equal(sim.mem.t_role[0], t0)
    assert (sim.swarm.led[0] == 0).all() and (sim.swarm.led[1] == ROLE_LEDS[WORK]).all()
    m = sim.metrics()
    assert m["deaths"] == 1.0 and m["robots_alive"] == 1.0 and m["collective_energy"] > 170.0
    assert m["collective_energy_all"] == pytest.approx((120.0 + sim.mem.energy[1]) / 2)


def test_efficiency_is_eq_12_7_averaged_over_every_robot_eq_12_8():
    sim = _sim([(0.3, 0.0), (-0.3, 0.2), (0.0, -0.3)])
    mem = sim.mem
    mem.t_role[:] = [[50, 0, 0, 50], [10, 20, 30, 40], [0, 0, 0, 0]]  # the third has not run yet
    mem.dead[1] = True
    m = sim.metrics()
    assert m["swarm_efficiency"] == pytest.approx(100 * (0.5 + 0.1) / 2)


def test_landmarks_mark_the_dock_and_stay_out_of_the_metrics():
    sim = _sim([(0.3, 0.0), (0.2, 0.3), (0.1, -0.3)], landmarks=1, strategy="not_knowing")
    e0 = sim.mem.energy[0]
    sim.run(400)  # 20 s
    mem = sim.mem
    assert mem.role[0] == LANDMARK and mem.energy[0] == e0
    spot = mem.world["landmark_spots"][0]
    assert np.hypot(*(sim.swarm.pos[0] - spot)) < 0.02 and spot[0] < -0.5
    assert (sim.swarm.led[0] == ROLE_LEDS[LANDMARK]).all()
    assert mem.t_role[0].sum() == 0.0 and sim.metrics()["n_working"] <= 2


def test_coverage_grid_marks_the_sensing_disc_and_eq_12_17_gives_the_chapters_times():
    g = CoverageGrid((0.7, 0.575), 0.15, 0.01)
    g.add(np.array([[0.0, 0.0]]))
    assert g.fraction * 1.40 * 1.15 == pytest.approx(math.pi * 0.15**2, rel=0.03)
    g.add(np.array([[0.0, 0.0], [0.69, 0.56]]))  # a corner disc is cut by the walls
    assert g.fraction * 1.40 * 1.15 == pytest.approx(math.pi * 0.15**2 * 1.25, rel=0.05)
    # digest 001 Sec. 15: eq. 12.17 = the whole arena after 63.0 s (N = 2) and 9.69 s (N = 13)
    assert kinetic_cover_time(2, 0.30, 0.15, 1.61) == pytest.approx(63.0, abs=0.1)
    assert kinetic_cover_time(13, 0.30, 0.15, 1.61) == pytest.approx(9.69, abs=0.05)
    assert kinetic_coverage(2, 30.0, 0.30, 0.15, 1.61) < kinetic_coverage(13, 30.0, 0.30, 0.15, 1.61)


def test_a_dead_robot_in_front_of_a_slot_blocks_it_and_a_stuck_approach_gives_up():
    slots = dock_slots([DOCK]).pos
    front = tuple(slots[4] + [0.04, 0.0])  # on the straight stretch in front of slot 4
    sim = _sim([(0.2, 0.3), front, *map(tuple, slots[:4])], energy=175.0)
    mem = sim.mem
    mem.role[2:], mem.slot[2:], mem.slot[:2] = CHARGE, [0, 1, 2, 3], -1
    mem.energy[1] = 120.1  # dies in the first steps, in front of slot 4
    mem.energy[0], mem.prio_search[0], mem.prio_work[0] = 165.0, 1.0, 0.6
    sim.run(10)
    assert mem.dead[1] and mem.role[0] == WORK and mem.slot[0] == -1  # the only free slot is blocked
    sim = _sim([(0.2, 0.3), *map(tuple, slots[:4])], energy=175.0, approach_timeout=2.0)
    mem = sim.mem
    mem.role[1:], mem.slot[1:], mem.slot[0] = CHARGE, [0, 1, 2, 3], -1
    mem.energy[0], mem.prio_search[0], mem.prio_work[0] = 165.0, 1.0, 0.6
    sim.step()
    assert mem.role[0] == SEARCH and mem.slot[0] == 4
    held = []
    for _ in range(int(2.0 / sim.dt) + 5):  # 0.86 m away at 30 cm/s: not there in 2 s
        sim.step()
        held.append(float(mem.claim_time[0]))
    # it gives the slot up after 2 s (and, the hungriest, is given it again at once: the clock restarts)
    assert max(held) <= 2.0 + 1e-9 and held[-1] < 0.3 and mem.role[0] == SEARCH
