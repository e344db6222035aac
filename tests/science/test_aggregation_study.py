"""The probabilistic aggregation study's findings (002, Sec. 5.3-5.4), on its
presets: 20 s-bots, 2 x 2 m arena, 160000 steps of 0.1 s, medians over seeds
as the study compares them (it used 50 runs; we use SEEDS)."""

from __future__ import annotations

import statistics

import pytest

from app.batch import Job, at_step, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("aggregation-study")]

SEEDS = range(5)
STRATEGIES = (1, 2, 3, 4)


@pytest.fixture(scope="module")
def study() -> dict[int, list[dict]]:
    jobs = [Job(f"aggregation-strategy-{k}", seed) for k in STRATEGIES for seed in SEEDS]
    results = run_many(jobs)
    return {k: [r for r in results if r["preset"] == f"aggregation-strategy-{k}"] for k in STRATEGIES}


def median_final(study, k: int, metric: str) -> float:
    return statistics.median(r["final"][metric] for r in study[k])


def medians(study, metric: str) -> dict[str, float]:
    return {f"S{k}": round(median_final(study, k, metric), 2) for k in STRATEGIES}


def test_strategy2_freezes_no_robot_ever_leaves_wait(study):
    for r in study[2]:
        assert r["final"]["wait_exits"] == 0
        assert r["final"]["n_wait"] == 20
        # frozen: the clusters at the end are the clusters of the first 20000 steps
        assert at_step(r, "ecs_10cm", 20000) == r["final"]["ecs_10cm"]


def test_strategy3_ends_with_the_worst_ecs(study, record_property):
    record_property("final ecs_10cm", medians(study, "ecs_10cm"))
    record_property("final ecs_13cm", medians(study, "ecs_13cm"))
    worst = median_final(study, 3, "ecs_10cm")
    for k in (1, 2, 4):
        assert worst < median_final(study, k, "ecs_10cm"), k
    for r in study[3]:
        assert r["final"]["n_repel"] == 20  # everyone ends in REPEL


def test_strategy3_ecs_rises_early_then_falls(study, record_property):
    early = statistics.median(max(at_step(r, "ecs_10cm", s) for s in (1000, 2000, 2500)) for r in study[3])
    record_property("S3 peak ecs_10cm up to 2500 steps", round(early, 2))
    assert early > median_final(study, 3, "ecs_10cm")


def test_strategy4_has_the_best_td(study, record_property):
    record_property("final td_m", medians(study, "td_m"))
    best = median_final(study, 4, "td_m")
    for k in (1, 2, 3):
        assert best > median_final(study, k, "td_m"), k


def test_strategy4_clusters_are_sparse_caught_at_13cm_more_than_at_10cm(study):
    # 002: strategy 4's ECS at 13 cm (the IR range) is far above its ECS at 10 cm; the
    # others' clusters are tight, so the threshold changes them little.
    gap = {k: median_final(study, k, "ecs_13cm") - median_final(study, k, "ecs_10cm") for k in STRATEGIES}
    assert gap[4] > 0
    assert gap[4] == max(gap.values()) and all(gap[4] > 2 * gap[k] for k in (1, 2, 3)), gap


def test_distance_travelled_frozen_strategy_lowest_segregation_highest(study, record_property):
    record_property("final distance_travelled_m", medians(study, "distance_travelled_m"))
    travelled = {k: median_final(study, k, "distance_travelled_m") for k in STRATEGIES}
    assert travelled[2] == min(travelled.values())
    assert travelled[3] == max(travelled.values())
    assert travelled[1] < travelled[4]


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced: in this reconstruction strategy 1's clusters stay small (median final ECS below strategy 2's "
    "frozen clusters). Measured figures and the hypotheses tried are in the issue note and README."))
def test_strategy1_beats_frozen_strategy2_on_ecs_after_the_full_run(study, record_property):
    record_property("S1 ecs_10cm by step", {s: round(statistics.median(at_step(r, "ecs_10cm", s) for r in study[1]), 2)
                                            for s in (20000, 40000, 80000, 120000, 160000)})
    assert median_final(study, 1, "ecs_10cm") > median_final(study, 2, "ecs_10cm")
