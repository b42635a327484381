"""How wide the search starts, against how soon its mean is below its start on the valley (run on
demand):

    python benchmarks/valley_start.py [--seeds 10] [--iterations 100] [--workers 2] [--tables]

GrouPS's ``progress`` profile starts at ``initial_variance`` v times the task's exploration scale
for the noise and as much again in the latent part (2 v in all per entry); the default and the
``moment`` profile (the default before the curvature fitted as factors) at their own start
(v = 1), the default also at v = 0.5 and 0.25; mirrored CMA-ES at its default 0.35. For each v
and condition of ``valley-36`` it records, over 10 seeds, the worst ratio of the noise-free mean's
error to its start after the 10th update, the last update at which that ratio is at or above 1
(the mean is below its start from the next on), and the ratio at the last iteration. Rows go to
``benchmarks/results/valley-start.csv`` and a table to ``valley-start.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from progress_pool import measured_rows, report, run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.experiments.backends import one_blas_thread
from groupps.tasks import make_task

RESULTS = Path(__file__).parent / "results"
VARIANCES = (1.0, 0.5, 0.25, 0.175)
CONDITIONS = (30.0, 100.0)
AT_THEIR_START = (("groups", "moment", 1.0), ("groups", "default", 1.0))
DEFAULT_NARROWER = (("groups", "default", 0.5), ("groups", "default", 0.25))
"""The default started narrower: does its start alone keep its mean above the start's error?"""
PEER = ("cmaes", "mirrored", 0.35)
"""Mirrored CMA-ES at its default start (sigma0^2 = 0.35 times the exploration scale)."""


def error_ratios(job: tuple[str, str, float, float, int, int]) -> list[float]:
    """The noise-free mean's error over its start after every update, (iterations + 1,)."""
    method, profile, variance, condition, seed, iterations = job
    task = make_task("valley-36", {"condition": condition})
    opt = make_optimizer(
        method, task.features, task.groupings["true"], profile=profile, seed=seed,
        exploration_scale=task.exploration_scale, initial_variance=variance * task.exploration_scale,
    )  # fmt: skip
    errors = [task.evaluate(opt.mean)["relative_error"]]
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, task.returns(k))
        errors.append(task.evaluate(opt.mean)["relative_error"])
    return list(np.array(errors) / errors[0])


def last_at_or_above_start(ratios: np.ndarray) -> int:
    """The last update (1-based) after which the error is at or above its start; 0 if none."""
    above = np.flatnonzero(ratios[1:] >= 1.0)
    return int(above[-1]) + 1 if above.size else 0


def table(rows: list[dict[str, object]], arms: list[tuple[str, str, float]], iterations: int) -> str:
    """The markdown table of the per-seed rows, one row per arm and condition."""
    lines = [
        f"| method | start variance | condition | worst after the 10th update | seeds below from the 10th"
        f" | last update at or above the start (median, max) | error at {iterations} |",
        "|---|---|---|---|---|---|---|",
    ]
    for method, profile, v in arms:
        for c in CONDITIONS:
            arm = [
                r
                for r in rows
                if (r["method"], r["profile"], float(r["initial_variance"]), float(r["condition"]))
                == (method, profile, v, c)
            ]
            worst = np.array([float(r["worst_after_10"]) for r in arm])
            last = np.array([int(r["last_above_start"]) for r in arm])
            final = np.array([float(r["final"]) for r in arm])
            below = f"{int(np.sum(last < 10))} of {len(arm)}"
            lines.append(
                f"| {method} {profile} | {v:g} | {c:g} | {worst.max():.3f} | {below}"
                f" | {np.median(last):g}, {last.max()} | {final.mean():.3f} ± {final.std(ddof=1):.3f} |"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = sweep_parser(__doc__.splitlines()[0])
    parser.add_argument("--tables", action="store_true", help="write the table from the CSV file only")
    args = parser.parse_args()
    arms = [("groups", "progress", v) for v in VARIANCES] + [*AT_THEIR_START, *DEFAULT_NARROWER, PEER]

    def measure() -> list[dict[str, object]]:
        jobs = [
            (method, profile, v, c, seed, args.iterations)
            for method, profile, v in arms
            for c in CONDITIONS
            for seed in range(args.seeds)
        ]
        ratios = run_jobs(error_ratios, jobs, args.workers, initializer=one_blas_thread)
        rows: list[dict[str, object]] = []
        for (method, profile, v, c, seed, _), r in zip(jobs, ratios, strict=True):
            e = np.array(r)
            rows.append({
                "method": method, "profile": profile, "initial_variance": v, "condition": c,
                "seed": seed, "worst_after_10": float(e[10:].max()),
                "last_above_start": last_at_or_above_start(e), "final": float(e[-1]),
            })  # fmt: skip
        return rows

    rows = measured_rows(RESULTS / "valley-start.csv", args.tables, measure)
    report(table(rows, arms, args.iterations), RESULTS / "valley-start.md")


if __name__ == "__main__":
    main()
