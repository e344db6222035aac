"""GET /behaviours and /behaviours/{name}: what can run, and its params schema."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.schemas import BehaviourDetail, BehaviourSummary, ErrorPublic
from app.behaviours import registry
from app.behaviours.base import BaseBehaviour
from app.live.errors import NotFound

router = APIRouter(prefix="/behaviours", tags=["behaviours"])


def _summary(cls: type[BaseBehaviour]) -> dict[str, object]:
    doc = (cls.DESCRIPTION or (cls.__doc__ or "")).strip().splitlines()
    return {"name": cls.NAME, "description": doc[0] if doc else "", "sensors": sorted(cls.SENSORS),
            "metrics": list(cls.METRICS)}


@router.get("", response_model=list[BehaviourSummary])
def list_behaviours() -> list[dict[str, object]]:
    return [_summary(cls) for cls in registry().values()]


@router.get("/{name}", response_model=BehaviourDetail, responses={404: {"model": ErrorPublic}})
def get_behaviour(name: str) -> dict[str, object]:
    cls = registry().get(name)
    if cls is None:
        raise NotFound(f"behaviour {name!r} not found (known: {', '.join(registry())})")
    return {**_summary(cls), "params_schema": cls.Params.model_json_schema(),
            "defaults": cls.Params().model_dump()}
