"""Metric time series: sampled every k steps, exported as CSV
(``step,time_s,<metric>...``) with a run-metadata JSON beside it.

A recorder keeps at most ``cap`` sampling intervals (plus the row at step 0
and a final off-grid sample). When a long run reaches the cap, it halves its
resolution: it keeps every other row and doubles its interval, so the series
still covers the whole run in O(cap) rows. Runs under the cap are untouched.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from app.sim.atomic import write_text_atomic

MAX_SAMPLES = 100_000
"""Default cap: the sampling intervals a recorder keeps at full resolution. Sweep runs are
limited to this many samples (app/sweeps/spec.py), so no sweep run is ever thinned."""


class Recorder:
    def __init__(self, metric_names: tuple[str, ...], every: int, cap: int = MAX_SAMPLES) -> None:
        self.names = metric_names
        self.every = max(1, every)
        self.cap = max(2, cap)
        self.thinned = 0  # how many times the resolution was halved
        self.rows: list[tuple[int, float, tuple[float, ...]]] = []

    def record(self, step: int, time_s: float, values: dict[str, float]) -> None:
        if self.rows and self.rows[-1][0] == step:
            self.rows.pop()  # the same step sampled again (final sample) replaces
        self.rows.append((step, time_s, tuple(float(values[k]) for k in self.names)))
        while len(self.rows) > self.cap + 2:  # + step 0 and a final off-grid sample
            self._halve()

    def _halve(self) -> None:
        """Every other row and twice the interval; step 0 and the latest sample stay."""
        self.every *= 2
        last = self.rows[-1]
        self.rows = [r for r in self.rows[:-1] if r[0] % self.every == 0]
        self.rows.append(last)
        self.thinned += 1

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
        write_text_atomic(path, self.to_csv())  # a stop mid-write never leaves a truncated file
        meta = path.with_suffix(".meta.json")
        write_text_atomic(meta, json.dumps(metadata, indent=2, sort_keys=True, default=str) + "\n")
        return meta
