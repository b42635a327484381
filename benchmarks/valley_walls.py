"""Why GrouPS's mean first rises on the valley where CMA-ES's does not (run on demand):

    python benchmarks/valley_walls.py [--seeds 10] [--iterations 20] [--workers 2] [--tables]

On ``valley-36`` at condition 100, for GrouPS's ``progress`` profile and ``classic`` started as wide
as mirrored CMA-ES (0.175 times the task's scale in the noise and as much again in the latent part,
0.35 per entry; CMA-ES's sigma0^2 = 0.35 times it), the default at its own start and mirrored
CMA-ES, it records after every update, over seeds:

- the noise-free mean's error across the valley's walls, ``condition (K - K*) phi . (I - P)
  (K - K*) phi``, over the start's error (P the projector onto span(W*));
- the pull: how much of the mean's wall offset the update takes back, ``-<shift, offset> /
  <offset, offset>`` in the walls' metric (1: all of it);
- the next samples' variance along the offset, a direction of the D p controller entries, over
  what an isotropic search of the same spread across the walls gives there (1: the exploration
  does not single the offset out).

Rows go to ``benchmarks/results/valley-walls.csv`` and a table to ``valley-walls.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from progress_pool import measured_rows, report, run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.experiments.backends import one_blas_thread
from groupps.tasks import make_task

RESULTS = Path(__file__).parent / "results"
CONDITION = 100.0
ARMS = (
    ("groups", "progress", 0.175),
    ("groups", "classic", 0.175),
    ("groups", "default", 1.0),
    ("cmaes", "mirrored", 0.35),
)
"""(method, profile, start variance in units of the task's exploration scale)."""
SHOWN = (2, 3, 5, 10, 20)
"""The updates the table shows."""
COLUMNS = ("wall_error", "pull", "spread_along_offset")
"""The three measures of `wall_trace`, in its order."""


def wall_trace(job: tuple[str, str, float, int, int]) -> list[tuple[float, float, float]]:
    """Per update (iterations,): the mean's wall error over the start's error, the pull on the wall
    offset, and the samples' variance along it over an isotropic search's (NaN at the first
    update, which has no offset yet)."""
    method, profile, variance, seed, iterations = job
    task = make_task("valley-36", {"condition": CONDITION})
    span = np.linalg.qr(task.synergies)[0]
    walls = np.eye(task.action_dim) - span @ span.T
    phi = task.features

    def inner(a: np.ndarray, b: np.ndarray) -> float:
        """The walls' metric on controllers (D, p)."""
        return float(np.sum((a @ phi.T) * (walls @ (b @ phi.T))))

    opt = make_optimizer(
        method, task.features, task.groupings["true"], profile=profile, seed=seed,
        exploration_scale=task.exploration_scale, initial_variance=variance * task.exploration_scale,
    )  # fmt: skip
    rows = []
    for _ in range(iterations):
        before = opt.mean.copy()
        k = opt.ask()
        offset = before - task.optimum
        steps = k - before
        wall_offset = inner(offset, offset)
        if wall_offset > 0.0:
            along = np.mean([inner(y, offset) ** 2 for y in steps]) / wall_offset
            isotropic = np.mean([inner(y, y) for y in steps]) / (walls.trace() * phi.shape[1])
            spread = float(along / isotropic)
        else:
            spread = float("nan")
        opt.tell(k, task.returns(k))
        shift = opt.mean - before
        pull = -inner(shift, offset) / wall_offset if wall_offset > 0.0 else float("nan")
        # the error of the mean's offset across the walls alone, in the task's own units
        wall_error = task.relative_error((task.optimum + walls @ (opt.mean - task.optimum))[None])[0]
        rows.append((float(wall_error), pull, spread))
    return rows


def table(rows: list[dict[str, object]]) -> str:
    """The markdown table: per arm, the three measures at the `SHOWN` updates, means over seeds."""
    head = ", ".join(f"{u}" for u in SHOWN)
    lines = [
        f"| method | start variance | wall error after updates {head} | pull at updates {head}"
        f" | variance along the offset at updates {head} |",
        "|---|---|---|---|---|",
    ]
    for method, profile, v in ARMS:
        arm = [
            r
            for r in rows
            if (r["method"], r["profile"], float(r["initial_variance"])) == (method, profile, v)
        ]
        cells = [
            ", ".join(
                f"{np.nanmean([float(r[column]) for r in arm if int(r['update']) == u]):.3g}" for u in SHOWN
            )
            for column in COLUMNS
        ]
        lines.append(f"| {method} {profile} | {v:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = sweep_parser(__doc__.splitlines()[0])
    parser.set_defaults(iterations=max(SHOWN))
    parser.add_argument("--tables", action="store_true", help="write the table from the CSV file only")
    args = parser.parse_args()

    def measure() -> list[dict[str, object]]:
        jobs = [(m, p, v, seed, args.iterations) for m, p, v in ARMS for seed in range(args.seeds)]
        traces = run_jobs(wall_trace, jobs, args.workers, initializer=one_blas_thread)
        return [
            {"method": m, "profile": p, "initial_variance": v, "seed": seed, "update": u}
            | dict(zip(COLUMNS, values, strict=True))
            for (m, p, v, seed, _), trace in zip(jobs, traces, strict=True)
            for u, values in enumerate(trace, 1)
        ]

    rows = measured_rows(RESULTS / "valley-walls.csv", args.tables, measure)
    report(table(rows), RESULTS / "valley-walls.md")


if __name__ == "__main__":
    main()
