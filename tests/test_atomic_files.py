"""CSV and JSON files the lab writes are whole or absent: a stop mid-write
never leaves a truncated file (temp file in the same directory + os.replace)."""

from __future__ import annotations

import csv
import os

import pytest

from app.cli import main
from app.sim import atomic
from app.sim.atomic import write_text_atomic
from app.sim.recorder import Recorder


def _fail_replace(monkeypatch):
    def boom(src, dst):
        raise OSError("stopped mid-write")
    monkeypatch.setattr(atomic.os, "replace", boom)


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "results.csv"
    write_text_atomic(target, "a,b\n1,2\n")
    _fail_replace(monkeypatch)
    with pytest.raises(OSError, match="mid-write"):
        write_text_atomic(target, "a,b\n" + "3,4\n" * 10_000)
    assert target.read_text() == "a,b\n1,2\n"
    assert os.listdir(tmp_path) == ["results.csv"]


def test_a_write_that_fails_while_writing_leaves_nothing(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(UnicodeEncodeError):
        write_text_atomic(target, "step\n" * 1000 + "\udcff")  # fails after the first bytes are out
    assert os.listdir(tmp_path) == []


def test_the_recorder_writes_both_files_through_it(tmp_path, monkeypatch):
    rec = Recorder(("x",), every=1)
    rec.record(0, 0.0, {"x": 1.0})
    _fail_replace(monkeypatch)
    with pytest.raises(OSError):
        rec.write(tmp_path / "m.csv", {"seed": 1})
    assert os.listdir(tmp_path) == []


def test_swarmlab_sweep_out_files_are_whole(tmp_path, monkeypatch, capsys):
    out, series, summary = tmp_path / "runs.csv", tmp_path / "series.csv", tmp_path / "summary.csv"
    argv = ["sweep", "random-walk", "--grid", "robots=5,6", "--seeds", "1", "--steps", "20",
            "--workers", "1", "--out", str(out), "--series-out", str(series), "--summary-out", str(summary)]
    assert main(argv) == 0, capsys.readouterr()
    rows = list(csv.DictReader(out.open()))
    assert [r["robots"] for r in rows] == ["5", "6"] and all(r["state"] == "done" for r in rows)
    assert series.read_text().startswith("robots,run,seed,step,time_s,metric,value\n")
    assert summary.read_text().startswith("robots,metric,runs,median,q1,q3\n")
    # stopped while writing: the earlier files stay whole, no temp file is left behind
    before = {p.name: p.read_text() for p in (out, series, summary)}
    _fail_replace(monkeypatch)
    with pytest.raises(OSError):
        main(argv)
    assert {p.name: p.read_text() for p in (out, series, summary)} == before
    assert sorted(os.listdir(tmp_path)) == sorted(before)


def test_swarmlab_run_out_is_written_whole(tmp_path, monkeypatch, capsys):
    _fail_replace(monkeypatch)
    with pytest.raises(OSError):
        main(["run", "random-walk", "--steps", "20", "--robots", "5", "--out", str(tmp_path / "m.csv")])
    assert os.listdir(tmp_path) == []
