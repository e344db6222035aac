"""Coverage of the 140 x 115 cm arena by 2 and 13 robots (v = 30 cm/s, R_s = 15 cm)
against the chapter's estimate, eq. 12.17 (001 Sec. 12.6.2, Fig. 12.28).

Runs the ``homeostasis-coverage-2`` and ``-13`` presets over seeds, prints
the times at which the mean covered share reaches 50/80/90/95/99% and the
time eq. 12.17 gives for the whole arena, and writes the plot
``bench/kinetic_coverage.png`` (measured mean curves, eq. 12.17 dashed).

    .venv/bin/python bench/kinetic_coverage.py [--seeds 4] [--out bench/kinetic_coverage.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from app.batch import Job, run_many
from app.presets import load_preset
from app.sim.coverage import kinetic_cover_time, kinetic_coverage

LEVELS = (0.5, 0.8, 0.9, 0.95, 0.99)
V, R_S, AREA = 0.30, 0.15, 1.40 * 1.15


def first_time(t: np.ndarray, c: np.ndarray, level: float) -> float:
    hit = np.flatnonzero(c >= level)
    return float(t[hit[0]]) if len(hit) else float("nan")


def curves(seeds: int) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    ids = {2: "homeostasis-coverage-2", 13: "homeostasis-coverage-13"}
    jobs = [Job(pid, s) for pid in ids.values() for s in range(seeds)]
    res = run_many(jobs)
    out = {}
    for n, pid in ids.items():
        rs = [r for r in res if r["preset"] == pid]
        t = np.asarray(rs[0]["series"]["time_s"])
        out[n] = t, np.mean([np.asarray(r["series"]["coverage"]) for r in rs], axis=0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("kinetic_coverage.png"))
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = curves(args.seeds)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for (n, (t, c)), colour in zip(data.items(), ("tab:blue", "tab:red"), strict=True):
        eq = np.clip(kinetic_coverage(n, t, V, R_S, AREA), 0.0, 1.0)
        ax.plot(t, 100 * c, color=colour, label=f"N = {n}, measured (mean of {args.seeds} seeds)")
        ax.plot(t, 100 * eq, color=colour, linestyle="--", label=f"N = {n}, eq. 12.17")
        times = ", ".join(f"{int(100 * q)}%: {first_time(t, c, q):.1f} s" for q in LEVELS)
        print(f"N = {n}: measured {times}; eq. 12.17 covers the arena at {kinetic_cover_time(n, V, R_S, AREA):.1f} s")
    steps = load_preset("homeostasis-coverage-2").steps * load_preset("homeostasis-coverage-2").dt
    ax.set_xlim(0, steps)
    ax.set_ylim(0, 102)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("arena covered by the sensing discs (%)")
    ax.set_title("Coverage, 140 x 115 cm, v = 30 cm/s, R_s = 15 cm (001 Fig. 12.28)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
