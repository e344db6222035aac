"""The flocking thesis' findings (003, Ch. 5) on its presets: 9 e-pucks in the
3 x 3 m arena, 32 ms steps. The thesis ran one run per experiment (five for
the time to flock); we use SEEDS, every run of the module at once on the
process pool (about 30 s of wall time on 2 cores)."""

from __future__ import annotations

import os
import statistics
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from tests.science.flocking_runs import failure_run, series_run, splinter_run

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("flocking-study")]

SEEDS = range(5)
DT = 0.032
THESIS_STEPS_TO_FLOCK = 1109  # Fig. 5.5: mean of 920, 380, 1459, 1873, 914
POLARISATION_STEPS = 1875  # 60 s


@pytest.fixture(scope="module")
def study() -> dict[str, list[dict]]:
    workers = max(1, min(2, os.cpu_count() or 1))
    with ProcessPoolExecutor(workers) as ex:
        futures = {
            "thesis": [ex.submit(series_run, "flocking-thesis", s) for s in SEEDS],
            "failure": [ex.submit(failure_run, s) for s in SEEDS],
            "splinter": [ex.submit(splinter_run, s) for s in SEEDS],
            "scalability": [ex.submit(series_run, "flocking-scalability", s) for s in SEEDS],
            "reynolds": [ex.submit(series_run, "flocking-reynolds", s, POLARISATION_STEPS) for s in SEEDS],
        }
        return {k: [f.result() for f in fs] for k, fs in futures.items()}


def test_nine_robots_form_one_group_in_the_thesis_time(study, record_property):
    flock = [r["final"]["time_to_flock_s"] for r in study["thesis"]]
    all_heard = [r["final"]["time_to_all_heard_s"] for r in study["thesis"]]
    record_property("time to one group (s) per seed", flock)
    record_property("time to every robot hearing all 8 (steps) per seed", [round(t / DT) for t in all_heard])
    assert all(t >= 0 for t in flock), "a run never formed one group"
    assert all(t >= 0 for t in all_heard), "a run never had every robot hear all the others"
    # Fig. 5.5 counts steps "to aggregation", read as every count reaching N - 1 (Figs 5.2-5.3).
    # The thesis' own runs spread from 0.34x to 1.7x their mean; 5 seeds give a mean within 2x.
    mean_steps = statistics.mean(all_heard) / DT
    record_property("mean steps to all heard", round(mean_steps))
    assert THESIS_STEPS_TO_FLOCK / 2 <= mean_steps <= THESIS_STEPS_TO_FLOCK * 2


def test_splinter_groups_stay_apart_while_the_barrier_stands(study, record_property):
    record_property("groups at removal per seed", [r["groups_before"][-1] for r in study["splinter"]])
    for r in study["splinter"]:
        assert r["sides_kept"]
        assert r["crossing_links"] == 0, r["seed"]  # no message ever crossed the barrier
        assert min(r["groups_before"]) >= 2, r["seed"]


def test_splinter_each_side_forms_its_own_group_before_removal(study):
    # Exp. 3: "each group on either side of the barrier [is] quickly able to form independent
    # formations, though [more slowly] due to a decrease in swarm density". Here the halves
    # are sparse (5 and 4 robots in 4.5 m^2 with obstacles): in most runs, not all.
    two = [r["groups_before"][-1] == 2 for r in study["splinter"]]
    assert sum(two) >= 3, [r["groups_before"][-1] for r in study["splinter"]]


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced in every run: with 4-5 robots per half, a lone robot's 0.3 m emitter is rarely heard and "
    "in 2 of 5 runs a side is still split when the barrier goes at 60 s (groups 4, 2, 2, 3, 2); see README"))
def test_splinter_every_run_has_one_group_per_side_at_removal(study):
    assert all(r["groups_before"][-1] == 2 for r in study["splinter"])


def test_splinter_groups_merge_within_40s_of_removal(study, record_property):
    merge = [round(r["merge_steps"] * r["dt"], 2) for r in study["splinter"]]
    record_property("merge after removal (s) per seed", merge)
    record_property("every robot hears all 8 after removal (s) per seed, -1 not within 40 s",
                    [round(r["all_heard_steps"] * r["dt"], 2) if r["all_heard_steps"] > 0 else -1
                     for r in study["splinter"]])
    assert all(m > 0 for m in merge), merge  # splinter_run waits at most 40 s


def test_failure_dead_robots_are_never_heard_and_the_rest_settle(study, record_property):
    runs = study["failure"]
    record_property("share of the last 20 s with every count = group size - 1",
                    [round(r["settled_fraction"], 2) for r in runs])
    record_property("final counts per seed", [r["final_heard"] for r in runs])
    for r in runs:
        assert r["alive"] == 7
        assert r["dead_heard"] == 0, r["seed"]
        assert max(r["final_heard"]) <= 6
    assert statistics.median(r["settled_fraction"] for r in runs) >= 0.5
    counts = Counter(c for r in runs for c in r["final_heard"])
    assert counts.most_common(1)[0][0] == 6, counts  # the thesis: they settle at 6


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced in every run: infra-red occlusion by the three obstacles splits the 7 at times, and only 2 of 5 "
    "runs end with every count at 6 (with radio = true, 4 of 5); see README"))
def test_failure_every_run_ends_with_all_seven_hearing_six(study):
    assert all(r["final_heard"] == [6] * 7 for r in study["failure"])


def test_twelve_robots_still_form_one_group_within_90s(study, record_property):
    flock = [r["final"]["time_to_flock_s"] for r in study["scalability"]]
    record_property("12 robots: time to one group (s) per seed", flock)
    assert all(0 <= t <= 90.0 for t in flock), flock
    assert all(r["final"]["robots_alive"] == 12 for r in study["scalability"])


def _late_polarisation(result: dict, until_step: int) -> float:
    s = result["series"]
    steps = np.asarray(s["step"])
    pol = np.asarray(s["polarisation"])
    late = (steps > until_step * 2 // 3) & (steps <= until_step)
    return float(pol[late].mean())


def test_reynolds_mode_keeps_a_higher_polarisation_than_the_thesis_controller(study, record_property):
    thesis = [_late_polarisation(r, POLARISATION_STEPS) for r in study["thesis"]]
    reynolds = [_late_polarisation(r, POLARISATION_STEPS) for r in study["reynolds"]]
    record_property("mean polarisation over 40-60 s, thesis", [round(p, 2) for p in thesis])
    record_property("mean polarisation over 40-60 s, reynolds", [round(p, 2) for p in reynolds])
    assert all(r > t for r, t in zip(reynolds, thesis, strict=True))
    assert statistics.mean(reynolds) > statistics.mean(thesis) + 0.2
