"""Physical cooperation on its presets, with the shortest runs in which each
finding shows: Kube & Zhang's box pushing (004, Sec. 4.3; two simulated
minutes for locating the box, five for pushing it) and cooperative
transport (001 Sec. 12.3.2; one minute) and stick pulling (001 Sec.
12.3.2; five minutes per gripping time). All runs go in one batch on the
process pool."""

from __future__ import annotations

import statistics

import pytest

from app.batch import Job, run_many

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("box-pushing")]

SEEDS = range(6)
TWO_MINUTES = 1200  # steps of 0.1 s
PUSH_STEPS = 3000  # five minutes: in 150 s half the runs were still waiting for three pushers on the right side
TRANSPORT_STEPS = 600
STICK_STEPS = 3000
GRIP_TIMES = (1.0, 20.0, 1e6)  # s: too short, medium, endless


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    plan = [("box-pushing-fig5", SEEDS, TWO_MINUTES), ("box-pushing-room-20x18", SEEDS, TWO_MINUTES),
            ("box-pushing-room-16x10", SEEDS, PUSH_STEPS), ("box-pushing-one-robot", range(3), PUSH_STEPS),
            ("box-pushing-two-robots", range(3), PUSH_STEPS), ("cooperative-transport", range(4), TRANSPORT_STEPS),
            ("cooperative-transport-one-robot", range(3), TRANSPORT_STEPS),
            ("stick-pulling-one-robot", range(2), STICK_STEPS)]
    jobs = [Job(p, s, steps) for p, seeds, steps in plan for s in seeds]
    jobs += [Job("stick-pulling", s, STICK_STEPS, {"grip_time": g}) for g in GRIP_TIMES for s in range(4)]
    jobs += [Job("stick-pulling-six-robots", s, STICK_STEPS, {"grip_time": 1e6}) for s in range(3)]
    results = run_many(jobs)
    out = {p: [r for r in results if r["preset"] == p] for p, _, _ in plan}
    out["stick-pulling-six-robots"] = [r for r in results if r["preset"] == "stick-pulling-six-robots"]
    for g in GRIP_TIMES:
        out[f"stick-pulling@{g:g}"] = [r for r in results
                                       if r["preset"] == "stick-pulling" and r["overrides"].get("grip_time") == g]
    return out


def finals(runs, preset: str, metric: str) -> list[float]:
    return [round(r["final"][metric], 2) for r in runs[preset]]


def test_fig5_ten_robots_find_the_box_and_spread_round_its_sides_in_two_minutes(runs, record_property):
    contact = finals(runs, "box-pushing-fig5", "robots_in_contact")
    sides = finals(runs, "box-pushing-fig5", "box_sides_occupied")
    found = finals(runs, "box-pushing-fig5", "time_to_find_box_s")
    record_property("robots at the box side after 120 s", contact)
    record_property("box sides occupied after 120 s", sides)
    record_property("first detection (s)", found)
    assert all(0 <= t < 120 for t in found)
    assert statistics.median(contact) >= 6  # most of the ten hold a spot on a box side
    assert statistics.median(sides) >= 3  # latecomers moved on to free spots round the box
    assert min(sides) >= 2


def test_six_robots_locate_the_box_19_feet_away_in_under_two_minutes(runs, record_property):
    found = finals(runs, "box-pushing-room-20x18", "time_to_find_box_s")
    record_property("first detection in the 20 x 18 ft room (s, -1 = not found)", found)
    # the paper: "in each of the three trials"
    assert all(0 < t < 120 for t in found)


def test_one_or_two_robots_cannot_move_the_box(runs, record_property):
    for preset in ("box-pushing-one-robot", "box-pushing-two-robots"):
        moved = finals(runs, preset, "box_moved_m")
        record_property(f"{preset}: box moved (m) in 300 s", moved)
        assert max(moved) < 0.02, preset
        assert all(t >= 0 for t in finals(runs, preset, "time_to_find_box_s")), preset  # they did reach it


def test_ten_robots_move_the_box_toward_the_goal(runs, record_property):
    toward = finals(runs, "box-pushing-room-16x10", "box_displacement_to_goal_m")
    at_goal = finals(runs, "box-pushing-room-16x10", "time_to_goal_s")
    record_property("box displacement toward the goal (m) in 300 s", toward)
    record_property("time to goal (s, -1 = not reached)", at_goal)
    assert min(toward) > 0.3
    assert statistics.median(toward) > 1.0  # of the 1.6 m from the start to the goal light
    assert sum(t > 0 for t in at_goal) >= 4


def test_a_group_transports_the_object_to_the_nest_one_robot_cannot(runs, record_property):
    group = finals(runs, "cooperative-transport", "objects_transported")
    first = finals(runs, "cooperative-transport", "time_to_nest_s")
    alone = finals(runs, "cooperative-transport-one-robot", "object_moved_m")
    record_property("8 s-bots: objects transported in 60 s", group)
    record_property("8 s-bots: first delivery (s)", first)
    record_property("1 s-bot: object moved (m) in 60 s", alone)
    assert all(k >= 1 for k in group)
    assert max(alone) < 0.01
    assert all(g >= 1 for g in finals(runs, "cooperative-transport-one-robot", "grips"))  # it did grip


def test_stick_pulling_rate_depends_on_the_gripping_time_and_needs_two_robots(runs, record_property):
    rate = {g: finals(runs, f"stick-pulling@{g:g}", "pulled_per_minute") for g in GRIP_TIMES}
    record_property("sticks pulled per minute by gripping time (4 robots, 4 sticks, 5 min)",
                    {f"{g:g} s": v for g, v in rate.items()})
    med = {g: statistics.median(v) for g, v in rate.items()}
    alone = finals(runs, "stick-pulling-one-robot", "sticks_pulled")
    record_property("one robot: sticks pulled, time-outs in 5 min",
                    list(zip(alone, finals(runs, "stick-pulling-one-robot", "timeouts"), strict=True)))
    # collaboration happens: a lone robot lifts sticks and times out, never pulls one; teams do
    assert alone == [0.0, 0.0] and min(finals(runs, "stick-pulling-one-robot", "timeouts")) >= 3
    assert all(c > 0 for c in finals(runs, "stick-pulling@20", "collaborations"))
    assert med[20.0] >= 1.0
    assert med[20.0] > 2 * med[1.0]  # too short a wait: the helper rarely arrives in time
    assert med[20.0] > 3 * med[1e6]  # an endless wait: four robots end up each holding one of four sticks


def test_stick_pulling_with_more_robots_than_sticks_survives_an_endless_wait(runs, record_property):
    six = finals(runs, "stick-pulling-six-robots", "pulled_per_minute")
    four = finals(runs, "stick-pulling@1e+06", "pulled_per_minute")
    record_property("endless gripping time, sticks per minute: 6 robots / 4 robots", (six, four))
    assert statistics.median(six) >= 2.0
    assert statistics.median(six) > 5 * max(statistics.median(four), 0.1)
