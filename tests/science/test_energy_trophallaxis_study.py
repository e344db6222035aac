"""The predictions of 001 Sec. 12.5.8-12.5.9 (energy trophallaxis, a thought
experiment the chapter never ran) on their presets, 300 simulated seconds,
medians over seeds: a trail between the station and the working site,
station energy reaching the work through robots that never visit a station,
a homeostatic set point that moves with theta_recharge, and a liar who cannot
lie under the honest signal, set against the information-trophallaxis liar."""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from app.batch import Job, at_step, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("energy_trophallaxis")]

STEPS = 3000  # 300 s: the mean energy has reached its set point by about step 1500
SEEDS = range(3)
SETPOINT_SEEDS = range(2)
THETAS = (20, 40, 60)
MAIN, RANDOM, PLACEBO = "energy-trophallaxis", "energy-trophallaxis-random", "energy-trophallaxis-placebo"
NO_TRANSFER, LIAR, CLAIMED = ("energy-trophallaxis-no-transfer", "energy-trophallaxis-liar",
                              "energy-trophallaxis-liar-claimed")
INFO_STEPS = 1000  # the information-trophallaxis pair, compared at 100 s as in its own study


def _setpoint(t: int) -> str:
    return f"energy-trophallaxis-setpoint-{t}"


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    jobs = [Job(p, s, steps=STEPS) for p in (MAIN, RANDOM, PLACEBO, CLAIMED) for s in SEEDS]
    jobs += [Job(p, s, steps=STEPS) for p in (NO_TRANSFER, *map(_setpoint, THETAS)) for s in SETPOINT_SEEDS]
    jobs += [Job(LIAR, 0, steps=STEPS)]
    jobs += [Job(p, s, steps=INFO_STEPS) for p in ("trophallaxis-cleaning", "trophallaxis-liar") for s in SEEDS]
    out: dict[str, list[dict]] = {}
    for r in run_many(jobs):
        out.setdefault(r["preset"], []).append(r)
    return out


def _median(results, metric):
    return statistics.median(r["final"][metric] for r in results)


