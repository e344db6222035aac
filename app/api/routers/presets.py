"""GET /presets and /presets/{id}: the experiments a session can start from."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.schemas import ErrorPublic, PresetDetail, PresetSummary
from app.live.manager import find_preset
from app.presets import Preset, list_presets

router = APIRouter(prefix="/presets", tags=["presets"])


def _summary(p: Preset) -> dict[str, object]:
    return {"id": p.id, "version": p.version, "behaviour": p.behaviour, "description": p.description,
            "reference": p.reference, "robot_model": p.world.robot_model, "robots": p.world.robots,
            "steps": p.steps, "dt": p.dt}


@router.get("", response_model=list[PresetSummary])
def get_presets() -> list[dict[str, object]]:
    return [_summary(p) for p in list_presets()]


@router.get("/{preset_id}", response_model=PresetDetail, responses={404: {"model": ErrorPublic}})
def get_preset(preset_id: str) -> dict[str, object]:
    p = find_preset(preset_id)
    return {**_summary(p), "seed": p.seed, "substeps": p.substeps, "metrics_every": p.metrics_every,
            "world": p.world.model_dump(mode="json"), "params": p.resolved_params().model_dump(mode="json"),
            "events": [e.model_dump(mode="json", exclude_defaults=True) for e in p.events],
            "expect": p.expect.model_dump() if p.expect else None}
