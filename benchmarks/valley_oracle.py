"""What knowing the valley is worth: the error an evolution strategy reaches on the valley family when
its exploration has the ideal shape from the first iteration (run on demand):

    python benchmarks/valley_oracle.py [--seeds 10] [--iterations 100] [--workers 2]

The valley's ideal exploration is ``A^-1 (x) I_p`` (``docs/valley.md``). Mirrored CMA-ES with its
covariance adaptation off (pycma's ``CMA_on=0``: step-size control alone) searches the whitened
controllers ``Y = A^(1/2) K``, where the valley is a bowl, with the 30 rollouts an iteration of
every study. It starts at mirrored CMA-ES's variance across the valley (0.35 times the task's
exploration scale) and ``condition`` times that along it.
No learning method can start better; GrouPS's model class holds this exploration exactly. Rows
(final error per seed and the error at iterations 25 and 50) go to
``benchmarks/results/valley-oracle.csv`` and the mean ± std per task to ``valley-oracle.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from progress_pool import run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.tasks import make_task
from groupps.weighting import POPULATION_SIZE

RESULTS = Path(__file__).parent / "results"
TASKS = ("valley-36", "valley-72", "valley-144")


def one_run(job: tuple[str, int, int]) -> dict[str, object]:
    """One seed: the noise-free mean's error at iterations 25, 50 and the last."""
    name, seed, iterations = job
    task = make_task(name)
    values, vectors = np.linalg.eigh(task.metric_matrix)
    unwhiten = (vectors / np.sqrt(values)) @ vectors.T  # A^(-1/2), (D, D)
    with one_blas_thread():
        opt = make_optimizer(
            "cmaes", task.features, task.groupings["one"], profile="mirrored", seed=seed,
            exploration_scale=task.exploration_scale * task.condition, options={"CMA_on": 0},
            population_size=POPULATION_SIZE,
        )  # fmt: skip
        curve = []
        for _ in range(iterations):
            y = opt.ask()
            opt.tell(y, task.returns(unwhiten @ y))
            curve.append(float(task.relative_error((unwhiten @ opt.mean)[None])[0]))
    return {"task": name, "seed": seed, "at25": curve[24], "at50": curve[49], "final": curve[-1]}


def main() -> None:
    args = sweep_parser(__doc__.splitlines()[0]).parse_args()
    jobs = [(name, seed, args.iterations) for name in TASKS for seed in range(args.seeds)]
    rows = run_jobs(one_run, jobs, args.workers)
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(RESULTS / "valley-oracle.csv", rows, list(rows[0]))
    lines = [
        f"| task | seeds | iter 25 | iter 50 | iter {args.iterations} |",
        "|---|---|---|---|---|",
    ]
    for name in TASKS:
        mine = [r for r in rows if r["task"] == name]
        cells = [f"{np.mean([float(r[k]) for r in mine]):.3g} ± {np.std([float(r[k]) for r in mine]):.2g}"
                 for k in ("at25", "at50", "final")]  # fmt: skip
        lines.append(f"| {name} | {len(mine)} | " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    (RESULTS / "valley-oracle.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
