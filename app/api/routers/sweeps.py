"""Batch sweeps: start, list, read, cancel, results CSV and box plots. The work
is in app/sweeps; this file only maps it to HTTP."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request, Response, status

from app.api.schemas import ErrorPublic, SweepPublic
from app.live.errors import Invalid
from app.sweeps.manager import SweepManager
from app.sweeps.plot import PlotError, choose
from app.sweeps.plot import plot as draw
from app.sweeps.results import runs_csv, series_csv, summary_csv
from app.sweeps.spec import SweepRequest, ready_sweeps

router = APIRouter(prefix="/sweeps", tags=["sweeps"])

NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"model": ErrorPublic, "description": "unknown sweep"}}


def get_sweeps(request: Request) -> SweepManager:
    manager: SweepManager = request.app.state.sweeps
    return manager


Sweeps = Annotated[SweepManager, Depends(get_sweeps)]


@router.post("", response_model=SweepPublic, status_code=status.HTTP_202_ACCEPTED, responses=NOT_FOUND)
def create_sweep(body: SweepRequest, sweeps: Sweeps) -> dict[str, Any]:
    """Validate, store and start a sweep; it runs in the background (poll GET /sweeps/{id})."""
    return sweeps.info(sweeps.create(body))


@router.get("", response_model=list[SweepPublic])
def list_sweeps(sweeps: Sweeps) -> list[dict[str, Any]]:
    return [sweeps.info(i) for i in sweeps.ids()]


@router.get("/ready", response_model=list[str])
def list_ready_sweeps() -> list[str]:
    """Ready sweeps in sweeps/*.toml, to start with {"sweep": name}."""
    return ready_sweeps()


@router.get("/{sweep_id}", response_model=SweepPublic, responses=NOT_FOUND)
def get_sweep(sweep_id: str, sweeps: Sweeps) -> dict[str, Any]:
    return sweeps.info(sweep_id)


@router.delete("/{sweep_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={**NOT_FOUND, 409: {"model": ErrorPublic, "description": "not running"}})
def cancel_sweep(sweep_id: str, sweeps: Sweeps) -> Response:
    """Cancel a running sweep; its finished runs stay readable."""
    sweeps.cancel(sweep_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/{sweep_id}/results.csv", response_class=Response, responses={
    **NOT_FOUND, 200: {"content": {"text/csv": {}}, "description": "the runs, series or summary as CSV"}})
def results(sweep_id: str, sweeps: Sweeps,
            kind: Annotated[Literal["runs", "series", "summary"], Query(
                description="runs: one row per run; series: long-format time series; "
                            "summary: median and quartiles per grid point")] = "runs") -> Response:
    grid = list(sweeps.spec(sweep_id).grid)
    runs = sweeps.runs(sweep_id, series=kind == "series")
    text = {"runs": runs_csv, "series": series_csv, "summary": summary_csv}[kind](grid, runs)
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition": f'attachment; filename="sweep-{sweep_id}-{kind}.csv"'})


@router.get("/{sweep_id}/plot.png", response_class=Response, responses={
    **NOT_FOUND, 200: {"content": {"image/png": {}}, "description": "the plot as a PNG image"}})
def plot(sweep_id: str, sweeps: Sweeps,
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
