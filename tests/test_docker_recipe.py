"""The image recipe cannot be built here (no Docker engine): check what it promises."""

from __future__ import annotations

import json
import re
from pathlib import Path

from app.presets import preset_ids

ROOT = Path(__file__).resolve().parents[1]


def _instructions() -> list[tuple[str, str]]:
    text = (ROOT / "Dockerfile").read_text().replace("\\\n", " ")
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def test_dockerfile_runs_swarmlab_serve_as_a_non_root_user_with_a_health_check():
    ins = _instructions()
    words = [w for w, _ in ins]
    assert ins[0][0] == "FROM" and "slim" in ins[0][1]
    user = [r for w, r in ins if w == "USER"]
    assert user and user[-1] not in ("root", "0")
    assert words.index("USER") < words.index("CMD")
    assert set(" ".join(r for w, r in ins if w == "EXPOSE").split()) == {"8000", "8080"}
    health = next(r for w, r in ins if w == "HEALTHCHECK")
    assert "/healthz" in health
    cmd = json.loads(next(r for w, r in ins if w == "CMD"))
    assert cmd[0].endswith("/swarmlab") and cmd[1] == "serve"
    assert cmd[cmd.index("--preset") + 1] in preset_ids()


def test_dockerfile_installs_like_make_does():
    run = " ".join(r for w, r in _instructions() if w == "RUN")
    assert re.search(r"python -m venv \.venv", run) and "pip install" in run and "-e ." in run
    copies = " ".join(r for w, r in _instructions() if w == "COPY")
    for needed in ("pyproject.toml", "app", "presets"):
        assert needed in copies


def test_compose_publishes_both_ports():
    text = (ROOT / "docker-compose.yml").read_text()
    assert '"8000:8000"' in text and '"8080:8080"' in text and "build: ." in text


def test_compose_has_a_dask_scheduler_and_workers_from_the_same_image_and_the_lab_uses_them():
    text = (ROOT / "docker-compose.yml").read_text()
    assert text.count("image: swarmlab:latest") == 3
    assert '/bin/dask", "scheduler"' in text and '/bin/dask", "worker", "tcp://scheduler:8786"' in text
    assert 'SWARMLAB_SWEEP_BACKEND: "dask"' in text and 'SWARMLAB_DASK_SCHEDULER: "tcp://scheduler:8786"' in text
    assert "swarmlab-data:/srv/swarmlab/data" in text
    copies = " ".join(r for w, r in _instructions() if w == "COPY")
    assert "sweeps" in copies  # the ready sweeps ship in the image
