"""Plots of a final metric over the grid, as the aggregation thesis draws them
(Agg backend: no display):

- ``box``: one box per value of ``param`` (boxes the quartiles, whiskers the
  minimum and maximum, as in Figs 5.4-5.5); with ``group``, one panel per
  value of a second parameter, three panels a row;
- ``median``: the median over seeds against ``param``, one line per value of
  ``group`` (Fig. 5.3: P_return on the x axis, one series per P_leave).

Grid values sit at evenly spaced positions labelled with the value: the
thesis' probabilities (0, 1e-4, ... 1) fit no linear or log axis.
"""

from __future__ import annotations

import io
import statistics
from typing import Any

KINDS = ("box", "median")


class PlotError(ValueError):
    def __init__(self, message: str, field: str) -> None:
        super().__init__(message)
        self.field = field


def _label(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _check(grid: dict[str, list[Any]], done: list[dict[str, Any]], metric: str, param: str,
           group: str | None) -> None:
    if param not in grid:
        raise PlotError(f"param: {param!r} is not a grid parameter of this sweep ({', '.join(grid)})", "param")
    if group is not None and (group not in grid or group == param):
        raise PlotError(f"group: {group!r} must be another grid parameter ({', '.join(grid)})", "group")
    known = {m for r in done for m in r["final"]}
    if done and metric not in known:
        raise PlotError(f"metric: {metric!r} is not a metric of these runs ({', '.join(sorted(known))})", "metric")


def _values(done: list[dict[str, Any]], metric: str, param: str, v: Any, group: str | None, gv: Any) -> list[float]:
    return [float(r["final"][metric]) for r in done
            if r["values"][param] == v and (group is None or r["values"][group] == gv)]


def choose(spec: Any, runs: list[dict[str, Any]], metric: str | None, param: str | None,
           group: str | None) -> tuple[str, str, str | None]:
    """What to plot when the caller leaves it open: the ready sweep's defaults
    (its ``plot`` table), else the runs' first metric and the first grid
    parameter; the default group only where it is not the x axis."""
    metric = metric or spec.plot.get("metric") or next((m for r in runs for m in r["final"]), "robots_alive")
    param = param or spec.plot.get("param") or next(iter(spec.grid), "")
    if group is None and spec.plot.get("group") not in (None, param):
        group = spec.plot["group"]
    return metric, param, group


def plot(grid: dict[str, list[Any]], runs: list[dict[str, Any]], metric: str, param: str,
         group: str | None = None, title: str = "", kind: str = "box") -> bytes:
    """A PNG; PlotError names the bad argument."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if kind not in KINDS:
        raise PlotError(f"kind: {kind!r} is not one of {', '.join(KINDS)}", "kind")
    done = [r for r in runs if r["state"] == "done"]
    _check(grid, done, metric, param, group)
    xs = grid[param]
    if kind == "median":
        fig, ax = plt.subplots(figsize=(7.0, 4.6))
        for gv in (grid[group] if group is not None else [None]):
            meds = [statistics.median(d) if (d := _values(done, metric, param, v, group, gv)) else float("nan")
                    for v in xs]
            ax.plot(range(len(xs)), meds, marker="o", label=None if group is None else f"{group} = {_label(gv)}")
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
        ax.set_xlabel(param)
        ax.set_ylabel(f"median {metric}")
        ax.grid(alpha=0.3)
        if group is not None:
            ax.legend(fontsize=8)
    else:
        panels = grid[group] if group is not None else [None]
        ncols = min(3, len(panels))
        nrows = -(-len(panels) // ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(max(5.0, 4.2 * ncols), 3.6 * nrows + 0.6),
                                 squeeze=False, sharey=True)
        for extra in axes.flat[len(panels):]:
            extra.set_visible(False)
        for panel, gv in zip(axes.flat, panels, strict=False):
            data = [_values(done, metric, param, v, group, gv) for v in xs]
            panel.boxplot([d if d else [float("nan")] for d in data], whis=(0, 100),
                          tick_labels=[_label(v) for v in xs])
            panel.set_xlabel(param)
            if group is not None:
                panel.set_title(f"{group} = {_label(gv)}", fontsize=9)
            panel.grid(axis="y", alpha=0.3)
        for row in axes:
            row[0].set_ylabel(metric)
    fig.suptitle(f"{title or metric}  ({len(done)} runs)", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
