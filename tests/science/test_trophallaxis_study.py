"""The trophallaxis findings of 001 Sec. 12.5 (Schmickl and Crailsheim) on
their presets, in the shortest runs in which each shows, medians over
seeds (the chapter gives maps, not numbers: the checks are orderings and
clear margins)."""

from __future__ import annotations

import statistics

import pytest

from app.batch import Job, at_step, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("trophallaxis")]

SEEDS = range(3)
CLEAN_STEPS = 1300  # 130 simulated seconds
SHORT_STEPS = 1000  # runs compared at step 1000 only (random walkers, liar)
STICKY_STEPS = 1300
CLEANING = ("trophallaxis-cleaning", "trophallaxis-cleaning-random", "trophallaxis-cleaning-hop-count",
            "trophallaxis-false-positive", "trophallaxis-liar")
GATES = ("trophallaxis-gates", "trophallaxis-gates-asymmetric-mild", "trophallaxis-gates-asymmetric")
TWO_DUMPS = ("trophallaxis-two-dumps-strong", "trophallaxis-two-dumps-weak")
DENSITY = ("trophallaxis-density-25", "trophallaxis-density-250")  # 4% and 36% coverage, one seed each
PERCEPTION = ("trophallaxis-perception", "trophallaxis-perception-hop-count")
RATIO_SERIES = ("trophallaxis-perception-ratio-1", "trophallaxis-perception", "trophallaxis-perception-ratio-3")
PERCEPTION_SEEDS = range(2)
STICKY = ("trophallaxis-sticky-k0", "trophallaxis-sticky-k10", "trophallaxis-sticky-k35")


def _median(results, metric, step=None):
    return statistics.median(r["final"][metric] if step is None else at_step(r, metric, step) for r in results)


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    short = {"trophallaxis-cleaning-random", "trophallaxis-liar"}
    jobs = [Job(p, s, steps=SHORT_STEPS if p in short else CLEAN_STEPS) for p in CLEANING for s in SEEDS]
    jobs += [Job(p, s, steps=STICKY_STEPS) for p in STICKY for s in SEEDS]
    jobs += [Job(p, s, steps=SHORT_STEPS) for p in {*PERCEPTION, *RATIO_SERIES} for s in PERCEPTION_SEEDS]
    jobs += [Job(p, s, steps=SHORT_STEPS) for p in GATES for s in SEEDS]
    jobs += [Job(p, s, steps=SHORT_STEPS) for p in TWO_DUMPS for s in PERCEPTION_SEEDS]
    jobs = [Job(p, 0, steps=SHORT_STEPS) for p in DENSITY] + jobs  # the longest runs first
    out: dict[str, list[dict]] = {}
    for r in run_many(jobs):
        out.setdefault(r["preset"], []).append(r)
    return out


def test_cleaning_completes_all_dirt_reaches_the_dump(runs, record_property):
    rs = runs["trophallaxis-cleaning"]
    record_property("time to clean (s)", [r["final"]["time_to_clean_s"] for r in rs])
    record_property("hop-count time to clean (s)",
                    [r["final"]["time_to_clean_s"] for r in runs["trophallaxis-cleaning-hop-count"]])
    for r in rs:
        assert r["final"]["dirt_remaining"] == 0 and r["final"]["dirt_delivered"] == 40
        assert 0 < r["final"]["time_to_clean_s"] <= CLEAN_STEPS * 0.1
        assert r["final"]["exchange_error"] < 1e-6  # the exchange conserves nectar (float rounding only)


def test_gradients_deliver_far_more_dirt_than_random_walkers(runs, record_property):
    step = SHORT_STEPS
    troph = _median(runs["trophallaxis-cleaning"], "dirt_delivered", step)
    rand = _median(runs["trophallaxis-cleaning-random"], "dirt_delivered", step)
    record_property(f"dirt delivered at step {step}, trophallaxis vs random", (troph, rand))
    assert troph >= 30 and troph > 4 * max(rand, 1.0)


def test_a_gradient_forms_from_dirt_to_dump(runs, record_property):
    rs = runs["trophallaxis-cleaning"]
    step = 500  # dirt remains: both gradients are fed
    c1, c2 = _median(rs, "x1_dirt_corr", step), _median(rs, "x2_dump_corr", step)
    c1_0, c2_0 = _median(rs, "x1_dirt_corr", 0), _median(rs, "x2_dump_corr", 0)
    record_property("corr(x1, closeness to dirt), corr(x2, closeness to dump) at step 500",
                    (round(c1, 2), round(c2, 2)))
    assert c1_0 == 0.0 and c2_0 == 0.0  # no nectar at the start
    assert c1 > 0.5 and c2 > 0.7


def test_gates_symmetric_gates_share_the_trail_and_the_shorter_path_wins(runs, record_property):
    sym = [r["final"]["trail_left_share"] for r in runs["trophallaxis-gates"]]
    asym = [r["final"]["trail_left_share"] for r in runs["trophallaxis-gates-asymmetric"]]
    record_property(f"share of loaded crossings through the left gate at step {SHORT_STEPS}: symmetric, asymmetric",
                    (sym, asym))
    for r in runs["trophallaxis-gates"] + runs["trophallaxis-gates-asymmetric"]:
        assert r["final"]["trail_crossings"] >= 20  # trails through the gates carry dirt
    assert 0.35 <= statistics.median(sym) <= 0.65
    assert statistics.median(asym) >= 0.7 and min(asym) > max(sym)


