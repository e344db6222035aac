"""The aggregation study's table: medians over seeds of ECS (10 and 13 cm),
TD and distance travelled for the four strategies, at the study's time
points (002, Figs 5.9-5.14).

    .venv/bin/python bench/aggregation_study.py [--seeds 5] [--workers N] [--prefix aggregation-strategy-]
"""

from __future__ import annotations

import argparse
import statistics

from app.batch import Job, at_step, run_many

STEPS = (2500, 20000, 40000, 80000, 160000)
METRICS = ("ecs_10cm", "ecs_13cm", "td_m", "distance_travelled_m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    ap.add_argument("--prefix", default="aggregation-strategy-", help="e.g. aggregation-arena-100-strategy-")
    args = ap.parse_args()
    jobs = [Job(f"{args.prefix}{k}", seed) for k in (1, 2, 3, 4) for seed in range(args.seeds)]
    results = run_many(jobs, args.workers)
    print(f"medians over {args.seeds} seeds, presets {args.prefix}1..4")
    print(f"{'metric':<22}{'step':>8}" + "".join(f"{'S' + str(k):>10}" for k in (1, 2, 3, 4)))
    for metric in METRICS:
        for step in STEPS:
            row = [statistics.median(at_step(r, metric, step) for r in results if r["preset"].endswith(str(k)))
                   for k in (1, 2, 3, 4)]
            print(f"{metric:<22}{step:>8}" + "".join(f"{v:>10.1f}" for v in row))


if __name__ == "__main__":
    main()
