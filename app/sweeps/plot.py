"""Box plots of a final metric over one grid parameter, one box per value (as
the aggregation thesis draws its Figs 5.4-5.5); with ``group``, one panel per
value of a second parameter (Fig. 5.3's pairs), three panels a row. Agg backend: no display."""

from __future__ import annotations

import io
from typing import Any


class PlotError(ValueError):
    def __init__(self, message: str, field: str) -> None:
        super().__init__(message)
        self.field = field


def box_plot(grid: dict[str, list[Any]], runs: list[dict[str, Any]], metric: str, param: str,
             group: str | None = None, title: str = "") -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if param not in grid:
        raise PlotError(f"param: {param!r} is not a grid parameter of this sweep ({', '.join(grid)})", "param")
    if group is not None and (group not in grid or group == param):
        raise PlotError(f"group: {group!r} must be another grid parameter ({', '.join(grid)})", "group")
    done = [r for r in runs if r["state"] == "done"]
    known = {m for r in done for m in r["final"]}
    if done and metric not in known:
        raise PlotError(f"metric: {metric!r} is not a metric of these runs ({', '.join(sorted(known))})", "metric")
    panels = grid[group] if group is not None else [None]
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(max(5.0, 4.2 * ncols), 3.6 * nrows + 0.6), squeeze=False,
                             sharey=True)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax, gv in zip(axes.flat, panels, strict=False):
        data = [[float(r["final"][metric]) for r in done
                 if r["values"][param] == v and (group is None or r["values"][group] == gv)]
                for v in grid[param]]
        ax.boxplot([d if d else [float("nan")] for d in data], tick_labels=[f"{v:g}" if isinstance(v, float)
                                                                              else str(v) for v in grid[param]])
        ax.set_xlabel(param)
        if group is not None:
            ax.set_title(f"{group} = {gv}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    for row in axes:
        row[0].set_ylabel(metric)
    n = len(done)
    fig.suptitle(f"{title}  ({n} runs)" if title else f"{metric} over {param} ({n} runs)", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
