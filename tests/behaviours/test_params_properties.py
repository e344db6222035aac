"""Properties of every registered behaviour's parameters, drawn from its Params model alone
(bounds ge/gt/le/lt, Literal choices, bools; nothing written per behaviour):

- a set that validates runs 200 steps of one of the behaviour's presets (at most 20 robots)
  without an exception, a division by zero or an invalid float operation, and with no NaN or inf
  in the robots' state or the behaviour's memory;
- a set with a value outside its field's rule is rejected by ``validate_params``, and by a
  params PATCH over the API, with that field named in the error's loc.

Cross-field rules (ordered thresholds, capacities) may still reject a set of in-bounds values;
then the rejection must name a field too. Derandomized, so CI draws the same sets every time.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from functools import cache
from typing import Any, Literal, get_args, get_origin

import annotated_types as at
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from app.behaviours import registry
from app.live.errors import Invalid, validate_params
from app.presets import Preset, build_simulation, list_presets

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from app.api.app import create_app
from app.settings import Settings

BEHAVIOURS = sorted(registry())
STEPS = 200
MAX_ROBOTS = 20
# simulating examples per behaviour (~0.2 s each); SWARMLAB_PROPERTY_EXAMPLES=50 for a deeper local search
RUN_EXAMPLES = int(os.environ.get("SWARMLAB_PROPERTY_EXAMPLES", "8"))
MIN_RUNS = 4  # of them, at least this many must run with drawn values left after cross-field rejections
REJECT_EXAMPLES = 40  # validation only: cheap
API_EXAMPLES = 10  # a PATCH each
FUZZ = dict(deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))


def bounds(info: FieldInfo) -> tuple[float | None, bool, float | None, bool]:
    """(low, low inclusive, high, high inclusive) from the field's annotated-types metadata."""
    lo = hi = None
    lo_in = hi_in = True
    for m in info.metadata:
        if isinstance(m, at.Ge):
            lo, lo_in = m.ge, True
        elif isinstance(m, at.Gt):
            lo, lo_in = m.gt, False
        elif isinstance(m, at.Le):
            hi, hi_in = m.le, True
        elif isinstance(m, at.Lt):
            hi, hi_in = m.lt, False
    return lo, lo_in, hi, hi_in


def valid_values(info: FieldInfo) -> st.SearchStrategy[Any]:
    """Values the field's own rule accepts, edges included."""
    ann = info.annotation
    if get_origin(ann) is Literal:
        return st.sampled_from(get_args(ann))
    if ann is bool:
        return st.booleans()
    lo, lo_in, hi, hi_in = bounds(info)
    if ann is int:
        low = None if lo is None else math.ceil(lo) if lo_in else math.floor(lo) + 1
        high = None if hi is None else math.floor(hi) if hi_in else math.ceil(hi) - 1
        edges = [v for v in (low, high) if v is not None]
        return st.one_of(st.sampled_from(edges), st.integers(low, high)) if edges else st.integers(low, high)
    if ann is float:
        edges = [v for v, inc in ((lo, lo_in), (hi, hi_in)) if v is not None and inc]
        inner = st.floats(lo, hi, exclude_min=not lo_in, exclude_max=not hi_in, allow_nan=False, allow_infinity=False)
        return st.one_of(st.sampled_from([float(e) for e in edges]), inner) if edges else inner
    raise AssertionError(f"no strategy for a field of type {ann!r}: extend valid_values()")


def invalid_values(info: FieldInfo) -> st.SearchStrategy[Any]:
    """Values the field's own rule rejects: past a bound, NaN and inf, an unknown choice, a wrong type."""
    ann = info.annotation
    if get_origin(ann) is Literal:
        return st.sampled_from(["no-such-choice", 3, None])
    if ann is bool:
        return st.sampled_from([2.5, "maybe", None])
    lo, lo_in, hi, hi_in = bounds(info)
    out: list[st.SearchStrategy[Any]] = [st.sampled_from(["ten", None])]
    if ann is float:
        out.append(st.sampled_from([math.nan, math.inf, -math.inf]))
    if lo is not None:
        below = st.floats(max_value=lo, exclude_max=lo_in, allow_nan=False, allow_infinity=False)
        out.append(below.map(math.floor).filter(lambda v: v < lo or (v == lo and not lo_in)) if ann is int else below)
    if hi is not None:
        above = st.floats(min_value=hi, exclude_min=hi_in, allow_nan=False, allow_infinity=False)
        out.append(above.map(math.ceil).filter(lambda v: v > hi or (v == hi and not hi_in)) if ann is int else above)
    return st.one_of(out)