def test_cleaning_performance_peaks_at_an_intermediate_density(runs, record_property):
    mid = _median(runs["trophallaxis-cleaning"], "dirt_delivered", SHORT_STEPS)
    sparse = runs["trophallaxis-density-25"][0]["final"]["dirt_delivered"]
    dense = runs["trophallaxis-density-250"][0]["final"]["dirt_delivered"]
    record_property(f"dirt delivered at step {SHORT_STEPS} with 25, 100, 250 robots (4, 14, 36% coverage)",
                    (sparse, mid, dense))
    assert mid > 1.5 * sparse and mid > 1.5 * dense


def test_a_false_positive_robot_is_overruled_and_a_liar_harms(runs, record_property):
    base = _median(runs["trophallaxis-cleaning"], "time_to_clean_s")
    fp = _median(runs["trophallaxis-false-positive"], "time_to_clean_s")
    step = SHORT_STEPS
    d_fp = _median(runs["trophallaxis-false-positive"], "dirt_delivered", step)
    d_liar = _median(runs["trophallaxis-liar"], "dirt_delivered", step)
    record_property("time to clean (s): healthy vs false positive", (base, fp))
    record_property(f"dirt delivered at step {step}: false positive vs liar", (d_fp, d_liar))
    assert 0 < fp <= 1.25 * base  # overruled: the swarm still cleans, barely slower
    assert d_liar < 0.5 * d_fp  # the liar harms far more


def test_adaptive_consumption_keeps_loaded_robots_off_sticky_patches(runs, record_property):
    share = {p: _median(runs[p], "loaded_on_sticky_share") for p in STICKY}
    record_property("share of loaded robot-steps on the sticky patch (k = 0, 10, 35)",
                    [round(share[p], 3) for p in STICKY])
    k0, k10, k35 = (share[p] for p in STICKY)
    assert k10 < 0.9 * k0 and k35 < 0.6 * k0


def test_strongly_sticky_patches_send_the_swarm_to_the_farther_dump(runs, record_property):
    got = {p: [(r["final"]["delivered_dump_0"], r["final"]["delivered_dump_1"]) for r in runs[p]] for p in TWO_DUMPS}
    record_property(f"delivered (near dump, far dump) at step {SHORT_STEPS}: strongly, weakly sticky",
                    (got[TWO_DUMPS[0]], got[TWO_DUMPS[1]]))
    for near, far in got["trophallaxis-two-dumps-strong"]:
        assert far > near and near + far >= 15
    for near, far in got["trophallaxis-two-dumps-weak"]:
        assert near > 2 * far


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced: on one sticky patch across the direct path, k = 10 cleans no faster than k = 0 "
    "(median time to clean about equal, ~115-125 s; k = 35 is slower). Loaded robots do avoid the patch "
    "(the test above), but the detour costs about what the patch costs. Figures in the README."))
def test_adaptive_consumption_cleans_at_least_10_percent_faster_on_sticky_patches(runs, record_property):
    t = {p: [r["final"]["time_to_clean_s"] for r in runs[p]] for p in STICKY}
    record_property("time to clean (s) per seed (k = 0, 10, 35)", [t[p] for p in STICKY])
    k0, k10 = (_median(runs[p], "time_to_clean_s") for p in STICKY[:2])
    assert k0 > 0 and 0 < k10 <= 0.9 * k0


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced: with two spots (r 4 and 8 cm, counting circles of 10 cm) the trophallaxis swarm does not "
    "choose the bigger spot: about 13-14% of the robots end in each counting zone (medians of 2 seeds at step "
    "1000; the same at 2000, and with hop count). The spots do not fill: robots chase their best neighbour, "
    "and escape turns scatter them near the peak; theta_aggregation 1, 5, 20 and c_1 0.003 changed nothing. "
    "Figures in the README."))
def test_collective_perception_most_robots_choose_the_bigger_spot(runs, record_property):
    troph = [_median(runs["trophallaxis-perception"], f"share_at_spot_{z}") for z in (0, 1)]
    hop = [_median(runs["trophallaxis-perception-hop-count"], f"share_at_spot_{z}") for z in (0, 1)]
    record_property("share in the counting zones (small, big): trophallaxis, hop count", (troph, hop))
    assert troph[1] > 2 * troph[0] and troph[1] > 0.3


def test_gates_a_milder_asymmetry_gives_a_milder_preference(runs, record_property):
    shares = {p: _median(runs[p], "trail_left_share") for p in GATES}
    record_property("median trail share through the shorter gate: symmetric, mild, strong", list(shares.values()))
    sym, mild, strong = (shares[p] for p in GATES)
    assert mild > 0.55 and sym < mild < strong


def test_collective_perception_the_split_grows_with_the_size_ratio(runs, record_property):
    split = {}
    for p in RATIO_SERIES:
        big, small = _median(runs[p], "share_at_spot_1"), _median(runs[p], "share_at_spot_0")
        split[p] = big / max(small, 0.01)
    record_property("big / small share over radius ratios 1, 2, 3", [round(v, 2) for v in split.values()])
    equal, _, three = (split[p] for p in RATIO_SERIES)
    assert 0.6 < equal < 1.6 and three > 1.3 and three > equal
