"""Same preset, seed and steps give byte-identical metrics in any process."""

import subprocess
import sys

import pytest

CASES = [("aggregation-strategy-1", 1500), ("aggregation-strategy-4", 1500), ("random-walk", 300),
         ("flocking-failure", 1200),  # past its kill at step 1094
         ("bhd-robots-3", 600), ("deneubourg-sorting", 600), ("cachecons-types-2", 600),
         ("box-pushing-room-16x10", 600), ("cooperative-transport", 400), ("stick-pulling", 600),
         ("foraging-liu-s4", 600),
         ("trophallaxis-cleaning", 400),
         ("energy-trophallaxis", 400), ("energy-trophallaxis-liar-claimed", 300),
         ("homeostasis-worst-20", 1200), ("homeostasis-average-20", 600)]


def _run(tmp_path, preset, steps, seed, tag):
    out = tmp_path / f"{preset}-{seed}-{tag}.csv"
    res = subprocess.run([sys.executable, "-m", "app.cli", "run", preset, "--steps", str(steps), "--seed", str(seed),
                          "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return out.read_bytes()


@pytest.mark.parametrize("preset, steps", CASES)
def test_same_seed_same_metrics_in_two_processes(tmp_path, preset, steps):
    a = _run(tmp_path, preset, steps, 7, "a")
    b = _run(tmp_path, preset, steps, 7, "b")
    assert a == b
    assert len(a.splitlines()) > 3


@pytest.mark.parametrize("preset, steps", CASES[:1])
def test_different_seeds_give_different_metrics(tmp_path, preset, steps):
    assert _run(tmp_path, preset, steps, 7, "a") != _run(tmp_path, preset, steps, 8, "a")
