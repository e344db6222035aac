"""Grid expansion and validation: what a sweep is, and the 422s that name the field."""

from __future__ import annotations

import pytest

from app.live.errors import Invalid, NotFound
from app.presets import load_preset
from app.settings import Settings
from app.sweeps.spec import SweepRequest, resolve, world_with

pytestmark = pytest.mark.xdist_group("sweeps")

SETTINGS = Settings(max_runs_per_sweep=100, max_steps_per_run=5000, max_robots_per_session=60)


def test_runs_are_the_product_of_the_grid_times_the_seeds_seeds_fastest():
    spec = resolve(SweepRequest(preset="random-walk", grid={"robots": [10, 20], "p_turn": [0.01, 0.05, 0.1]},
                                seeds=2, steps=100), SETTINGS)
    tasks = spec.tasks("s1")
    assert spec.total == len(tasks) == 12
    assert [t.index for t in tasks] == list(range(12))
    assert [t.seed for t in tasks[:4]] == [0, 1, 0, 1]
    assert tasks[0].values == {"robots": 10, "p_turn": 0.01} and tasks[3].values == {"robots": 10, "p_turn": 0.05}
    assert tasks[11].world == {"robots": 20} and tasks[11].params == {"p_turn": 0.1}
    assert {(t.sweep_id, t.index) for t in tasks} == {("s1", i) for i in range(12)}
    assert spec.tasks("s1") == tasks  # stable: a resumed sweep rebuilds the same runs


def test_defaults_come_from_the_preset_and_seeds_may_be_a_list():
    spec = resolve(SweepRequest(preset="random-walk", seeds=[5, 9]), Settings())
    preset = load_preset("random-walk")
    assert spec.steps == preset.steps and spec.metrics_every == preset.metrics_every
    assert spec.total == 2 and [t.seed for t in spec.tasks("x")] == [5, 9]


def test_world_fields_resize_the_arena_and_change_the_robot_count():
    world = load_preset("random-walk").world  # a coverage arena
    w = world_with(world, {"robots": 30, "arena_size": 3.0})
    assert w.robots == 30 and w.arena.coverage is None and (w.arena.width, w.arena.height) == (3.0, 3.0)
    w = world_with(load_preset("aggregation-strategy-1").world, {"arena_width": 4.0})
    assert (w.arena.width, w.arena.height) == (4.0, 2.0)


def test_the_thesis_systematic_study_is_a_ready_sweep():
    spec = resolve(SweepRequest(sweep="aggregation-systematic"), Settings())
    assert spec.preset.startswith("aggregation-") and spec.steps == 160000 and len(spec.seeds) == 50
    assert list(spec.grid) == ["p_leave", "p_return"] and len(spec.points) == 36
    assert spec.plot == {"metric": "ecs_10cm", "param": "p_return", "group": "p_leave"}  # as Figs 5.3-5.5
    quick = resolve(SweepRequest(sweep="aggregation-systematic", seeds=2, steps=300), Settings())
    assert quick.total == 72 and quick.steps == 300 and quick.grid == spec.grid


@pytest.mark.parametrize("request_body, loc, needle", [
    ({"preset": "random-walk", "grid": {"bogus": [1]}}, ("body", "grid", "bogus"), "unknown grid parameter"),
    ({"preset": "random-walk", "grid": {"p_turn": [0.1, 2.0]}}, ("body", "grid", "p_turn"), "less than or equal"),
    ({"preset": "random-walk", "grid": {"p_turn": []}}, ("body", "grid", "p_turn"), "at least one"),
    ({"preset": "random-walk", "grid": {"p_turn": [0.1, 0.1]}}, ("body", "grid", "p_turn"), "distinct"),
    ({"preset": "random-walk", "grid": {"robots": [10, 61]}}, ("body", "grid", "robots"), "max_robots_per_session"),
    ({"preset": "random-walk", "grid": {"arena_size": [0]}}, ("body", "grid", "arena_size"), "metres"),
    ({"preset": "random-walk", "steps": 5001}, ("body", "steps"), "max_steps_per_run=5000"),
    ({"preset": "random-walk", "seeds": 101, "steps": 10}, ("body", "seeds"), "max_runs_per_sweep=100"),
    ({"preset": "random-walk", "grid": {"robots": [10, 20]}, "seeds": 51, "steps": 10}, ("body", "grid"),
     "max_runs_per_sweep=100"),
    ({"preset": "random-walk", "seeds": [1, 1]}, ("body", "seeds"), "distinct"),
    ({"grid": {"p_turn": [0.1]}}, ("body", "preset"), "needs a preset"),
])
def test_bad_grids_and_limits_name_the_field(request_body, loc, needle):
    with pytest.raises(Invalid) as e:
        resolve(SweepRequest.model_validate(request_body), SETTINGS)
    assert e.value.loc == loc and needle in e.value.message


def test_unknown_preset_or_ready_sweep_is_not_found():
    with pytest.raises(NotFound):
        resolve(SweepRequest(preset="nope"), SETTINGS)
    with pytest.raises(NotFound):
        resolve(SweepRequest(sweep="nope"), SETTINGS)


def test_a_run_keeps_at_most_max_samples_metric_samples():
    with pytest.raises(Invalid) as e:
        resolve(SweepRequest(preset="random-walk", steps=200_002, metrics_every=2), Settings())
    assert e.value.loc == ("body", "metrics_every") and "100001 samples per run" in e.value.message
    assert resolve(SweepRequest(preset="random-walk", steps=200_000, metrics_every=2), Settings()).steps == 200_000
