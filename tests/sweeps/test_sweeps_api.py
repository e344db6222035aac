"""Sweeps over REST: start, poll, results CSV (runs, series, summary), box plot,
limits as 422s naming the field, cancel. A TestClient on the app, the store in tmp."""

from __future__ import annotations

import csv
import io
import warnings

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from app.api.app import create_app
from app.presets import build_simulation, load_preset
from app.settings import Settings
from tests.sweeps.helpers import wait_for

pytestmark = pytest.mark.xdist_group("sweeps")

API = "/api/v1/sweeps"


@pytest.fixture
def client(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, sweep_workers=2, max_sweeps_running=1,
                        max_runs_per_sweep=200, max_steps_per_run=20_000, max_robots_per_session=60)
    with TestClient(create_app(settings)) as c:
        yield c


def finished(client, sid: str, timeout: float = 60) -> dict:
    assert wait_for(lambda: client.get(f"{API}/{sid}").json()["state"] != "running", timeout), \
        client.get(f"{API}/{sid}").json()
    return client.get(f"{API}/{sid}").json()


def rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_a_small_sweep_end_to_end(client):
    r = client.post(API, json={"preset": "random-walk", "grid": {"robots": [8, 16], "p_turn": [0.02, 0.2]},
                               "seeds": 2, "steps": 200, "metrics_every": 50})
    assert r.status_code == 202, r.text
    sid = r.json()["id"]
    assert r.json()["runs_total"] == 8
    info = finished(client, sid)
    assert info["state"] == "done" and info["runs_done"] == 8 and info["runs_failed"] == 0
    assert info["eta_s"] == 0 and info["elapsed_s"] > 0
    assert [s["id"] for s in client.get(API).json()] == [sid]

    table = rows(client.get(f"{API}/{sid}/results.csv").text)
    assert len(table) == 8 and [int(t["run"]) for t in table] == list(range(8))
    assert list(table[0])[:4] == ["robots", "p_turn", "run", "seed"]
    preset = load_preset("random-walk")
    for t in (table[0], table[7]):  # the CSV holds what the same run gives when built by hand
        sim = build_simulation(preset, seed=int(t["seed"]), robots=int(t["robots"]),
                               overrides={"p_turn": float(t["p_turn"])})
        final = sim.run(200)
        assert {k: float(t[k]) for k in final} == final
        assert float(t["robots_alive"]) == int(t["robots"])

    series = rows(client.get(f"{API}/{sid}/results.csv", params={"kind": "series"}).text)
    run0 = [s for s in series if s["run"] == "0" and s["metric"] == "distance_travelled_m"]
    assert [int(s["step"]) for s in run0] == [0, 50, 100, 150, 200]
    assert float(run0[-1]["value"]) == float(table[0]["distance_travelled_m"])

    summary = rows(client.get(f"{API}/{sid}/results.csv", params={"kind": "summary"}).text)
    point = [s for s in summary if s["robots"] == "16" and s["p_turn"] == "0.2" and s["metric"] == "robots_alive"]
    assert point and point[0]["runs"] == "2" and float(point[0]["median"]) == 16.0

    png = client.get(f"{API}/{sid}/plot.png", params={"metric": "distance_travelled_m", "param": "robots"})
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content[:8] == b"\x89PNG\r\n\x1a\n" and len(png.content) > 5000
    bad = client.get(f"{API}/{sid}/plot.png", params={"metric": "nope", "param": "robots"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "metric"]


@pytest.mark.parametrize("body, loc", [
    ({"preset": "aggregation-strategy-1", "grid": {"p_leave": [0.1, 1.5]}}, ["body", "grid", "p_leave"]),
    ({"preset": "aggregation-strategy-1", "grid": {"p_lave": [0.1]}}, ["body", "grid", "p_lave"]),
    ({"preset": "aggregation-strategy-1", "grid": {"robots": [100]}, "steps": 10}, ["body", "grid", "robots"]),
    ({"preset": "aggregation-strategy-1", "steps": 30_000}, ["body", "steps"]),
    ({"preset": "aggregation-strategy-1", "seeds": 201, "steps": 10}, ["body", "seeds"]),
    ({"preset": "aggregation-strategy-1", "steps": 0}, ["body", "steps"]),  # FastAPI's own
    ({"preset": "aggregation-strategy-1", "colour": "red"}, ["body", "colour"]),  # FastAPI's own
])
def test_bad_sweeps_are_422_naming_the_field(client, body, loc):
    r = client.post(API, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc
    assert client.get(API).json() == []


def test_sweeps_at_once_is_a_limit_and_cancel_keeps_finished_runs(client):
    long = client.post(API, json={"preset": "random-walk", "grid": {"robots": [10]}, "seeds": 40, "steps": 3000})
    sid = long.json()["id"]
    second = client.post(API, json={"preset": "random-walk", "steps": 10})
    assert second.status_code == 422 and "max_sweeps_running=1" in second.json()["detail"][0]["msg"]
    assert wait_for(lambda: client.get(f"{API}/{sid}").json()["runs_done"] >= 1, 30)
    owner = {"Authorization": f"Bearer {long.json()['token']}"}
    assert client.delete(f"{API}/{sid}").status_code == 401  # cancelling is the sweep owner's (or the admin's)
    assert client.delete(f"{API}/{sid}", headers=owner).status_code == 204
    info = client.get(f"{API}/{sid}").json()
    assert info["state"] == "cancelled" and 1 <= info["runs_done"] < 40
    done = [t for t in rows(client.get(f"{API}/{sid}/results.csv").text) if t["state"] == "done"]
    assert len(done) == info["runs_done"] and all(float(t["distance_travelled_m"]) > 0 for t in done)
    assert client.delete(f"{API}/{sid}", headers=owner).status_code == 409
    assert client.get(f"{API}/nope").status_code == 404
    assert client.post(API, json={"preset": "random-walk", "steps": 10}).status_code == 202  # the slot is free


def test_the_thesis_systematic_study_by_name_tiny(client):
    """All 36 (p_leave, p_return) pairs, one seed, 100 steps: its table and Fig. 5.3-style plot come out."""
    assert "aggregation-systematic" in client.get(f"{API}/ready").json()
    r = client.post(API, json={"sweep": "aggregation-systematic", "seeds": 1, "steps": 100})
    assert r.status_code == 202, r.text
    info = finished(client, r.json()["id"], 90)
    assert info["sweep"] == "aggregation-systematic" and info["runs_done"] == 36
    sid = info["id"]
    summary = [s for s in rows(client.get(f"{API}/{sid}/results.csv", params={"kind": "summary"}).text)
               if s["metric"] == "ecs_10cm"]
    assert len(summary) == 36
    # strategy 2's finding holds at any length: with p_leave = 0 the ECS does not depend on p_return
    frozen = {s["median"] for s in summary if float(s["p_leave"]) == 0}
    assert len(frozen) == 1
    from PIL import Image

    png = client.get(f"{API}/{sid}/plot.png")  # Fig. 5.4's shape: ecs_10cm over p_return, a panel per p_leave
    assert png.status_code == 200 and len(png.content) > 20000
    img = Image.open(io.BytesIO(png.content))
    assert img.width >= 1200 and img.height >= 700  # six panels, three a row
    fig53 = client.get(f"{API}/{sid}/plot.png", params={"kind": "median", "metric": "td_m"})  # Fig. 5.3b
    assert fig53.status_code == 200 and Image.open(io.BytesIO(fig53.content)).width == 700
    assert client.get(f"{API}/{sid}/plot.png", params={"kind": "pie"}).status_code == 422
