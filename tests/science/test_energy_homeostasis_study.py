"""The findings of 001 Sec. 12.6 (Kernbach's kinetic model of energy
foraging) on the ``homeostasis-*`` presets.

Table 12.2: the eight scenarios (140 x 115 cm, one dock of 5 slots), one
seed each, 500 s (10000 steps, the presets' length): the deaths of "best 20"
come at 250-500 s, once the start-up reserve above th_hungry is spent. The checks are the
table's orderings; the measured table is in the README beside the chapter's.

Coverage (Sec. 12.6.2): 2 and 13 robots at 30 cm/s with a sensing radius of
15 cm; the chapter (eq. 12.17 and its experiments): about 1 min against about
10 s. The plot against eq. 12.17 is ``bench/kinetic_coverage.py``.
"""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from app.batch import Job, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("energy_homeostasis")]

TABLE = ("best-10", "best-15", "best-20", "best-20-h165", "best-20-c150", "average-20", "worst-20", "not-knowing-20")
TABLE_SEEDS = range(1)
TABLE_STEPS = 10000  # 500 s at dt 0.05
COVER_SEEDS = range(2)
COVER_STEPS = {2: 2400, 13: 600}  # 120 s and 30 s
LEVEL = 0.9  # time to cover 90% of the arena (the last corners take long: robots avoid the walls)


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    jobs = [Job(f"homeostasis-{k}", s, steps=TABLE_STEPS) for k in TABLE for s in TABLE_SEEDS]
    jobs += [Job(f"homeostasis-coverage-{n}", s, steps=COVER_STEPS[n]) for n in COVER_STEPS for s in COVER_SEEDS]
    out: dict[str, list[dict]] = {}
    for r in run_many(jobs):
        out.setdefault(r["preset"].removeprefix("homeostasis-"), []).append(r)
    return out


def _final(runs: dict, key: str, metric: str) -> float:
    return statistics.mean(r["final"][metric] for r in runs[key])


def _eff(runs: dict, key: str) -> float:
    return _final(runs, key, "swarm_efficiency")


def _deaths(runs: dict, key: str) -> float:
    return _final(runs, key, "deaths")


def _cover_time(runs: dict, n: int) -> float:
    times = []
    for r in runs[f"coverage-{n}"]:
        t, c = np.asarray(r["series"]["time_s"]), np.asarray(r["series"]["coverage"])
        hit = np.flatnonzero(c >= LEVEL)
        times.append(float(t[hit[0]]) if len(hit) else float("inf"))
    return statistics.mean(times)


def test_measured_table(runs, record_property):
    table = {k: (round(_eff(runs, k), 1), _deaths(runs, k), round(_final(runs, k, "collective_energy"), 1))
             for k in TABLE}
    record_property("efficiency %, deaths, collective energy", table)
    assert all(0 < e < 100 for e, _, _ in table.values())


def test_best_10_is_the_most_efficient_near_half_and_loses_no_robot(runs):
    best10 = _eff(runs, "best-10")
    assert all(best10 > _eff(runs, k) for k in TABLE if k != "best-10")
    assert 45.0 <= best10 <= 55.0  # N/2 slots: work and charge take equal times
    assert _deaths(runs, "best-10") == 0


def test_efficiency_falls_as_the_swarm_grows_and_deaths_appear_at_20(runs):
    assert _eff(runs, "best-10") > _eff(runs, "best-15") > _eff(runs, "best-20")
    assert _deaths(runs, "best-15") == 0
    assert _deaths(runs, "best-20") > 0


def test_egoistic_strategies_keep_everyone_alive_at_about_half_the_efficiency_of_best_20(runs):
    best20 = _eff(runs, "best-20")
    for k in ("worst-20", "not-knowing-20"):
        assert _deaths(runs, k) == 0, k
        assert 0.35 <= _eff(runs, k) / best20 <= 0.65, k


def test_raising_th_crit_lowers_efficiency_and_deaths(runs):
    assert _eff(runs, "best-20-c150") < _eff(runs, "best-20")
    assert _deaths(runs, "best-20-c150") < _deaths(runs, "best-20")


def test_13_robots_cover_the_arena_several_times_faster_than_2(runs, record_property):
    t2, t13 = _cover_time(runs, 2), _cover_time(runs, 13)
    record_property(f"time to cover {LEVEL:.0%} (s): N = 2, N = 13", (t2, t13))
    assert t2 / t13 >= 4.0
    assert t13 <= 15.0  # the chapter: about 10 s (eq. 12.17: 9.7 s)
    assert 30.0 <= t2 <= 90.0  # the chapter: about 1 min (eq. 12.17: 63 s)


def test_collective_energy_settles_near_th_crit_whatever_th_hungry(runs):
    e20, e165 = _final(runs, "best-20", "collective_energy"), _final(runs, "best-20-h165", "collective_energy")
    assert abs(e20 - e165) < 3.0  # the chapter: both near 142
    assert 140.0 <= e20 <= 150.0


def test_social_strategies_keep_a_lower_collective_energy_than_egoistic_ones(runs):
    social = max(_final(runs, k, "collective_energy") for k in ("best-20", "average-20"))
    egoistic = min(_final(runs, k, "collective_energy") for k in ("worst-20", "not-knowing-20"))
    assert social + 10.0 < egoistic  # the chapter: social near th_crit, egoistic near th_hungry