def valid_overrides(params: type[BaseModel]) -> st.SearchStrategy[dict[str, Any]]:
    """A few to all fields, each within its own rule."""
    fields = params.model_fields
    return st.lists(st.sampled_from(sorted(fields)), min_size=1, max_size=len(fields), unique=True).flatmap(
        lambda names: st.fixed_dictionaries({n: valid_values(fields[n]) for n in names}))


def one_bad_override(params: type[BaseModel]) -> st.SearchStrategy[tuple[str, dict[str, Any]]]:
    """(the bad field, overrides): in-bounds values for some fields and one value its field rejects."""
    fields = params.model_fields
    return st.sampled_from(sorted(fields)).flatmap(lambda bad: st.tuples(
        st.just(bad), valid_overrides(params).flatmap(
            lambda good: invalid_values(fields[bad]).map(lambda v: {**good, bad: v}))))


@cache
def presets_of(name: str) -> tuple[Preset, ...]:
    return tuple(p for p in list_presets() if p.behaviour == name)


def non_finite(sim: Any) -> list[str]:
    """Names of the state arrays holding a NaN or an inf: robots' pose, LEDs, energy, behaviour memory."""
    sw = sim.swarm
    arrays = {"pos": sw.pos, "heading": sw.heading, "led": sw.led, "energy": sw.energy}
    if dataclasses.is_dataclass(sim.mem):
        arrays |= {f"mem.{f.name}": getattr(sim.mem, f.name) for f in dataclasses.fields(sim.mem)}
    return [k for k, a in arrays.items() if isinstance(a, np.ndarray) and a.dtype.kind in "fc"
            and not np.isfinite(a).all()]


def assert_names_a_field(err: Invalid, params: type[BaseModel], expected: str | None = None) -> None:
    assert err.loc[:2] == ("body", "params"), err.loc
    named = err.loc[2] if len(err.loc) > 2 else None
    if expected is not None:
        assert named == expected, f"{err.message!r} names {named!r}, not {expected!r}"
    elif named not in params.model_fields:  # a cross-field rule: its message must name a field
        assert any(f in err.message for f in params.model_fields), err.message


def culprit(err: Invalid, overrides: dict[str, Any]) -> str:
    """The override a rejection blames: the field in its loc, else the first one its message names."""
    if len(err.loc) > 2 and err.loc[2] in overrides:
        return str(err.loc[2])
    named = sorted((err.message.find(k), k) for k in overrides if k in err.message)
    return named[0][1] if named else next(iter(overrides))


@pytest.mark.slow
@pytest.mark.xdist_group("fuzz")
@pytest.mark.parametrize("name", BEHAVIOURS)
def test_any_valid_params_run_200_steps_with_finite_state(name):
    cls = registry()[name]

    @settings(max_examples=RUN_EXAMPLES, **FUZZ)
    @given(overrides=valid_overrides(cls.Params), preset=st.sampled_from(presets_of(name)),
           seed=st.integers(0, 2**16))
    def run(overrides, preset, seed):
        # a cross-field rule (ordered thresholds, capacities) may reject in-bounds values: the rejection must
        # name a field; then the named (or first mentioned) field is dropped and the rest tried again
        while True:
            try:
                validate_params(cls.Params, overrides, preset.params)
                break
            except Invalid as e:
                assert_names_a_field(e, cls.Params)
                rejected.append(dict(overrides))
                overrides = {k: v for k, v in overrides.items() if k != culprit(e, overrides)}
        ran.append(overrides)
        sim = build_simulation(preset, seed=seed, robots=min(preset.world.robots, MAX_ROBOTS), overrides=overrides)
        # a division by zero or a NaN made (and cast to int, where no isfinite sees it) raises; an overflow
        # that is clipped right after (a ratio to a tiny positive bound) is allowed
        with np.errstate(divide="raise", invalid="raise"):
            for step in range(STEPS):
                sim.step()
                if step % 50 == 49 or step == STEPS - 1:
                    bad = non_finite(sim)
                    assert not bad, f"{name} {preset.id} {overrides}: non-finite {bad} at step {sim.step_count}"

    ran: list[dict[str, Any]] = []
    rejected: list[dict[str, Any]] = []
    run()
    print(f"{name}: {len(ran)} ran, {len(rejected)} rejections by a cross-field rule on the way")
    assert sum(bool(o) for o in ran) >= MIN_RUNS, f"only {len(ran)} sets kept a drawn value"


