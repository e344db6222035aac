"""schemathesis against the app's own OpenAPI document, in process: every operation of the
schema, a few hundred cases, checking that no answer is a 5xx, every answer's status code is
documented, its content type is the declared one and its body matches its declared schema, and
no request hangs (a per-request timeout).

Path parameters sometimes name real things (three live sessions, their robots, barrier, fields,
a finished sweep, real presets and behaviours) and preset ids in bodies are sometimes real, so the deep handlers
(step, params, robots, fields, preset load) run, not only their 404s. Seeded: CI draws the same
cases every time.

Excluded, and why: nothing from the schema. The viewer relay (`/viewer/{id}`, a websocket and
viser's page) is not in it (the app is built with no viewer hub, viewer=False).
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app.api.app import create_app
from app.behaviours import get_behaviour
from app.settings import Settings
from app.sweeps.spec import SweepRequest

pytestmark = pytest.mark.xdist_group("fuzz")

ADMIN_TOKEN = "fuzz-admin-token-0123456789abcdef"  # 32 chars; controls every session once tokens are enforced
HEADERS = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
REQUEST_TIMEOUT_S = 10.0  # one request longer than this is a hang
EXAMPLES_PER_OPERATION = 30  # fuzzing phase; the examples and coverage phases add their own few cases
SEED = 20261213

SETTINGS = Settings(
    viewer=False, admin_token=ADMIN_TOKEN, max_sessions=6, max_robots_per_session=60, max_steps_per_call=200,
    max_speed=100.0, data_dir=Path(tempfile.mkdtemp(prefix="swarmlab-fuzz-")), sweep_workers=1,
    max_runs_per_sweep=4, max_steps_per_run=200, max_sweeps_running=1)
APP = create_app(SETTINGS)
MANAGER = APP.state.manager

# The live sessions a drawn "live-<i>" stands for; one with a barrier, one with fields, one with pucks.
LIVE_PRESETS = ("lab-two-rooms", "foraging-basic", "deneubourg-sorting")
_live: dict[int, str] = {}
# Real values drawn for path parameters beside the fuzzer's own strings and numbers.
REAL_PATH_VALUES: dict[str, list[Any]] = {
    "session_id": [f"live-{i}" for i in range(len(LIVE_PRESETS))],
    "robot_id": [0, 1, 2, 7, 29],
    "barrier_id": ["door"],
    "name": ["robot_density", "robot_density", "aggregation", "foraging"],  # a field, behaviours
    "preset_id": ["lab-two-rooms", "foraging-basic", "aggregation-strategy-1"],
    "sweep_id": ["sweep-0"],
}
# The finished sweep "sweep-0" stands for: two short runs, so results.csv and plot.png draw real ones.
SWEEP = SweepRequest(preset="aggregation-strategy-1", grid={"robots": [5, 8]}, seeds=1, steps=50, metrics_every=10)
_sweep: list[str] = []
# Presets a body's "preset" becomes for 2 cases in 3 (random-walk has 100 robots: above the limit, a 422).
BODY_PRESETS = ("aggregation-strategy-1", "lab-two-rooms", "foraging-basic", "deneubourg-sorting", "random-walk")

OPERATIONS_SEEN: Counter[str] = Counter()
OPERATIONS_OK: Counter[str] = Counter()



class WithoutLifespan:
    """The app as the fuzzer reaches it. schemathesis ends and restarts an ASGI app's lifespan around every
    test, which would close every session and the sweep store each time (a real server runs it once); here
    the module's fixture holds the sessions and closes the managers once. Refusing the lifespan scope before
    reading a message is how an app says it has none."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "lifespan":
            raise RuntimeError("the test module runs the lifespan's work itself")
        await self.app(scope, receive, send)


schema = schemathesis.openapi.from_asgi("/openapi.json", WithoutLifespan(APP), config=schemathesis.Config(seed=SEED))


@schema.hook
def before_generate_path_parameters(context: Any, strategy: st.SearchStrategy) -> st.SearchStrategy:
    def real(name: str) -> st.SearchStrategy:
        return st.sampled_from(REAL_PATH_VALUES[name])

    def aim(params: Any) -> st.SearchStrategy:
        if not isinstance(params, dict):
            return st.just(params)
        return st.fixed_dictionaries({
            k: st.one_of(st.just(v), real(k), real(k)) if k in REAL_PATH_VALUES else st.just(v)  # real: 2 in 3
            for k, v in params.items()})
    return strategy.flatmap(aim)


def live_id(i: int) -> str:
    """The id of live session ``i``, made again (paused) if the fuzzer deleted it."""
    sid = _live.get(i)
    if sid is None or sid not in {s.id for s in MANAGER.list()}:
        sid = _live[i] = MANAGER.create(LIVE_PRESETS[i], running=False).id
    return sid


def real_names(values: dict[str, Any], behaviour: str) -> dict[str, Any]:
    """The drawn values under real parameter names of ``behaviour`` (chosen by the drawn names' lengths)."""
    fields = sorted(get_behaviour(behaviour).Params.model_fields)
    return {fields[len(k) % len(fields)]: v for k, v in values.items()}