def _late(result, metric="mean_energy"):
    """The second half of the run's series (after the approach to the set point)."""
    series = result["series"]
    return np.asarray([v for s, v in zip(series["step"], series[metric], strict=True) if s >= STEPS // 2])


def test_energy_is_conserved_in_every_run(runs):
    for preset, rs in runs.items():
        if preset.startswith("energy-"):
            for r in rs:
                assert r["final"]["conservation_error"] < 1e-9, (preset, r["seed"])
                assert r["final"]["charged_total"] > 0 and r["final"]["consumed_total"] > 0


def test_a_trail_forms_between_the_station_and_the_working_site(runs, record_property):
    got = {p: [round(r["final"]["trail_contrast"], 3) for r in runs[p]] for p in (MAIN, RANDOM, PLACEBO)}
    record_property("trail contrast (corridor / off-corridor occupancy): blink, random, idle working site", got)
    assert statistics.median(got[MAIN]) >= 1.15
    assert min(got[MAIN]) > max(got[RANDOM]) and min(got[MAIN]) > max(got[PLACEBO])


def test_station_energy_reaches_the_work_through_robots_that_never_visit_a_station(runs, record_property):
    main = runs[MAIN]
    record_property("station energy spent working (units): all, by robots that never charged; share",
                    [(round(r["final"]["work_from_station"]), round(r["final"]["work_from_station_never_charged"]),
                      round(r["final"]["never_charged_work_share"], 2)) for r in main])
    record_property("robots that ever visited a station (share)", [r["final"]["visited_fraction"] for r in main])
    record_property("depleted robots at the end: with transfers, without",
                    ([r["final"]["depleted_fraction"] for r in main],
                     [r["final"]["depleted_fraction"] for r in runs[NO_TRANSFER]]))
    for r in main:
        assert r["final"]["work_from_station_never_charged"] > 50.0
        assert r["final"]["never_charged_work_share"] >= 0.5
        assert r["final"]["visited_fraction"] < 0.5  # most robots never see a station
    for r in runs[NO_TRANSFER]:  # the control: without transfers only visitors carry station energy
        assert r["final"]["work_from_station_never_charged"] == 0.0


def test_the_mean_energy_settles_near_a_set_point_that_moves_with_theta_recharge(runs, record_property):
    late = {t: [_late(r) for r in runs[_setpoint(t)]] for t in THETAS}
    record_property("mean energy over 150-300 s (mean, sd) for theta_recharge 20, 40, 60",
                    {t: [(round(float(x.mean()), 1), round(float(x.std()), 1)) for x in late[t]] for t in THETAS})
    means = [statistics.median(float(x.mean()) for x in late[t]) for t in THETAS]
    for t, xs in late.items():
        for x in xs:
            assert abs(x.mean() - t) <= 0.1 * t + 1.0  # near theta_recharge
            assert x.std() <= 5.0  # settled: small swings about it
            half = len(x) // 2
            for part in (x[:half], x[half:]):  # and it stays there
                assert abs(part.mean() - t) <= 0.15 * t + 1.0
    assert means[0] < means[1] < means[2]
    main = [float(_late(r).mean()) for r in runs[MAIN]]
    record_property("main preset (theta 30, margin 10): mean energy over 150-300 s", [round(m, 1) for m in main])
    for m in main:  # with the hysteresis the set point sits between theta and theta + margin
        assert 30.0 <= m <= 40.0


def test_a_liar_cannot_lie_with_the_honest_signal_unlike_the_information_liar(runs, record_property):
    main0 = next(r for r in runs[MAIN] if r["seed"] == 0)
    liar = runs[LIAR][0]
    assert liar["final"]["liar_claim_error"] == 0.0  # it shows what it holds: by construction
    assert liar["series"] == main0["series"]  # so the run is the honest swarm's, metric for metric

    claimed = runs[CLAIMED]
    late = {p: statistics.median(float(_late(r).mean()) for r in runs[p]) for p in (MAIN, CLAIMED)}
    work = {p: _median(runs[p], "work_from_station") for p in (MAIN, CLAIMED)}
    clean = statistics.median(at_step(r, "dirt_delivered", INFO_STEPS) for r in runs["trophallaxis-cleaning"])
    lied = statistics.median(at_step(r, "dirt_delivered", INFO_STEPS) for r in runs["trophallaxis-liar"])
    record_property("liar's claim error (units) with a software LED", [r["final"]["liar_claim_error"] for r in claimed])
    record_property("mean energy 150-300 s: honest swarm, lying LED", (round(late[MAIN], 1), round(late[CLAIMED], 1)))
    record_property("station energy spent working: honest swarm, lying LED", (round(work[MAIN]), round(work[CLAIMED])))
    record_property(f"information trophallaxis, dirt delivered at step {INFO_STEPS} (medians): healthy, liar",
                    (clean, lied))
    for r in claimed:
        assert r["final"]["liar_claim_error"] > 50.0  # the software LED does lie
        assert r["final"]["depleted_fraction"] == 0.0
    assert late[CLAIMED] >= 0.85 * late[MAIN]  # a lying LED misdirects but injects no energy: small harm
    assert lied < 0.5 * clean  # the information liar's value enters the exchange: it ruins the task


def test_the_swarm_commutes_between_station_and_work_as_one_crowd(runs, record_property):
    """Not a prediction of the chapter: what forms instead of a standing trail.
    Both rules steer a robot toward a neighbour, so the swarm stays one crowd;
    transfers even out its energy, so its robots cross theta_recharge together."""
    sd = {p: [round(float(_late(r, "axis_position").std()), 3) for r in runs[p]] for p in (MAIN, RANDOM)}
    swing = [(round(float(_late(r, "hungry_fraction").min()), 2), round(float(_late(r, "hungry_fraction").max()), 2))
             for r in runs[MAIN]]
    record_property("sd of the median position on the station (0) - work (1) line, 150-300 s: blink, random", sd)
    record_property("share of robots seeking energy, 150-300 s (min, max): blink", swing)
    assert min(sd[MAIN]) >= 0.08 and min(sd[MAIN]) > 4 * max(sd[RANDOM])
    for lo, hi in swing:
        assert lo <= 0.05 and hi >= 0.95


@pytest.mark.xfail(strict=True, reason=(
    "Not reproduced: the chapter expects a turn-over of individuals (some robots seeking energy while others "
    "work, a standing trail between them). Here the whole swarm turns over at once: over 150-300 s the share of "
    "robots seeking energy swings between 0.00 and 0.99-1.00 in every run of the main preset (and 0.00-0.03 to "
    "1.00 with the chapter's rule, theta 20 and 40), while the crowd's median position on the station-work line "
    "swings between 0.30 and 0.65-0.76. Lower D (0.05, 0.01) did not break the synchrony. Figures in the README."))
def test_turn_over_is_individual_some_robots_seek_while_others_work(runs, record_property):
    for r in runs[MAIN]:
        h = _late(r, "hungry_fraction")
        assert h.min() >= 0.1 and h.max() <= 0.9
