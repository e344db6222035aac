"""Foraging (001 Sec. 12.2-12.4): the world rules (food in the annulus,
regrowth, the density schedule, the energy account), the FSM and the
strategies' adjustments of T_s, T_r and P_l."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from app.behaviours.foraging import (
    DEPOSITING,
    GRABBING,
    HOMING,
    LEAVING,
    RESTING,
    RETURNING,
    SEARCHING,
    STATE_LEDS,
    Foraging,
    ForagingParams,
    annulus_area,
    food_target,
    net_energy,
)
from app.presets import load_preset
from app.sim.commands import SetParams
from app.sim.simulation import Simulation
from app.sim.spec import WorldSpec


def _sim(positions, headings, seed=0, pool=20, **params) -> Simulation:
    base = load_preset("foraging-basic").world.model_dump()
    base.update(robots=len(positions), placement={"mode": "positions", "positions": positions, "headings": headings},
                puck_sets=[{"count": pool, "colour": 0, "radius": 0.015}])
    spec = WorldSpec.model_validate(base)
    return Simulation(spec, Foraging(), ForagingParams(**params), seed=seed, dt=0.2, substeps=2, metrics_every=5)


def _radii(sim: Simulation) -> np.ndarray:
    in_play = sim.mem.world["in_play"]
    pos = sim.pucks.positions()[sim.pucks.on_floor & in_play]
    return np.sqrt((pos**2).sum(axis=1))


def test_params_keep_the_nest_inside_the_annulus_and_bounds_ordered():
    with pytest.raises(ValidationError):
        ForagingParams(R_h=0.5, R_inner=0.4)
    with pytest.raises(ValidationError):
        ForagingParams(T_r_min=10.0, T_r_max=5.0)
    with pytest.raises(ValidationError):
        ForagingParams(strategy="greedy")
    p = ForagingParams(density=0.03, density_area=0.005)
    assert food_target(p) == round(0.03 * math.pi * (0.95**2 - 0.45**2) / 0.005) == 13
    for name, f in ForagingParams.model_fields.items():
        assert f.description, name


def test_food_is_kept_at_its_density_in_the_annulus_and_follows_set_params():
    sim = _sim([(0.0, 0.0)], [0.0], strategy="liu", T_r=1e4, density=0.03, density_area=0.005)
    sim.step()
    r = _radii(sim)
    assert len(r) == 13 and np.all((r >= 0.45) & (r <= 0.95))
    stored = sim.pucks.positions()[~sim.mem.world["in_play"]]
    assert len(stored) == 7 and np.all(stored[:, 0] > 100)  # the rest of the pool waits out of the arena
    sim.submit(SetParams({"density": 0.015}))
    sim.step()
    assert len(_radii(sim)) == round(0.015 * annulus_area(sim.params) / 0.005) == 7
    sim.submit(SetParams({"density": 0.045}))
    sim.step()
    assert len(_radii(sim)) == 20  # capped by the pool: round(0.045 * area / 0.005) = 20
    assert sim.metrics()["food_target"] == 20.0


def test_regrowth_delay_grows_missing_items_back_at_the_given_rate():
    sim = _sim([(0.0, 0.0)], [0.0], strategy="liu", T_r=1e4, density=0.015, density_area=0.005, regrow_time=20.0)
    sim.step()
    assert len(_radii(sim)) == 0  # nothing has grown yet: each item needs about 20 s
    for _ in range(250):  # 50 s
        sim.step()
    assert 4 <= len(_radii(sim)) <= 7


def test_resting_costs_B_per_second_and_foraging_A_per_second():
    sim = _sim([(0.0, 0.0), (0.1, 0.0)], [0.0, 0.0], strategy="liu", T_r=1e4, A=2.0, B=0.25)
    for _ in range(50):
        sim.step()
    m = sim.metrics()
    assert m["resting"] == 2 and m["active_foragers"] == 0
    assert m["energy_consumed"] == pytest.approx(2 * 0.25 * 50 * 0.2)
    assert m["energy_net"] == pytest.approx(-m["energy_consumed"]) and m["nest_energy"] == m["energy_net"]
    assert sim.swarm.led[0].tolist() == STATE_LEDS[RESTING].tolist()
    sim = _sim([(0.0, 0.0), (0.1, 0.0)], [0.0, 0.0], strategy="none", A=2.0, B=0.25)
    for _ in range(50):
        sim.step()
    assert sim.metrics()["energy_consumed"] == pytest.approx(2 * 2.0 * 50 * 0.2)
    # eq. 12.3 is eqs. 12.2 - 12.1
    assert net_energy(2.0, 0.25, 30.0, 8, 5, 40.0) == pytest.approx(30.0 * 5 / 40.0 - (2.0 * 5 + 0.25 * 3))


def test_a_robot_forages_an_item_home_and_the_item_regrows():
    # one robot just outside the nest facing one item in the annulus
    sim = _sim([(0.4, 0.0)], [0.0], pool=1, strategy="none", density=1.0, p_turn=0.0)
    sim.step()
    sim.physics.place_objects(sim.pucks.rows[[0]], np.array([[0.5, 0.0]]))  # the item right ahead
    seen = set()
    for _ in range(400):
        sim.step()
        seen.add(int(sim.mem.state[0]))
        if sim.mem.count["items_delivered"]:
            break
    sim.step()  # the robot sees its gripper empty: success
    m = sim.metrics()
    assert m["items_delivered"] == 1 and m["successes"] == 1 and m["failures"] == 0
    assert {GRABBING, HOMING, DEPOSITING} <= seen  # it sees the item at once: no SEARCHING step
    assert m["energy_retrieved"] == pytest.approx(sim.params.C)
    assert sim.mem.state[0] == LEAVING  # strategy none: straight back out (Fig. 12.2)
    r = _radii(sim)
    assert len(r) == 1 and 0.45 <= r[0] <= 0.95  # the delivered item grew back in the annulus


def test_a_search_that_runs_past_T_s_fails_and_the_robot_returns_to_rest():
    sim = _sim([(0.3, 0.0)], [0.0], strategy="liu", cues="S2", T_r=0.0, T_s=5.0, density=0.0, dT_r_internal=7.0)
    states = []
    for _ in range(200):
        sim.step()
        states.append(int(sim.mem.state[0]))
        if sim.mem.count["failures"]:
            break
    assert RETURNING in states and sim.mem.count["failures"] == 1
    assert sim.mem.state[0] == RESTING and sim.mem.T_r[0] == pytest.approx(7.0)  # internal cue: failure raises T_r
    assert sim.metrics()["T_r_mean"] == pytest.approx(7.0)


def test_two_robots_competing_for_one_item_one_grabs_one_fails():
    # facing each other across one item, both at gripping distance
    sim = _sim([(0.6, 0.0), (0.7, 0.0)], [0.0, math.pi], pool=1, strategy="none", density=1.0, p_turn=0.0,
               avoid_threshold=1.0)
    sim.step()
    sim.physics.place_objects(sim.pucks.rows[[0]], np.array([[0.65, 0.0]]))
    for _ in range(10):
        sim.step()
    assert sorted(sim.swarm.carrying.tolist()) == [-1, 0]
    assert sim.mem.count["grab_failures"] >= 1
    assert HOMING in sim.mem.state.tolist()


def _mem(strategy: str, cues: str = "S1", n: int = 4, **kw):
    p = ForagingParams(strategy=strategy, cues=cues, T_s=30.0, T_r=20.0, T_s_min=10.0, T_s_max=60.0,
                       T_r_min=0.0, T_r_max=100.0, dT_r_internal=10.0, dT_s_social=2.0, dT_r_social=5.0,
                       dT_s_env=1.0, dT_r_env=3.0, **kw)
    return Foraging().init(n, p, np.random.default_rng(0)), p


def _flags(*rows, n=4):
    out = np.zeros(n, dtype=bool)
    out[list(rows)] = True
    return out


@pytest.mark.parametrize("cues, t_s, t_r", [
    # robot 0 succeeds, robot 1 fails, robot 2 rests in the nest, robot 3 collides while searching
    ("S1", [30, 30, 30, 30], [20, 20, 20, 20]),
    ("S2", [30, 30, 30, 30], [10, 30, 20, 20]),
    # one success and one failure: the resting robot's social adjustments cancel
    ("S3", [30, 30, 30, 30], [10, 30, 20, 20]),
    ("S4", [30, 30, 30, 29], [10, 30, 20, 23]),
])
def test_liu_cues_adjust_T_s_and_T_r_as_in_table_12_1(cues, t_s, t_r):
    mem, p = _mem("liu", cues)
    prev = np.array([DEPOSITING, RETURNING, RESTING, SEARCHING])
    Foraging()._adapt(mem, p, _flags(0), _flags(1), _flags(3), prev)
    assert mem.T_s.tolist() == t_s and mem.T_r.tolist() == t_r


def test_liu_social_cue_moves_the_resting_robots_only_and_clamps():
    mem, p = _mem("liu", "S3")
    prev = np.array([DEPOSITING, DEPOSITING, RESTING, SEARCHING])
    Foraging()._adapt(mem, p, _flags(0, 1), _flags(), _flags(), prev)
    assert mem.T_s.tolist() == [30, 30, 34, 30] and mem.T_r.tolist() == [10, 10, 10, 20]
    prev = np.array([RETURNING, RETURNING, RESTING, SEARCHING])
    for _ in range(30):
        Foraging()._adapt(mem, p, _flags(), _flags(0, 1), _flags(), prev)
    assert mem.T_s[2] == 10.0 and mem.T_r.max() == 100.0  # clamped to T_s_min, T_r_max


def test_labella_moves_P_l_by_delta_times_the_consecutive_count_within_bounds():
    mem, p = _mem("labella", P_l=0.05, P_min=0.01, P_max=0.1, delta=0.01)
    f = Foraging()
    prev = np.full(4, SEARCHING)
    f._adapt(mem, p, _flags(0), _flags(1), _flags(), prev)
    assert mem.P_l[:2] == pytest.approx([0.06, 0.04])
    f._adapt(mem, p, _flags(0), _flags(1), _flags(), prev)
    assert mem.P_l[:2] == pytest.approx([0.08, 0.02])  # + 2 delta, - 2 delta
    f._adapt(mem, p, _flags(0, 1), _flags(), _flags(), prev)
    assert mem.P_l[:2] == pytest.approx([0.1, 0.03])  # capped at P_max; robot 1's failure run reset
    assert mem.n_succ[:2].tolist() == [3, 1] and mem.n_fail[:2].tolist() == [0, 0]
    for _ in range(5):
        f._adapt(mem, p, _flags(), _flags(0), _flags(), prev)
    assert mem.P_l[0] == pytest.approx(0.01)  # floored at P_min


def test_threshold_robots_leave_when_the_nest_energy_falls_below_their_own_threshold():
    sim = _sim([(0.0, 0.0), (0.12, 0.0), (-0.12, 0.0)], [0.0] * 3, strategy="threshold", E0=10.0,
               theta_min=-50.0, theta_max=9.0, B=1.0, A=1.0, density=0.0)
    th = sim.mem.theta.copy()
    assert np.all((th >= -50) & (th <= 9)) and len(set(th.tolist())) == 3
    for _ in range(400):  # 80 s: the nest energy falls by 1 per robot-second
        sim.step()
        e = sim.metrics()["nest_energy"]
        out = sim.mem.state != RESTING
        assert np.all(out[th > e + 3.0])  # a robot whose threshold is above the energy has left
    assert out.all() or (th[~out] < e + 3.0).all()


def test_liu_presets_schedule_the_density_steps_and_differ_only_in_cues():
    from app.presets import build_simulation

    presets = [load_preset(f"foraging-liu-s{k}") for k in (1, 2, 3, 4)]
    for k, p in enumerate(presets, 1):
        assert p.world.robots == 8 and p.params["cues"] == f"S{k}" and p.params["strategy"] == "liu"
        steps = [(e.at_time, e.params) for e in p.events]
        assert steps == [(5000.0, {"density": 0.015}), (10000.0, {"density": 0.045})]
        assert {**p.params, "cues": "S1"} == presets[0].params
    sim = build_simulation(load_preset("foraging-liu-fast-s2"), seed=0)
    assert [s.step for s in sim._schedule] == [1250, 2500]  # 250 s and 500 s at dt 0.2
    for _ in range(1251):
        sim.step()
    assert sim.params.density == 0.015 and sim.metrics()["food_target"] == 7.0


def test_recruitment_finder_broadcasts_wanderers_track_trackers_are_followed_then_local_search():
    from app.behaviours.foraging import FOLLOWING, LOCAL, TRACKING
    from app.sim.interface import Observation
    from app.sim.models import get_model

    p = ForagingParams(recruitment=True, recruit_range=0.5, source_radius=0.1, local_search_time=1.0)
    mem = Foraging().init(4, p, np.random.default_rng(0))
    # 0 grabs food at (0.6, 0); 1 wanders 0.4 m away; 2 is 0.9 m from 0 but 0.45 m from 1; 3 is far
    pos = np.array([[0.6, 0.0], [0.6, 0.4], [0.6, 0.85], [-0.6, -0.6]])
    obs = Observation(step=0, time=0.0, dt=0.2, model=get_model("epuck"), pos=pos, heading=np.zeros(4),
                      alive=np.ones(4, dtype=bool))
    mem.state[:] = [HOMING, SEARCHING, SEARCHING, SEARCHING]
    Foraging._recruit(obs, mem, p, _flags(0))
    assert mem.state.tolist() == [HOMING, TRACKING, SEARCHING, SEARCHING]
    assert mem.source[1].tolist() == [0.6, 0.0] and mem.bcast[0] > 0
    Foraging._recruit(obs, mem, p, _flags())  # the tracker's own signal reaches robot 2
    assert mem.state.tolist() == [HOMING, TRACKING, FOLLOWING, SEARCHING] and mem.leader[2] == 1
    obs.pos[1] = [0.62, 0.05]  # the tracker reaches the source: it and its follower search locally
    Foraging._recruit(obs, mem, p, _flags())
    assert mem.state.tolist() == [HOMING, LOCAL, LOCAL, SEARCHING]
    mem.bcast[0] = 0.0  # the finder has stopped broadcasting
    for _ in range(5):
        Foraging._recruit(obs, mem, p, _flags())
    assert mem.state[1] == SEARCHING and mem.state[2] == SEARCHING  # local search timed out


def test_clustered_food_grows_in_its_patches():
    sim = _sim([(0.0, 0.0)], [0.0], strategy="liu", T_r=1e4, density=0.03, density_area=0.005, patches=2,
               patch_radius=0.1)
    sim.step()
    centres = sim.mem.world["patches"]
    pos = sim.pucks.positions()[sim.pucks.on_floor & sim.mem.world["in_play"]]
    assert len(pos) == 13
    d = np.sqrt(((pos[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    assert np.all(d <= 0.1 + 1e-9)
