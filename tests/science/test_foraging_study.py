"""The findings of 001 Sec. 12.4 (collective foraging for energy) on the
foraging presets.

Liu et al.'s experiment runs on the ``foraging-liu-fast-sK`` presets: the
paper's density schedule (0.03, 0.015 at 5000 s, 0.045 at 10000 s) 20x
faster (250 s, 500 s, 750 s in all); everything else is the paper
presets'. Each phase holds some 8 trips per robot, enough for x(t) to
move to its new level. Means over 6 seeds (the chapter averages 10 runs;
10 do not fit the 90 s budget of the slow tests). The chapter gives no
numbers, so the checks are orderings.
"""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from app.batch import Job, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("foraging")]

SEEDS = range(6)
S1_SEEDS = range(1)  # S1 (T_r = 0, fixed) sends every robot straight back out: one run shows it
PHASES = {"medium": (0.0, 250.0), "poor": (250.0, 500.0), "rich": (500.0, 750.0)}
SETTLED = 100.0  # x(t) is averaged over each phase after its first 100 s
TEAMS = (1, 3, 6, 9, 12)
TEAM_SEEDS = range(2)
TEAM_STEPS = 1000  # 200 s
RECRUIT_SEEDS = range(3)
RECRUIT_STEPS = 1000  # 200 s


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    jobs = [Job("foraging-liu-fast-s1", s) for s in S1_SEEDS]
    jobs += [Job(f"foraging-liu-fast-s{k}", s) for k in (2, 3, 4) for s in SEEDS]
    # interference (eq. 12.3): every robot forages (x = N), team sizes of Krieger and Billeter
    jobs += [Job(f"foraging-kb-team-{n}", s, steps=TEAM_STEPS, overrides={"strategy": "none"})
             for n in TEAMS for s in TEAM_SEEDS]
    jobs += [Job(p, s, steps=RECRUIT_STEPS) for p in ("foraging-clustered", "foraging-recruitment")
             for s in RECRUIT_SEEDS]
    out: dict[str, list[dict]] = {}
    for r in run_many(jobs):
        out.setdefault(r["preset"], []).append(r)
    return out


def _window(r: dict, key: str, t0: float, t1: float) -> float:
    s = r["series"]
    t = np.asarray(s["time_s"])
    return float(np.asarray(s[key])[(t > t0) & (t <= t1)].mean())


def _x(rs: list[dict], phase: str, skip: float = SETTLED) -> float:
    t0, t1 = PHASES[phase]
    return statistics.mean(_window(r, "active_foragers", t0 + skip, t1) for r in rs)


def _gain(rs: list[dict], phase: str) -> float:
    t0, t1 = PHASES[phase]

    def at(r: dict, t: float) -> float:
        s = r["series"]
        return float(s["energy_net"][s["time_s"].index(t)])

    return statistics.mean(at(r, t1) - at(r, t0) for r in rs)


def _liu(runs: dict, k: int) -> list[dict]:
    return runs[f"foraging-liu-fast-s{k}"]


def test_s1_keeps_all_eight_robots_foraging(runs, record_property):
    rs = _liu(runs, 1)
    xs = {p: round(_x(rs, p), 2) for p in PHASES}
    record_property("S1 mean active foragers per phase", xs)
    assert all(x >= 7.5 for x in xs.values())


@pytest.mark.parametrize("k", [2, 3, 4])
def test_adaptive_strategies_keep_fewer_foragers_that_follow_the_density_steps(runs, record_property, k):
    rs = _liu(runs, k)
    xs = {p: round(_x(rs, p), 2) for p in PHASES}
    record_property(f"S{k} mean active foragers per phase (medium, poor, rich)", xs)
    assert statistics.mean(xs.values()) < 7.0 and all(x < 7.5 for x in xs.values())  # fewer than S1's 8
    assert xs["poor"] < xs["medium"] - 0.5  # fewer when food is poor
    assert xs["rich"] > xs["poor"] + 0.5  # more when it is rich again


def test_social_cues_adapt_faster_than_internal_cues_alone(runs, record_property):
    # the first 100 s after the density falls to poor
    x2 = statistics.mean(_window(r, "active_foragers", 250.0, 350.0) for r in _liu(runs, 2))
    x3 = statistics.mean(_window(r, "active_foragers", 250.0, 350.0) for r in _liu(runs, 3))
    record_property("mean active foragers in the poor phase, S2 vs S3", (round(x2, 2), round(x3, 2)))
    assert x3 < x2 - 0.5


def test_s3_and_s4_gain_more_net_energy_than_s2_when_food_is_poor(runs, record_property):
    g = {k: round(_gain(_liu(runs, k), "poor")) for k in (2, 3, 4)}
    record_property("net energy gained in the poor phase, S2 S3 S4", g)
    assert g[3] > g[2] and g[4] > g[2]


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced: in the medium phase (the first 250 s, from 8 foragers) S3 gains no more net energy than S2 "
    "(mean of 6 seeds: S2 -266, S3 -275, S4 -336; an earlier run of 10 seeds: S2 -335, S3 -356). "
    "At C = 40 foraging at medium density "
    "is about break-even, and the social cue, mostly successes there, keeps the resting robots' T_r low, so it "
    "buys nothing over internal cues; the poor-phase advantage does reproduce. Figures in the README."))
def test_s3_and_s4_gain_more_net_energy_than_s2_when_food_is_medium(runs, record_property):
    g = {k: round(_gain(_liu(runs, k), "medium")) for k in (2, 3, 4)}
    record_property("net energy gained in the medium phase, S2 S3 S4", g)
    assert g[3] > g[2] and g[4] > g[2]


def test_interference_makes_an_optimal_team_size(runs, record_property):
    rate = {n: statistics.mean(r["final"]["delivery_rate_per_robot"] for r in runs[f"foraging-kb-team-{n}"])
            for n in TEAMS}
    energy = {n: statistics.mean(r["final"]["energy_net"] for r in runs[f"foraging-kb-team-{n}"]) for n in TEAMS}
    record_property("items per robot-second by team size", {n: round(v, 4) for n, v in rate.items()})
    record_property("net energy E by team size", {n: round(v) for n, v in energy.items()})
    # per-robot delivery rate falls as the team grows (interference) ...
    assert rate[12] < rate[6] < rate[3] and rate[12] < 0.6 * rate[1]
    # ... so the swarm's net energy (eq. 12.3) peaks at an intermediate team size
    best = max(energy, key=lambda n: energy[n])
    assert best not in (1, 12)
    assert energy[best] > energy[1] and energy[best] > energy[12]


def test_recruitment_raises_the_delivery_rate_when_food_is_clustered(runs, record_property):
    plain = [r["final"]["items_delivered"] for r in runs["foraging-clustered"]]
    recruit = [r["final"]["items_delivered"] for r in runs["foraging-recruitment"]]
    record_property("items delivered in 200 s, one food patch: plain, recruitment (seeds 0-2)", (plain, recruit))
    assert all(r["series"]["n_tracking"] and max(r["series"]["n_tracking"]) > 0 for r in runs["foraging-recruitment"])
    assert all(b > a for a, b in zip(plain, recruit, strict=True))
    assert statistics.mean(recruit) > 1.2 * statistics.mean(plain)
