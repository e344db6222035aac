"""Metric time series: sampled every k steps, exported as CSV
(``step,time_s,<metric>...``) with a run-metadata JSON beside it."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any


class Recorder:
    def __init__(self, metric_names: tuple[str, ...], every: int) -> None:
        self.names = metric_names
        self.every = max(1, every)
        self.rows: list[tuple[int, float, tuple[float, ...]]] = []

    def record(self, step: int, time_s: float, values: dict[str, float]) -> None:
        if self.rows and self.rows[-1][0] == step:
            self.rows.pop()  # the same step sampled again (final sample) replaces
        self.rows.append((step, time_s, tuple(float(values[k]) for k in self.names)))

    def due(self, step: int) -> bool:
        return step % self.every == 0

    @property
    def last(self) -> dict[str, float]:
        if not self.rows:
            return {}
        return dict(zip(self.names, self.rows[-1][2], strict=True))

    def series(self) -> dict[str, list[float]]:
        out: dict[str, list[float]] = {"step": [r[0] for r in self.rows], "time_s": [r[1] for r in self.rows]}
        for k, name in enumerate(self.names):
            out[name] = [r[2][k] for r in self.rows]
        return out

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["step", "time_s", *self.names])
        for step, t, vals in self.rows:
            w.writerow([step, repr(round(t, 9)), *(repr(v) for v in vals)])
        return buf.getvalue()

    def write(self, path: str | Path, metadata: dict[str, Any]) -> Path:
        """Write the CSV and ``<name>.meta.json`` next to it; returns the JSON path."""
        path = Path(path)
        path.write_text(self.to_csv())
        meta = path.with_suffix(".meta.json")
        meta.write_text(json.dumps(metadata, indent=2, sort_keys=True, default=str) + "\n")
        return meta
