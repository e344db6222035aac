"""Presets: the built-in experiments (presets/*.toml) and custom ones posted
over the API (validated like files, stored in <data_dir>/presets)."""

from __future__ import annotations

import logging
from typing import Annotated, Any

from fastapi import APIRouter, Path, Response, status

from app.api.deps import CONTROL_ERRORS, ControlTokenDep, Manager
from app.api.schemas import CustomPresetCreate, CustomPresetCreated, ErrorPublic, PresetDetail, PresetSummary
from app.live.errors import LabError
from app.presets import SLUG, Preset

log = logging.getLogger(__name__)

router = APIRouter(prefix="/presets", tags=["presets"])

PresetPath = Annotated[str, Path(pattern=SLUG, description="a preset id: a-z, 0-9 and '-', at most 64")]


def _summary(p: Preset, custom: bool) -> dict[str, Any]:
    return {"id": p.id, "custom": custom, "version": p.version, "behaviour": p.behaviour,
            "description": p.description, "reference": p.reference, "robot_model": p.world.robot_model,
            "robots": p.world.robots, "steps": p.steps, "dt": p.dt}


def _detail(p: Preset, custom: bool) -> dict[str, Any]:
    return {**_summary(p, custom), "seed": p.seed, "substeps": p.substeps, "metrics_every": p.metrics_every,
            "world": p.world.model_dump(mode="json"), "params": p.resolved_params().model_dump(mode="json"),
            "events": [e.model_dump(mode="json", exclude_defaults=True) for e in p.events],
            "expect": p.expect.model_dump() if p.expect else None}


@router.get("", response_model=list[PresetSummary])
def get_presets(manager: Manager) -> list[dict[str, Any]]:
    custom = set(manager.custom_presets.ids())
    out = []
    for i in manager.preset_ids():
        try:
            out.append(_summary(manager.find_preset(i), i in custom))
        except LabError:  # a stored custom preset this version no longer accepts (or just deleted): not listed
            if i not in custom:
                raise
            log.warning("custom preset %r does not load; not listed", i)
    return out


@router.get("/{preset_id}", response_model=PresetDetail, responses={404: {"model": ErrorPublic}})
def get_preset(preset_id: PresetPath, manager: Manager) -> dict[str, Any]:
    p = manager.find_preset(preset_id, ("path", "preset_id"))
    return _detail(p, preset_id in manager.custom_presets.ids())


@router.post("", response_model=CustomPresetCreated, status_code=status.HTTP_201_CREATED, responses={
    409: {"model": ErrorPublic, "description": "the id is a built-in or an existing custom preset"},
    413: {"model": ErrorPublic, "description": "above max_preset_bytes (or max_body_bytes)"},
    429: {"model": ErrorPublic, "description": "max_custom_presets"}})
def create_preset(body: CustomPresetCreate, manager: Manager) -> dict[str, Any]:
    """Anyone may add a custom preset (validated like a file; usable by sessions and sweeps at once);
    the answer carries the token that may delete it."""
    preset, token = manager.custom_presets.add(body.id, body.preset)
    return {**_detail(preset, True), "token": token}


@router.delete("/{preset_id}", status_code=status.HTTP_204_NO_CONTENT, responses={
    **CONTROL_ERRORS, 404: {"model": ErrorPublic, "description": "no such custom preset"}})
def delete_preset(preset_id: PresetPath, manager: Manager, token: ControlTokenDep) -> Response:
    """Remove a custom preset (its token or the admin's); built-in presets are 403. Sessions already
    started from it keep running."""
    manager.custom_presets.delete(preset_id, token)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