@pytest.mark.xdist_group("fuzz")
@pytest.mark.parametrize("name", BEHAVIOURS)
def test_a_value_outside_its_field_rule_is_rejected_naming_the_field(name):
    cls = registry()[name]

    @settings(max_examples=REJECT_EXAMPLES, **FUZZ)
    @given(case=one_bad_override(cls.Params))
    def reject(case):
        bad, overrides = case
        with pytest.raises(Invalid) as err:
            validate_params(cls.Params, overrides, cls.Params().model_dump())
        assert_names_a_field(err.value, cls.Params, expected=bad)

    reject()


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(Settings(viewer=False, max_sessions=len(BEHAVIOURS), max_robots_per_session=60,
                                        data_dir=tmp_path_factory.mktemp("data")))) as c:
        yield c


@pytest.mark.xdist_group("fuzz")
@pytest.mark.parametrize("name", BEHAVIOURS)
def test_a_params_patch_outside_a_field_rule_is_a_422_naming_the_field(client, name):
    cls = registry()[name]
    preset = presets_of(name)[0]
    r = client.post("/api/v1/sessions", json={"preset": preset.id, "running": False,
                                               "robots": min(preset.world.robots, MAX_ROBOTS)})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    before = r.json()["params"]
    token = {"Authorization": f"Bearer {r.json()['token']}"}

    @settings(max_examples=API_EXAMPLES, **FUZZ)
    @given(case=one_bad_override(cls.Params))
    def patch(case):
        bad, overrides = case
        if any(isinstance(v, float) and not math.isfinite(v) for v in overrides.values()):
            overrides = {**overrides, bad: "ten"}  # JSON has no NaN or inf
        r = client.patch(f"/api/v1/sessions/{sid}/params", json=overrides, headers=token)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"][:3] == ["body", "params", bad]

    try:
        patch()
        assert client.get(f"/api/v1/sessions/{sid}").json()["params"] == before  # nothing changed
    finally:
        client.delete(f"/api/v1/sessions/{sid}", headers=token)


def test_bhd_with_the_slowest_valid_speed_turns_a_finite_number_of_steps():
    """Found by the deep property search: speed 5e-324 validated, and a turn lasted angle / 0 steps."""
    with pytest.raises(Invalid) as err:
        validate_params(registry()["bhd"].Params, {"speed": 5e-324})
    assert err.value.loc == ("body", "params", "speed")
    preset = presets_of("bhd")[0]
    sim = build_simulation(preset, overrides={"speed": 0.01})
    with np.errstate(divide="raise", invalid="raise"):
        for _ in range(STEPS):
            sim.step()
    assert (sim.mem.turn_left >= 0).all() and (sim.mem.turn_left < 10**6).all()


def test_foraging_with_the_smallest_valid_density_area_has_a_finite_food_target():
    """Found by the deep property search: density_area 5e-324 validated, and the food target was inf."""
    with pytest.raises(Invalid) as err:
        validate_params(registry()["foraging"].Params, {"density_area": 5e-324})
    assert err.value.loc == ("body", "params", "density_area")
    sim = build_simulation(presets_of("foraging")[0], overrides={"density_area": 1e-4, "density": 1.0})
    for _ in range(20):
        sim.step()
    assert math.isfinite(sim.behaviour.metrics(sim, sim.mem, sim.params)["food_target"])
