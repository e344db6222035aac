"""Live sessions: create, read, control, change while running, export."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Response, status

from app.api.deps import (
    CONTROL_ERRORS,
    OPTIONAL_AUTH,
    READ_ERRORS,
    ControlledSession,
    Manager,
    ReadTokenDep,
    SessionDep,
    SettingsDep,
    require_read,
)
from app.api.schemas import (
    ErrorPublic,
    FieldPublic,
    MetricsSeries,
    ObjectPublic,
    PresetLoad,
    RobotKilled,
    RobotsAdd,
    RobotsAdded,
    SessionCreate,
    SessionCreated,
    SessionPublic,
    SnapshotPublic,
    SpeedRequest,
    StepRequest,
)
from app.live.access import control_link
from app.live.errors import Invalid
from app.live.session import RunSpec, Session

router = APIRouter(prefix="/sessions", tags=["sessions"])

NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorPublic, "description": "unknown session (or robot, barrier, field)"}}
READ = {**NOT_FOUND, **READ_ERRORS}  # reading: open unless public_read is false
CONTROL = {**NOT_FOUND, **CONTROL_ERRORS}  # changing: the session's token or the admin's


def public(session: Session) -> dict[str, Any]:
    info = session.info()
    info["speed"] = "max" if info["speed"] is None else info["speed"]
    info["viewer_url"] = f"/viewer/{session.id}/"
    return info


@router.post("", response_model=SessionCreated, status_code=status.HTTP_201_CREATED,
             responses={**NOT_FOUND, 429: {"model": ErrorPublic, "description": "max_sessions"}})
def create_session(body: SessionCreate, manager: Manager) -> dict[str, Any]:
    """Anyone may create a session (within max_sessions); the answer carries its control token."""
    session = manager.create(body.preset, seed=body.seed, params=body.params, robots=body.robots,
                             speed=body.speed, running=body.running)
    return {**public(session), "token": session.token,
            "control_url": control_link(session.id, session.token)}


@router.get("", response_model=list[SessionPublic], responses={401: READ_ERRORS[401]}, openapi_extra=OPTIONAL_AUTH)
def list_sessions(manager: Manager, settings: SettingsDep, token: ReadTokenDep) -> list[dict[str, Any]]:
    """All sessions; when public_read is false, those the token controls (all for the admin token)."""
    if settings.public_read:
        return [public(s) for s in manager.list()]
    require_read(settings, True, token)  # 401 without a token
    return [public(s) for s in manager.list() if manager.may_control(s, token)]


@router.get("/{session_id}", response_model=SessionPublic, responses=READ, openapi_extra=OPTIONAL_AUTH)
def get_session(session: SessionDep) -> dict[str, Any]:
    return public(session)


@router.delete("/{session_id}", status_code=status.HTTP_204_NO_CONTENT, responses=CONTROL)
def delete_session(session: ControlledSession, manager: Manager) -> Response:
    manager.delete(session.id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post("/{session_id}/pause", response_model=SessionPublic, responses=CONTROL)
def pause(session: ControlledSession) -> dict[str, Any]:
    session.pause()
    return public(session)


@router.post("/{session_id}/resume", response_model=SessionPublic, responses={**CONTROL, 409: {"model": ErrorPublic}})
def resume(session: ControlledSession) -> dict[str, Any]:
    session.resume()
    return public(session)


@router.post("/{session_id}/step", response_model=SessionPublic, responses={**CONTROL, 409: {"model": ErrorPublic}})
def step(session: ControlledSession, manager: Manager, body: StepRequest | None = None) -> dict[str, Any]:
    n = (body or StepRequest()).n
    limit = manager.settings.max_steps_per_call
    if n > limit:
        raise Invalid(f"n: {n} is above the limit max_steps_per_call={limit}", ("body", "n"))
    session.step(n)
    return public(session)


@router.post("/{session_id}/reset", response_model=SessionPublic, responses=CONTROL)
def reset(session: ControlledSession) -> dict[str, Any]:
    session.reset()
    return public(session)


@router.put("/{session_id}/speed", response_model=SessionPublic, responses=CONTROL)
def set_speed(body: SpeedRequest, session: ControlledSession, manager: Manager) -> dict[str, Any]:
    session.set_speed(manager.check_speed(body.speed))
    return public(session)


@router.patch("/{session_id}/params", response_model=SessionPublic, responses=CONTROL)
def patch_params(session: ControlledSession,
                 values: Annotated[dict[str, Any], Body(description="parameter name -> new value",
                                                        examples=[{"p_leave": 0.001}])]) -> dict[str, Any]:
    session.set_params(values)
    return public(session)


@router.post("/{session_id}/robots", response_model=RobotsAdded, status_code=status.HTTP_201_CREATED,
             responses=CONTROL)
def add_robots(body: RobotsAdd, session: ControlledSession) -> dict[str, Any]:
    if body.positions and len(body.positions) != body.count:
        raise Invalid(f"positions: {len(body.positions)} given for count {body.count}", ("body", "positions"))
    return {"ids": session.add_robots(body.count, body.positions, body.headings)}


@router.delete("/{session_id}/robots/{robot_id}", response_model=RobotKilled, responses=CONTROL)
def kill_robot(robot_id: int, session: ControlledSession,
               remove: Annotated[bool, Query(description="take it out of the arena, not just power it down")] = False,
               ) -> dict[str, Any]:
    session.kill_robot(robot_id, remove)
    return {"robot_id": robot_id, "removed": remove}


@router.delete("/{session_id}/barriers/{barrier_id}", response_model=SessionPublic,
               responses={**CONTROL, 409: {"model": ErrorPublic, "description": "already removed"}})
def remove_barrier(barrier_id: str, session: ControlledSession) -> dict[str, Any]:
    session.remove_barrier(barrier_id)
    return public(session)


@router.post("/{session_id}/preset", response_model=SessionPublic, responses=CONTROL)
def load_preset(body: PresetLoad, session: ControlledSession, manager: Manager) -> dict[str, Any]:
    preset = manager.find_preset(body.preset)
    session.load(RunSpec(preset=preset, seed=preset.seed if body.seed is None else body.seed,
                         params=dict(body.params), robots=body.robots))
    return public(session)


@router.get("/{session_id}/metrics", response_model=MetricsSeries, responses=READ, openapi_extra=OPTIONAL_AUTH)
def metrics(session: SessionDep) -> dict[str, Any]:
    series = session.metrics_series()
    return {"names": [k for k in series if k not in ("step", "time_s")], "series": series}


@router.get("/{session_id}/metrics.csv", response_class=Response, openapi_extra=OPTIONAL_AUTH, responses={
    **READ, 200: {"content": {"text/csv": {}}, "description": "step,time_s,<metrics> as a download"}})
def metrics_csv(session: SessionDep) -> Response:
    text, name = session.metrics_csv()
    return Response(text, media_type="text/csv", headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/{session_id}/snapshot", response_model=SnapshotPublic, responses=READ, openapi_extra=OPTIONAL_AUTH)
def snapshot(session: SessionDep) -> dict[str, Any]:
    s = session.snapshot()
    return {
        "step": s.step, "time": s.time, "generation": s.generation, "status": s.status,
        "ids": s.ids.tolist(), "x": s.pos[:, 0].tolist(), "y": s.pos[:, 1].tolist(),
        "heading": s.heading.tolist(), "alive": s.alive.tolist(), "led": s.led.tolist(),
        "state": None if s.state is None else s.state.astype(int).tolist(),
        "objects": [ObjectPublic(kind=k, x=float(p[0]), y=float(p[1]), angle=float(a), colour=int(c), on_floor=bool(f))
                    for k, p, a, c, f in zip(s.object_kinds, s.object_pos, s.object_angle, s.object_colours,
                                             s.object_on_floor, strict=True)],
        "barriers": list(s.barriers),
    }


@router.get("/{session_id}/fields", response_model=list[str], responses=READ, openapi_extra=OPTIONAL_AUTH)
def field_names(session: SessionDep) -> list[str]:
    return session.field_names()


@router.get("/{session_id}/fields/{name}", response_model=FieldPublic, responses=READ, openapi_extra=OPTIONAL_AUTH)
def field(name: str, session: SessionDep) -> dict[str, Any]:
    grid, (hw, hh) = session.field(name)
    return {"name": name, "ny": grid.shape[0], "nx": grid.shape[1], "extent": (-hw, hw, -hh, hh),
            "values": grid.tolist()}
