"""Batch sweeps: start, list, read, cancel, results CSV and box plots. The work
is in app/sweeps; this file only maps it to HTTP."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request, Response, status

from app.api.deps import (
    CONTROL_ERRORS,
    OPTIONAL_AUTH,
    READ_ERRORS,
    ControlTokenDep,
    ReadTokenDep,
    SettingsDep,
    require_read,
)
from app.api.schemas import ErrorPublic, SweepCreated, SweepPublic
from app.live.access import new_token
from app.live.errors import Invalid
from app.sweeps.manager import SweepManager
from app.sweeps.plot import PlotError, choose
from app.sweeps.plot import plot as draw
from app.sweeps.results import runs_csv, series_csv, summary_csv
from app.sweeps.spec import SweepRequest, ready_sweeps

router = APIRouter(prefix="/sweeps", tags=["sweeps"])

NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"model": ErrorPublic, "description": "unknown sweep"}}
READ = {**NOT_FOUND, **READ_ERRORS}


def get_sweeps(request: Request) -> SweepManager:
    manager: SweepManager = request.app.state.sweeps
    return manager


Sweeps = Annotated[SweepManager, Depends(get_sweeps)]


def readable(sweep_id: str, sweeps: Sweeps, settings: SettingsDep, token: ReadTokenDep) -> str:
    """The id of a sweep the caller may read: 404 if unknown, then (public_read false) 401 / 403."""
    require_read(settings, sweeps.may_control(sweep_id, token), token, "sweep")
    return sweep_id


ReadableSweep = Annotated[str, Depends(readable)]


@router.post("", response_model=SweepCreated, status_code=status.HTTP_202_ACCEPTED, responses=NOT_FOUND)
def create_sweep(body: SweepRequest, sweeps: Sweeps) -> dict[str, Any]:
    """Validate, store and start a sweep; it runs in the background (poll GET /sweeps/{id}). The answer
    carries the sweep's token, which cancels it."""
    token = new_token()
    return {**sweeps.info(sweeps.create(body, token=token)), "token": token}


@router.get("", response_model=list[SweepPublic], responses={401: READ_ERRORS[401]}, openapi_extra=OPTIONAL_AUTH)
def list_sweeps(sweeps: Sweeps, settings: SettingsDep, token: ReadTokenDep) -> list[dict[str, Any]]:
    """All sweeps; when public_read is false, those the token controls (all for the admin token)."""
    if not settings.public_read:
        require_read(settings, True, token, "sweep")
    return [sweeps.info(i) for i in sweeps.ids() if settings.public_read or sweeps.may_control(i, token)]


@router.get("/ready", response_model=list[str])
def list_ready_sweeps() -> list[str]:
    """Ready sweeps in sweeps/*.toml, to start with {"sweep": name}."""
    return ready_sweeps()


@router.get("/{sweep_id}", response_model=SweepPublic, responses=READ, openapi_extra=OPTIONAL_AUTH)
def get_sweep(sweep_id: ReadableSweep, sweeps: Sweeps) -> dict[str, Any]:
    return sweeps.info(sweep_id)


@router.delete("/{sweep_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={**NOT_FOUND, **CONTROL_ERRORS, 409: {"model": ErrorPublic, "description": "not running"}})
def cancel_sweep(sweep_id: str, sweeps: Sweeps, token: ControlTokenDep) -> Response:
    """Cancel a running sweep (its token or the admin's); its finished runs stay readable."""
    sweeps.require_control(sweep_id, token)
    sweeps.cancel(sweep_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/{sweep_id}/results.csv", response_class=Response, responses=READ, openapi_extra=OPTIONAL_AUTH)
def results(sweep_id: ReadableSweep, sweeps: Sweeps,
            kind: Annotated[Literal["runs", "series", "summary"], Query(
                description="runs: one row per run; series: long-format time series; "
                            "summary: median and quartiles per grid point")] = "runs") -> Response:
    grid = list(sweeps.spec(sweep_id).grid)
    runs = sweeps.runs(sweep_id, series=kind == "series")
    text = {"runs": runs_csv, "series": series_csv, "summary": summary_csv}[kind](grid, runs)
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition": f'attachment; filename="sweep-{sweep_id}-{kind}.csv"'})


@router.get("/{sweep_id}/plot.png", response_class=Response, responses=READ, openapi_extra=OPTIONAL_AUTH)
def plot(sweep_id: ReadableSweep, sweeps: Sweeps,
         metric: Annotated[str | None, Query(description="a final metric (default: the ready sweep's)")] = None,
         param: Annotated[str | None, Query(description="grid parameter on the x axis (default: the first)")] = None,
         group: Annotated[str | None, Query(description="another grid parameter: a panel (box) or a line "
                                                        "(median) per value")] = None,
         kind: Annotated[Literal["box", "median"], Query(description="box: quartiles, whiskers min and max "
                                                          "(Figs 5.4-5.5); median: one line per group value "
                                                          "(Fig. 5.3)")] = "box") -> Response:
    spec = sweeps.spec(sweep_id)
    runs = sweeps.runs(sweep_id)
    metric, param, group = choose(spec, runs, metric, param, group)
    try:
        png = draw(spec.grid, runs, metric, param, group, title=f"sweep {sweep_id}: {spec.sweep or spec.preset}",
                   kind=kind)
    except PlotError as e:
        raise Invalid(str(e), ("query", e.field)) from None
    return Response(png, media_type="image/png")
