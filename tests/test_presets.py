import tomllib

import pytest

from app import presets as presets_mod
from app.presets import PresetError, build_simulation, load_preset, parse_preset, preset_ids

IDS = preset_ids()


def test_the_studys_presets_exist():
    for k in (1, 2, 3, 4):
        assert f"aggregation-strategy-{k}" in IDS
        assert f"aggregation-arena-100-strategy-{k}" in IDS
        assert f"aggregation-arena-400-strategy-{k}" in IDS
    assert "random-walk" in IDS


@pytest.mark.parametrize("preset_id", IDS)
def test_every_preset_loads_names_its_reference_and_finding(preset_id):
    p = load_preset(preset_id)
    assert p.id == preset_id
    assert ".txt" in p.reference or "seeds" in p.reference
    assert p.expect is not None and p.expect.finding
    sim = build_simulation(p, robots=min(p.world.robots, 20))
    sim.step()


def test_strategy_presets_set_the_studys_probabilities_and_setup():
    want = {1: (1e-4, 1e-3), 2: (0.0, None), 3: (None, 0.0), 4: (1.0, 1.0)}
    for k, (leave, ret) in want.items():
        p = load_preset(f"aggregation-strategy-{k}")
        params = p.resolved_params()
        assert leave is None or params.p_leave == leave
        assert ret is None or params.p_return == ret
        assert (p.world.robots, p.world.arena.width, p.world.arena.height) == (20, 2.0, 2.0)
        assert (p.dt, p.steps, p.world.robot_model) == (0.1, 160000, "sbot")
    assert load_preset("aggregation-arena-100-strategy-1").world.arena.width == 1.0
    assert load_preset("aggregation-arena-400-strategy-3").resolved_params().p_return == 0.0


def _base() -> dict:
    return tomllib.loads((presets_mod.PRESETS_DIR / "aggregation-strategy-1.toml").read_text())


def test_preset_with_unknown_key_is_rejected_naming_it():
    data = _base()
    data["world"]["robtos"] = 5
    with pytest.raises(PresetError, match=r"world\.robtos"):
        parse_preset(data)
    data = _base()
    data["stpes"] = 5
    with pytest.raises(PresetError, match="stpes"):
        parse_preset(data)


def test_preset_with_out_of_range_value_is_rejected_naming_it():
    data = _base()
    data["params"]["p_leave"] = 1.5
    with pytest.raises(PresetError, match="p_leave"):
        parse_preset(data)
    data = _base()
    data["world"]["robots"] = -1
    with pytest.raises(PresetError, match=r"world\.robots"):
        parse_preset(data)
    data = _base()
    data["params"]["p_lave"] = 0.1
    with pytest.raises(PresetError, match="p_lave"):
        parse_preset(data)


def test_unknown_preset_is_a_clear_error():
    with pytest.raises(PresetError, match="unknown preset 'nope'"):
        load_preset("nope")


def test_random_walk_arena_grows_to_keep_15_percent_coverage():
    import math

    p = load_preset("random-walk")
    for n in (20, 1000):
        sim = build_simulation(p, robots=n)
        w, h = (2 * s for s in sim.half_size)
        assert n * math.pi * sim.model.radius**2 / (w * h) == pytest.approx(0.15)


def test_overrides_are_validated():
    p = load_preset("aggregation-strategy-1")
    with pytest.raises(PresetError, match="unknown parameter 'nope'"):
        build_simulation(p, overrides={"nope": 1})
    with pytest.raises(PresetError, match="p_return"):
        build_simulation(p, overrides={"p_return": -0.1})
    assert build_simulation(p, overrides={"p_return": 0.5}).params.p_return == 0.5


def test_preset_events_are_scheduled_at_their_step_or_time():
    data = _base()
    data["world"]["barriers"] = [{"id": "gate", "start": [0.0, -1.0], "end": [0.0, 1.0]}]
    data["events"] = [
        {"at_step": 2, "action": "kill_robots", "robots": [0, 1]},
        {"at_time": 0.5, "action": "remove_barrier", "barrier": "gate"},
        {"at_step": 3, "action": "set_params", "params": {"p_leave": 0.5}},
        {"at_step": 4, "action": "add_robots", "count": 2},
    ]
    sim = build_simulation(parse_preset(data))
    for _ in range(6):
        sim.step()
    assert [(e["step"], e["kind"]) for e in sim.command_log] == [
        (2, "kill_robots"), (3, "set_params"), (4, "add_robots"), (5, "remove_barrier")]
    assert sim.swarm.n == 22 and sim.swarm.n_alive == 20 and sim.params.p_leave == 0.5
    assert sim.barriers == []


def test_event_needs_exactly_one_time():
    data = _base()
    data["events"] = [{"action": "kill_robots", "robots": [0]}]
    with pytest.raises(PresetError, match="exactly one of at_step or at_time"):
        parse_preset(data)
