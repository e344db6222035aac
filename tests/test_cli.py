import json
import subprocess
import sys

import pytest

from app.cli import main


def test_presets_lists_one_line_each(capsys):
    assert main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("aggregation-strategy-1 ") for line in lines)


def test_presets_json_has_the_fields_scripts_need(capsys):
    assert main(["presets", "--json"]) == 0
    items = json.loads(capsys.readouterr().out)
    assert {"id", "version", "behaviour", "description", "reference"} <= set(items[0])
    assert "aggregation-strategy-4" in {i["id"] for i in items}


def test_run_json_prints_one_object(capsys, tmp_path):
    out = tmp_path / "m.csv"
    assert main(["run", "random-walk", "--steps", "50", "--robots", "30", "--seed", "4",
                 "--set", "speed=0.5", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["steps"] == 50 and res["seed"] == 4 and res["robots"] == 30
    assert res["metrics"]["robots_alive"] == 30
    assert res["steps_per_second"] > 0 and res["real_time_factor"] == pytest.approx(res["steps_per_second"] * 0.1)
    assert out.read_text().startswith("step,time_s,robots_alive,")
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert meta["preset_id"] == "random-walk" and meta["params"]["speed"] == 0.5


@pytest.mark.parametrize("argv, needle", [
    (["run", "nope"], "unknown preset 'nope'"),
    (["run", "random-walk", "--set", "bogus=1"], "unknown parameter 'bogus'"),
    (["run", "random-walk", "--set", "speed=fast"], "speed"),
    (["run", "random-walk", "--set", "speed"], "name=value"),
    (["run", "random-walk", "--steps", "0"], "--steps"),
    (["run", "random-walk", "--robots", "-3"], "robots"),
])
def test_bad_input_is_one_line_and_exit_code_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_console_script_runs():
    res = subprocess.run([sys.executable, "-m", "app.cli", "run", "random-walk", "--steps", "5", "--quiet"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "robots_alive" in res.stdout


def test_serve_refuses_an_unknown_preset_with_one_line(capsys):
    assert main(["serve", "--preset", "no-such", "--api-port", "0", "--viewer-port", "0", "--no-viewer"]) == 2
    assert "preset 'no-such' not found" in capsys.readouterr().err


def test_serve_refuses_a_port_in_use_naming_the_flag(capsys):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["serve", "--api-port", str(port), "--no-viewer"]) == 2
    err = capsys.readouterr().err
    assert f"127.0.0.1:{port}" in err and "--api-port" in err


def test_serve_refuses_a_bad_port_number(capsys):
    assert main(["serve", "--api-port", "70000"]) == 2
    assert "api_port" in capsys.readouterr().err


def test_a_custom_preset_of_the_data_dir_runs_from_the_cli_without_a_token(capsys, tmp_path, monkeypatch):
    from app.live.custom_presets import CustomPresets
    from app.settings import Settings

    CustomPresets(Settings(data_dir=tmp_path)).add("my-walk", {"extends": "random-walk", "version": 1,
                                                               "description": "mine", "params": {"p_turn": 0.1}})
    monkeypatch.setenv("SWARMLAB_DATA_DIR", str(tmp_path))
    assert main(["presets"]) == 0 and "my-walk" in capsys.readouterr().out
    assert main(["run", "my-walk", "--steps", "20", "--robots", "5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["robots_alive"] == 5
