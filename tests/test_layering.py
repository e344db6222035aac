import subprocess
import sys

WEB = ("fastapi", "viser", "starlette", "uvicorn")


def test_sim_behaviours_live_sessions_and_sweeps_load_no_web_code():
    code = ("import sys, app.sim.simulation, app.behaviours, app.presets, app.live.manager, app.sweeps.manager, "
            "app.sweeps.results, app.sweeps.plot, app.sweeps.inline; app.behaviours.registry(); "
            f"print([m for m in sys.modules if m.split('.')[0] in {WEB!r}])")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