def aim_case(case: Any) -> None:
    """Sentinels to live ids; a body's preset to a real one for 2 cases in 3 (by the drawn string),
    a robot count to a few; the values of a params PATCH under real names, so they reach validation."""
    for key, value in list(case.path_parameters.items() if case.path_parameters else ()):
        if isinstance(value, str) and value.startswith("live-") and value[5:].isdigit():
            case.path_parameters[key] = live_id(int(value[5:]))
        elif value == "sweep-0" and _sweep:
            case.path_parameters[key] = _sweep[0]
    body = case.body
    if case.operation.path.endswith("/params") and isinstance(body, dict) and body:
        session = next((s for s in MANAGER.list() if s.id == case.path_parameters.get("session_id")), None)
        if session is not None:
            case.body = real_names(body, session.sim.behaviour.NAME)
    preset = body.get("preset") if isinstance(body, dict) else None
    if isinstance(preset, str) and len(preset) % 3 != 2 and "/sweeps" not in case.operation.path:
        body["preset"] = BODY_PRESETS[len(preset) % len(BODY_PRESETS)]
        if len(preset) % 3 == 0:  # half of these: the preset as it is, so the load itself runs
            body.pop("params", None)
            body.pop("robots", None)
    if case.operation.path.endswith("/robots") and isinstance(body, dict) and isinstance(body.get("count"), int) \
            and body["count"] % 2 == 0:  # half the adds: a few robots at random places, within the robot limit
        body["count"] = 1 + body["count"] % 4
        body.pop("positions", None)


def tidy() -> None:
    """Keep the machine quiet between cases: sessions the fuzzer created go, the live ones pause."""
    keep = set(_live.values())
    for s in MANAGER.list():
        if s.id in keep:
            s.pause()
        else:
            MANAGER.delete(s.id)


@pytest.fixture(scope="module", autouse=True)
def live_sessions():
    start = time.perf_counter()
    for i in range(len(LIVE_PRESETS)):
        live_id(i)
    sweeps = APP.state.sweeps
    _sweep.append(sweeps.create(SWEEP))
    end = time.monotonic() + 60
    while sweeps.info(_sweep[0])["state"] == "running" and time.monotonic() < end:
        time.sleep(0.1)
    assert sweeps.info(_sweep[0])["state"] == "done", sweeps.info(_sweep[0])
    yield
    wall = time.perf_counter() - start
    MANAGER.close()
    APP.state.sweeps.close()
    deep = {"POST /api/v1/sessions/{session_id}/step", "GET /api/v1/sessions/{session_id}/snapshot",
            "GET /api/v1/sessions/{session_id}/fields/{name}", "POST /api/v1/sessions/{session_id}/robots",
            "DELETE /api/v1/sessions/{session_id}/robots/{robot_id}", "POST /api/v1/sessions/{session_id}/preset",
            "GET /api/v1/sweeps/{sweep_id}/plot.png", "GET /api/v1/sweeps/{sweep_id}/results.csv",
            "POST /api/v1/sessions"}
    if len(OPERATIONS_SEEN) > 20:  # the whole file ran, not a -k selection
        assert deep <= set(OPERATIONS_OK), f"never answered 2xx: {sorted(deep - set(OPERATIONS_OK))}"
    print(f"\nopenapi fuzz: {sum(OPERATIONS_SEEN.values())} cases over {len(OPERATIONS_SEEN)} operations "
          f"in {wall:.1f} s; 2xx per operation: {dict(sorted(OPERATIONS_OK.items()))}")


@schema.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_the_api_answers_within_its_schema(case):
    aim_case(case)
    label = f"{case.method} {case.operation.path}"
    try:
        response = case.call_and_validate(
            headers=HEADERS, timeout=REQUEST_TIMEOUT_S,
            checks=[not_a_server_error, status_code_conformance, content_type_conformance,
                    response_schema_conformance])
    finally:
        OPERATIONS_SEEN[label] += 1
        tidy()
    if 200 <= response.status_code < 300:
        OPERATIONS_OK[label] += 1


def test_a_body_that_is_not_utf8_is_a_documented_400():
    """Found by the fuzz: FastAPI answers 400 to undecodable bytes; it was in no operation's responses."""
    with TestClient(create_app(Settings(viewer=False))) as client:
        r = client.post("/api/v1/sessions", content=b"{\"preset\": \"\xff\"}",
                        headers={"Content-Type": "application/json"})
        assert r.status_code == 400 and "detail" in r.json()
        assert "400" in client.get("/openapi.json").json()["paths"]["/api/v1/sessions"]["post"]["responses"]


def test_a_field_extent_is_declared_as_four_numbers():
    """Found by the fuzz: the tuple was a prefixItems schema the validator mis-read; the wire format is unchanged."""
    schemas = create_app(Settings(viewer=False)).openapi()["components"]["schemas"]
    extent = schemas["FieldPublic"]["properties"]["extent"]
    assert extent["items"] == {"type": "number"} and extent["minItems"] == extent["maxItems"] == 4


def test_the_sweep_downloads_declare_their_content_types():
    """Found by the fuzz's review: the CSV and PNG answers declared no content type, so nothing was checked."""
    paths = create_app(Settings(viewer=False)).openapi()["paths"]
    assert "text/csv" in paths["/api/v1/sweeps/{sweep_id}/results.csv"]["get"]["responses"]["200"]["content"]
    assert "image/png" in paths["/api/v1/sweeps/{sweep_id}/plot.png"]["get"]["responses"]["200"]["content"]
