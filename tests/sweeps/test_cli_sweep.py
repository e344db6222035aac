"""``swarmlab sweep`` on the local pool: progress, the CSV, errors that name the field."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from app.cli import main

pytestmark = pytest.mark.xdist_group("sweeps")


def test_a_small_sweep_writes_one_row_per_run_and_a_plot(tmp_path):
    out, summary, plot = tmp_path / "r.csv", tmp_path / "s.csv", tmp_path / "p.png"
    res = subprocess.run([sys.executable, "-m", "app.cli", "sweep", "random-walk", "--grid", "robots=8,16",
                          "--grid", "arena_size=1.5,3", "--seeds", "0,7", "--steps", "150", "--workers", "2",
                          "--out", str(out), "--summary-out", str(summary), "--plot", str(plot),
                          "--metric", "distance_travelled_m", "--param", "robots"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "8 runs done, 0 failed" in res.stdout
    assert "8/8" in res.stderr  # the progress bar reached the end
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 8 and list(rows[0])[:4] == ["robots", "arena_size", "run", "seed"]
    assert [r["seed"] for r in rows[:2]] == ["0", "7"] and {r["state"] for r in rows} == {"done"}
    assert [float(r["robots_alive"]) for r in rows] == [8] * 4 + [16] * 4
    assert len(list(csv.DictReader(summary.open()))) == 4 * 4  # grid points x metrics
    assert plot.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, needle", [
    (["sweep", "random-walk", "--grid", "p_turn=0.1,7"], "p_turn"),
    (["sweep", "random-walk", "--grid", "bogus=1"], "unknown grid parameter 'bogus'"),
    (["sweep", "random-walk", "--grid", "p_turn"], "name=v1,v2"),
    (["sweep", "nope"], "preset 'nope' not found"),
    (["sweep", "random-walk", "--backend", "dask", "--steps", "10"], "scheduler address"),
])
def test_bad_sweeps_exit_2_naming_the_field(argv, needle, capsys):
    assert main(argv) == 2
    assert needle in capsys.readouterr().err
