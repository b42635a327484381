"""The initial exploration scale on the locomotion bodies (run on demand, not a test).

    python benchmarks/locomotion_scale.py [--workers 2] [--all] [--seeds 5] [--environments ID ...]

Every method of ``groupps reproduce locomotion`` starts from its ``default`` profile's initial
variance per controller entry (GrouPS 1.0, CMA-ES 0.35), chosen on the bimanual task with time
features. With normalised observations, p of them with unit variance, a controller entry of
variance v gives actions of standard deviation about sqrt(v p), several times the torque bound at
v = 1. This runs GrouPS's ``classic`` profile (the default up to 0.3.0) and CMA-ES at v = 0.1 (and
GrouPS at 0.35 on Hopper and Walker2d), GrouPS's ``adaptive``, ``memory``, ``unmirrored`` and
``default`` profiles and mirrored CMA-ES at 0.1, with the study's budgets and seeds, and writes
``benchmarks/results/locomotion-scale.csv`` (one row per run) and ``locomotion-scale.md`` (mean ±
std of the final return over the seeds). Runs already in the CSV are kept, unless ``--all`` runs
every one again; ``--seeds N`` adds the missing seeds up to N, and ``--environments`` restricts the
new runs to those bodies.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from progress_pool import run_jobs

from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.experiments.locomotion import ARS_TABLE_1
from groupps.experiments.runner import NO_GROUPING, RunSpec

RESULTS = Path(__file__).parent / "results"
RUNS = (
    ("Hopper-v5", "groups", "one", 0.35, "classic"),
    ("Hopper-v5", "groups", "one", 0.1, "classic"),
    ("Hopper-v5", "groups", "one", 0.1, "adaptive"),
    ("Hopper-v5", "groups", "one", 0.1, "memory"),
    ("Hopper-v5", "groups", "one", 0.1, "unmirrored"),
    ("Hopper-v5", "groups", "one", 0.1, "default"),
    ("Hopper-v5", "cmaes", NO_GROUPING, 0.1, "default"),
    ("Hopper-v5", "cmaes", NO_GROUPING, 0.1, "mirrored"),
    ("HalfCheetah-v5", "groups", "legs", 0.1, "classic"),
    ("HalfCheetah-v5", "groups", "legs", 0.1, "adaptive"),
    ("HalfCheetah-v5", "groups", "legs", 0.1, "memory"),
    ("HalfCheetah-v5", "groups", "legs", 0.1, "unmirrored"),
    ("HalfCheetah-v5", "groups", "legs", 0.1, "default"),
    ("HalfCheetah-v5", "groups", "one", 0.1, "classic"),
    ("HalfCheetah-v5", "cmaes", NO_GROUPING, 0.1, "default"),
    ("HalfCheetah-v5", "cmaes", NO_GROUPING, 0.1, "mirrored"),
    ("Walker2d-v5", "groups", "legs", 0.1, "classic"),
    ("Walker2d-v5", "groups", "legs", 0.1, "adaptive"),
    ("Walker2d-v5", "groups", "legs", 0.1, "memory"),
    ("Walker2d-v5", "groups", "legs", 0.1, "unmirrored"),
    ("Walker2d-v5", "groups", "legs", 0.1, "default"),
    ("Walker2d-v5", "groups", "one", 0.35, "classic"),
    ("Walker2d-v5", "groups", "one", 0.1, "classic"),
    ("Walker2d-v5", "cmaes", NO_GROUPING, 0.1, "default"),
    ("Walker2d-v5", "cmaes", NO_GROUPING, 0.1, "mirrored"),
    ("Ant-v5", "groups", "legs", 0.1, "memory"),
    ("Ant-v5", "cmaes", NO_GROUPING, 0.1, "default"),
)
"""(environment, algorithm, grouping, initial variance, profile)."""
KEY = ("environment", "algorithm", "grouping", "initial_variance", "profile")
"""The columns that name a configuration."""
SEEDS = 5
"""Seeds 0..4 unless ``--seeds`` asks for more."""


def one_run(job: tuple[str, str, str, float, str, int]) -> dict[str, object]:
    env_id, algorithm, grouping, variance, profile, seed = job
    iterations = ARS_TABLE_1[env_id].iterations
    spec = RunSpec(
        task=f"gym-state:{env_id}",
        algorithm=algorithm,
        grouping=grouping,
        profile=profile,
        seed=seed,
        iterations=iterations,
    )
    with one_blas_thread():
        task, opt = spec.build({"initial_variance": variance})
        for _ in range(iterations):
            controllers = opt.ask()
            outcome = task.rollout(controllers)
            opt.tell(controllers, outcome.returns, features=outcome.features)
        final = task.evaluate(opt.mean)["return"]
        task.close()
    return {
        "environment": env_id,
        "algorithm": algorithm,
        "grouping": grouping,
        "initial_variance": variance,
        "profile": profile,
        "seed": seed,
        "episodes": iterations * spec.rollouts,
        "final_return": final,
    }


def table(rows: list[dict[str, object]]) -> str:
    """The markdown summary: one row per configuration."""
    lines = [
        "| environment | method | initial variance | final return (mean ± std) | per seed |",
        "|---|---|---|---|---|",
    ]
    for run in RUNS:
        env_id, algorithm, grouping, variance, profile = run
        finals = [float(r["final_return"]) for r in rows if configuration(r) == run]  # type: ignore[arg-type]
        if not finals:
            continue
        if algorithm == "cmaes":
            method = "CMA-ES" if profile == "default" else f"CMA-ES, {profile}"
        else:
            method = f"GrouPS ({grouping}), {profile}"
        per_seed = ", ".join(f"{v:.0f}" for v in finals)
        mean = f"{np.mean(finals):.0f} ± {np.std(finals):.0f}"
        lines.append(f"| {env_id} | {method} | {variance:g} | {mean} | {per_seed} |")
    return "\n".join(lines) + "\n"


def configuration(row: dict[str, object]) -> tuple[object, ...]:
    """The configuration a row of the CSV belongs to."""
    return tuple(row[column] for column in KEY)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--all", action="store_true", help="run every configuration again")
    parser.add_argument("--seeds", type=int, default=SEEDS, help="seeds 0..N-1 of every configuration")
    parser.add_argument("--environments", nargs="+", choices=sorted({run[0] for run in RUNS}))
    args = parser.parse_args()
    path = RESULTS / "locomotion-scale.csv"
    kept = [] if args.all or not path.exists() else store.read_csv_numbers(path)
    done = {(configuration(row), row["seed"]) for row in kept}
    jobs = [
        (*run, seed)
        for run in RUNS
        if args.environments is None or run[0] in args.environments
        for seed in range(args.seeds)
        if (run, seed) not in done
    ]
    fresh = run_jobs(one_run, jobs, args.workers) if jobs else []
    rows = kept + fresh
    rows.sort(key=lambda r: (RUNS.index(configuration(r)), r["seed"]))  # type: ignore[arg-type]
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(path, rows, [*KEY, "seed", "episodes", "final_return"])
    summary = table(rows)
    (RESULTS / "locomotion-scale.md").write_text(summary)
    print(summary)


if __name__ == "__main__":
    main()
