"""The clustering and sorting findings of 000 (Vardy's notes: Deneubourg
et al. 1990, Beckers, Holland & Deneubourg 1994, Vardy et al. 2014) on
their presets, in the shortest runs in which each shows, medians over
seeds (the notes give no numbers, so the checks are orderings and
clear rises over the random start)."""

from __future__ import annotations

import statistics

import pytest

from app.batch import Job, at_step, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("puck-sorting")]

SEEDS = range(3)
TYPES = (1, 2, 3)
METHODS = ("cachecons", "probseek", "sorting-baseline")
COMPARE_STEPS = 3000  # 5 simulated minutes
BHD_STEPS = 9000
DENEUBOURG_STEPS = 24000


def _median(results, metric, step=None):
    return statistics.median(r["final"][metric] if step is None else at_step(r, metric, step) for r in results)


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    jobs = [Job(f"{m}-types-{k}", s, steps=COMPARE_STEPS) for m in METHODS for k in TYPES for s in SEEDS]
    jobs += [Job("bhd-robots-3", s, steps=BHD_STEPS) for s in SEEDS]
    jobs += [Job("deneubourg-sorting", s, steps=DENEUBOURG_STEPS) for s in SEEDS]
    out: dict[str, list[dict]] = {}
    for r in run_many(jobs):
        out.setdefault(r["preset"], []).append(r)
    return out


def test_bhd_robots_with_no_pick_up_logic_still_cluster_pucks(runs, record_property):
    rs = runs["bhd-robots-3"]
    start, end = _median(rs, "completion_pct", 0), _median(rs, "completion_pct")
    c0, c1 = _median(rs, "clusters", 0), _median(rs, "clusters")
    record_property("bhd completion % start -> end", (round(start, 1), round(end, 1)))
    record_property("bhd clusters start -> end", (c0, c1))
    assert end > 3 * start and end >= 20.0
    assert c1 < 0.6 * c0
    assert all(r["final"]["deposits"] > 0 for r in rs)


def test_deneubourg_sorting_makes_clustered_and_segregated_clusters(runs, record_property):
    rs = runs["deneubourg-sorting"]
    seg0, seg1 = _median(rs, "same_type_neighbours", 0), _median(rs, "same_type_neighbours")
    c0, c1 = _median(rs, "clusters", 0), _median(rs, "clusters")
    big0, big1 = _median(rs, "largest_cluster", 0), _median(rs, "largest_cluster")
    record_property("deneubourg same-type share of 3 nearest start -> end", (round(seg0, 2), round(seg1, 2)))
    record_property("deneubourg clusters start -> end", (c0, c1))
    record_property("deneubourg largest cluster start -> end", (big0, big1))
    assert seg0 < 0.65 and seg1 > 0.8  # segregated: a random mix of two equal types gives about 0.5
    # clustered: the number of clusters falls and the largest cluster grows (digest A6)
    assert c1 < 0.8 * c0
    assert big1 >= 2 * big0


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced in 40 simulated minutes: Deneubourg sorting raises completion only from 6.7% to 11.7% "
    "(median of 3), not twofold; its clustering is slow at this scale (drops land near, not in, clusters) "
    "and longer runs do not fit the test budget. Figures in the README and the issue note."))
def test_deneubourg_sorting_doubles_completion_within_40_minutes(runs, record_property):
    rs = runs["deneubourg-sorting"]
    pc0, pc1 = _median(rs, "completion_pct", 0), _median(rs, "completion_pct")
    record_property("deneubourg completion % start -> end", (round(pc0, 1), round(pc1, 1)))
    assert pc1 > 2 * pc0


def _pc(runs, method, k):
    return _median(runs[f"{method}-types-{k}"], "completion_pct")


def test_cachecons_beats_probseek_beats_zero_perception_at_a_fixed_time(runs, record_property):
    table = {m: {k: round(_pc(runs, m, k), 1) for k in TYPES} for m in METHODS}
    record_property(f"completion % at step {COMPARE_STEPS} (median of {len(SEEDS)})", table)
    record_property("time to 50% (s), cachecons", {k: [r["final"]["time_to_threshold_s"]
                                                        for r in runs[f"cachecons-types-{k}"]] for k in TYPES})
    for k in TYPES:
        assert table["cachecons"][k] > table["probseek"][k] > table["sorting-baseline"][k], k


def test_camera_methods_raise_completion_over_their_start(runs):
    for m, k in [("cachecons", 1), ("cachecons", 2), ("cachecons", 3), ("probseek", 1)]:
        rs = runs[f"{m}-types-{k}"]
        assert _median(rs, "completion_pct") > 1.5 * _median(rs, "completion_pct", 0), (m, k)


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced in 5 simulated minutes: ProbSeek with 2 and 3 types raises median completion only from "
    "6.7% to 10% and from 10% to 11.7%; its robots mostly carry pucks waiting to accept a deposit at small "
    "matching clusters. Figures in the README and the issue note."))
def test_probseek_with_several_types_raises_completion_over_its_start(runs, record_property):
    for k in (2, 3):
        rs = runs[f"probseek-types-{k}"]
        record_property(f"probseek {k} types completion % start -> end",
                        (round(_median(rs, "completion_pct", 0), 1), round(_median(rs, "completion_pct"), 1)))
        assert _median(rs, "completion_pct") > 1.5 * _median(rs, "completion_pct", 0), k


def test_performance_falls_as_puck_types_are_added(runs):
    for m in ("cachecons", "probseek"):
        pc = {k: _pc(runs, m, k) for k in TYPES}
        assert pc[1] > pc[2] and pc[1] > pc[3], (m, pc)
