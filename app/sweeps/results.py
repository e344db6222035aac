"""A sweep's results as CSV: one row per run (grid values, seed, final
metrics), a long-format time series, or a summary per grid point (median and
quartiles of each final metric, over seeds: the table of the thesis' Fig. 5.3)."""

from __future__ import annotations

import csv
import io
import statistics
from collections.abc import Iterable
from typing import Any

RUN_COLUMNS = ("run", "seed", "state", "attempts", "error", "wall_s", "worker")


def _metric_names(runs: Iterable[dict[str, Any]]) -> list[str]:
    names: dict[str, None] = {}
    for r in runs:
        names.update(dict.fromkeys(r["final"]))
    return list(names)


def _num(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def runs_csv(grid: list[str], runs: list[dict[str, Any]]) -> str:
    """One row per run, in run order; a failed run has its error and empty metrics."""
    metrics = _metric_names(runs)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*grid, *RUN_COLUMNS, *metrics])
    for r in runs:
        w.writerow([*(_num(r["values"][g]) for g in grid), r["index"], r["seed"], r["state"], r["attempts"],
                    r["error"] or "", "" if r["wall_s"] is None else f"{r['wall_s']:.3f}", r["worker"] or "",
                    *(_num(r["final"][m]) if m in r["final"] else "" for m in metrics)])
    return buf.getvalue()


def series_csv(grid: list[str], runs: list[dict[str, Any]]) -> str:
    """Long format: one row per (run, sampled step, metric)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*grid, "run", "seed", "step", "time_s", "metric", "value"])
    for r in runs:
        s = r.get("series") or {}
        names = [k for k in s if k not in ("step", "time_s")]
        for i, step in enumerate(s.get("step", [])):
            for m in names:
                w.writerow([*(_num(r["values"][g]) for g in grid), r["index"], r["seed"], step,
                            _num(s["time_s"][i]), m, _num(s[m][i])])
    return buf.getvalue()


def summary_csv(grid: list[str], runs: list[dict[str, Any]]) -> str:
    """Per grid point and metric: runs done, median, first and third quartile of the final values."""
    metrics = _metric_names(runs)
    points: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in runs:
        points.setdefault(tuple(r["values"][g] for g in grid), []).append(r)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*grid, "metric", "runs", "median", "q1", "q3"])
    for key, rs in points.items():
        for m in metrics:
            vals = sorted(float(r["final"][m]) for r in rs if r["state"] == "done" and m in r["final"])
            if not vals:
                w.writerow([*map(_num, key), m, 0, "", "", ""])
                continue
            q1, _, q3 = statistics.quantiles(vals, n=4, method="inclusive") if len(vals) > 1 else (vals[0],) * 3
            w.writerow([*map(_num, key), m, len(vals), _num(statistics.median(vals)), _num(q1), _num(q3)])
    return buf.getvalue()
