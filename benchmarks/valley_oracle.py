"""What knowing the valley is worth: the error an evolution strategy reaches on the valley family when
its exploration has the ideal shape from the first iteration, and what GrouPS's step-size control
makes of that shape (run on demand):

    python benchmarks/valley_oracle.py [--seeds 10] [--iterations 100] [--workers 2]

The valley's ideal exploration is ``A^-1 (x) I_p`` (``docs/valley.md``). Three searches have it
from the start, each with the 30 rollouts an iteration of every study, at mirrored CMA-ES's
variance across the valley (0.35 times the task's exploration scale) and ``condition`` times that
along it:

- ``CMA-ES, covariance off``: mirrored CMA-ES with its covariance adaptation off (pycma's
  ``CMA_on=0``: step-size control alone, which pycma makes two-point adaptation from 300
  parameters up, so on every valley) searching the whitened controllers ``Y = A^(1/2) K``, where
  the valley is a bowl;
- ``GrouPS, W and tau held, CSA`` and ``GrouPS, W and tau held, TPA``: GrouPS's ``curvature``
  profile with W spanning W* and every group's noise set to that exploration after every update, so
  that only the mean and sigma move, with cumulative or two-point step-size adaptation.

No learning method can start better; GrouPS's model class holds this exploration exactly. Rows
(final error per seed and the error at iterations 25 and 50) go to
``benchmarks/results/valley-oracle.csv`` and the mean ± std per method and task to
``valley-oracle.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from progress_pool import run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.algorithms.base import Optimizer
from groupps.algorithms.latent_search import LatentSearch
from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.tasks import make_task
from groupps.tasks.valley import ValleyTask
from groupps.weighting import POPULATION_SIZE

RESULTS = Path(__file__).parent / "results"
TASKS = ("valley-36", "valley-72", "valley-144")
ACROSS = 0.35
"""The start's variance across the valley, in units of the task's exploration scale (mirrored
CMA-ES's default)."""
METHODS = ("CMA-ES, covariance off", "GrouPS, W and tau held, CSA", "GrouPS, W and tau held, TPA")


def held_groups(task: ValleyTask, seed: int, step_size: str) -> tuple[LatentSearch, np.ndarray, np.ndarray]:
    """GrouPS's ``curvature`` profile at the ideal exploration, and the W (D, K) and tau (G,) to hold."""
    opt = make_optimizer(
        "groups", task.features, task.groupings["true"], profile="curvature", seed=seed,
        exploration_scale=task.exploration_scale, population_size=POPULATION_SIZE, step_size=step_size,
    )  # fmt: skip
    assert isinstance(opt, LatentSearch)
    across = ACROSS * task.exploration_scale
    w = np.zeros_like(opt.w)
    w[:, :2] = np.linalg.qr(task.synergies)[0] * np.sqrt(across * (task.condition - 1))
    tau = np.full_like(opt.tau, 1.0 / across)
    opt.w, opt.tau = w.copy(), tau.copy()
    return opt, w, tau


def one_run(job: tuple[str, str, int, int]) -> dict[str, object]:
    """One seed of one method: the noise-free mean's error at iterations 25, 50 and the last."""
    name, method, seed, iterations = job
    task = make_task(name)
    assert isinstance(task, ValleyTask)
    values, vectors = np.linalg.eigh(task.metric_matrix)
    unwhiten = (vectors / np.sqrt(values)) @ vectors.T  # A^(-1/2), (D, D)
    curve = []
    with one_blas_thread():
        if method == METHODS[0]:
            opt: Optimizer = make_optimizer(
                "cmaes", task.features, task.groupings["one"], profile="mirrored", seed=seed,
                exploration_scale=task.exploration_scale * task.condition,
                options={"CMA_on": 0}, population_size=POPULATION_SIZE,
            )  # fmt: skip
            for _ in range(iterations):
                y = opt.ask()
                opt.tell(y, task.returns(unwhiten @ y))
                curve.append(float(task.relative_error((unwhiten @ opt.mean)[None])[0]))
        else:
            groups, w, tau = held_groups(task, seed, "csa" if method.endswith("CSA") else "tpa")
            for _ in range(iterations):
                k = groups.ask()
                groups.tell(k, task.returns(k))
                groups.w, groups.tau = w.copy(), tau.copy()
                curve.append(float(task.relative_error(groups.mean[None])[0]))
    return {
        "task": name,
        "method": method,
        "seed": seed,
        "at25": curve[24],
        "at50": curve[49],
        "final": curve[-1],
    }


def main() -> None:
    args = sweep_parser(__doc__.splitlines()[0]).parse_args()
    jobs = [
        (name, method, seed, args.iterations)
        for name in TASKS
        for method in METHODS
        for seed in range(args.seeds)
    ]
    rows = run_jobs(one_run, jobs, args.workers)
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(RESULTS / "valley-oracle.csv", rows, list(rows[0]))
    lines = [
        f"| task | method | seeds | iter 25 | iter 50 | iter {args.iterations} |",
        "|---|---|---|---|---|---|",
    ]
    for name in TASKS:
        for method in METHODS:
            mine = [r for r in rows if r["task"] == name and r["method"] == method]
            cells = [f"{np.mean([float(r[k]) for r in mine]):.3g} ± {np.std([float(r[k]) for r in mine]):.2g}"
                     for k in ("at25", "at50", "final")]  # fmt: skip
            lines.append(f"| {name} | {method} | {len(mine)} | " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    (RESULTS / "valley-oracle.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
