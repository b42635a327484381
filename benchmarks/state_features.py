"""GrouPS with state features: its fit to the actions against its fit in controller space, beside
CMA-ES and PoWER with the same budget, on gymnasium's Pusher-v5 and Swimmer-v5 (run on demand):

    python benchmarks/state_features.py [--seeds 5] [--iterations 60] [--workers 2] [--methods ...]

Every run is a linear policy on state features (``gym-state:<id>``, horizon 200, 30 rollouts, the
best 15 kept), built by :class:`groupps.experiments.runner.RunSpec` with its method's optimiser
overrides and task options: the observations scaled by their bounds, ``[s / scale, 1]``
(``normalise=False``, what 0.2 did), or running-normalised (``normalise=True``, ARS V2). Rows of the
methods run replace their old rows in ``benchmarks/results/state-features.csv`` (``--methods`` runs
a subset), and the summary
(mean ± std over seeds of the noise-free policy's return, and how many seeds end below the zero
policy's return) to ``state-features.md``. For GrouPS it also records the first update's step
``|M_1 - M_0|`` beside ``|mean of the kept K_h - M_0|``, and the condition number of the kept
rollouts' feature Gram matrix at the first update.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from progress_pool import run_jobs

from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.experiments.runner import NO_GROUPING, RunSpec
from groupps.weighting import best_rollouts

RESULTS = Path(__file__).parent / "results"
ENVIRONMENTS = ("Pusher-v5", "Swimmer-v5")
SCALED = {"horizon": 200, "normalise": False}
NORMALISED = {"horizon": 200, "normalise": True}
CONTROLLERS = {"state_fit": "controllers"}
METHODS: dict[str, tuple[str, str, dict[str, object], dict[str, object]]] = {
    "GrouPS, fit to the actions (0.2)": ("groups", "classic", {"state_fit": "actions"}, SCALED),
    "GrouPS, fit to the actions, prior variance 1": (
        "groups",
        "classic",
        {"state_fit": "actions", "prior_variance": 1.0},
        SCALED,
    ),
    "GrouPS, fit in controller space": ("groups", "classic", CONTROLLERS, SCALED),
    "GrouPS adaptive, controller space": ("groups", "adaptive", CONTROLLERS, SCALED),
    "CMA-ES": ("cmaes", "default", {}, SCALED),
    "PoWER": ("power", "default", {}, SCALED),
    "GrouPS, controller space, normalised observations": ("groups", "classic", CONTROLLERS, NORMALISED),
    "GrouPS adaptive, controller space, normalised": ("groups", "adaptive", CONTROLLERS, NORMALISED),
    "CMA-ES, normalised observations": ("cmaes", "default", {}, NORMALISED),
    "PoWER, normalised observations": ("power", "default", {}, NORMALISED),
}
EVERY = 10


def one_run(job: tuple[str, str, int, int]) -> dict[str, object]:
    env_id, label, seed, iterations = job
    algorithm, profile, overrides, task_options = METHODS[label]
    spec = RunSpec(
        task=f"gym-state:{env_id}",
        algorithm=algorithm,
        grouping="one" if algorithm == "groups" else NO_GROUPING,
        seed=seed,
        profile=profile,
        iterations=iterations,
        task_options=json.dumps(task_options),
    )
    with one_blas_thread():
        task, opt = spec.build(overrides)
        row: dict[str, object] = {"environment": env_id, "method": label, "seed": seed}
        row["zero_policy"] = task.evaluate(opt.mean)["return"]
        for iteration in range(1, iterations + 1):
            controllers = opt.ask()
            returns, seen = task.rollout(controllers)
            before = opt.mean
            opt.tell(controllers, returns, features=seen)
            if iteration == 1 and algorithm == "groups":
                index, _ = best_rollouts(returns, spec.keep)
                kept = seen[index]
                gram = np.einsum("htp,htq,ht->pq", kept, kept, 1 / np.einsum("htp,htp->ht", kept, kept))
                row["first_step"] = float(np.linalg.norm(opt.mean - before))
                row["kept_shift"] = float(np.linalg.norm(controllers[index].mean(0) - before))
                row["gram_condition"] = float(np.linalg.cond(gram))
            if iteration % EVERY == 0:
                row[f"at{iteration}"] = task.evaluate(opt.mean)["return"]
        for column in ("first_step", "kept_shift", "gram_condition"):
            row.setdefault(column, "")
    return row


def table(rows: list[dict[str, object]], iterations: int) -> str:
    """The markdown summary of the per-run rows."""
    final = f"at{iterations}"
    lines = [
        f"| environment | method | zero policy | iteration {iterations // 2} | iteration {iterations} "
        "| seeds below the zero policy | first step abs(M1 - M0) | abs(mean kept K - M0) |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def stat(values: list[float], digits: str = ".3g") -> str:
        return f"{np.mean(values):{digits}} ± {np.std(values):.2g}"

    for env_id in ENVIRONMENTS:
        for label in METHODS:
            runs = [r for r in rows if r["environment"] == env_id and r["method"] == label]
            if not runs:
                continue
            below = sum(float(r[final]) < float(r["zero_policy"]) for r in runs)
            step = [float(r["first_step"]) for r in runs if r["first_step"] != ""]
            shift = [float(r["kept_shift"]) for r in runs if r["kept_shift"] != ""]
            lines.append(
                f"| {env_id} | {label} | {stat([float(r['zero_policy']) for r in runs])} "
                f"| {stat([float(r[f'at{iterations // 2}']) for r in runs])} "
                f"| {stat([float(r[final]) for r in runs])} | {below} of {len(runs)} "
                f"| {stat(step) if step else ''} | {stat(shift) if shift else ''} |"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=60)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    args = parser.parse_args()
    if args.iterations % (2 * EVERY):
        parser.error(f"--iterations must be a multiple of {2 * EVERY}")
    jobs = [
        (env, label, seed, args.iterations)
        for env in ENVIRONMENTS
        for label in args.methods
        for seed in range(args.seeds)
    ]
    rows = run_jobs(one_run, jobs, args.workers)
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / "state-features.csv"
    if path.exists():  # keep the other methods' rows (read back as numbers)
        kept = [r for r in store.read_csv_numbers(path) if r["method"] not in args.methods]
        rows = kept + rows
        order = list(METHODS)
        rows.sort(key=lambda r: (ENVIRONMENTS.index(str(r["environment"])), order.index(str(r["method"]))))
    store.write_csv(path, rows, list(rows[0]))
    summary = table(rows, args.iterations)
    (RESULTS / "state-features.md").write_text(summary)
    print(summary)


if __name__ == "__main__":
    main()
