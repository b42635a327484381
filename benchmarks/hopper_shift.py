"""GrouPS and the CMA-ES family trained on Hopper-v5 with the survival bonus subtracted (the
task's ``shift``, which ARS trains with), beside the locomotion study's methods at ARS's budget
(run on demand): does the bonus limit them?

The runs are sweeps of ``groupps run``, one method each, and the study's summary:

    groupps run --task gym-state:Hopper-v5 --task-option shift=1 --iterations 66 --seeds 5 \\
        --algorithm A --out runs/hopper-shift/A          # A = groups, cmaes, sepcma
    groupps run ... --setting initial_variance=V --out runs/hopper-narrow/A   # a narrow start
    groupps run ... --profile groups=es --setting initial_variance=V ...     # GrouPS's rows of 0.4

The GrouPS rows without a profile in their label were measured when ``es`` was the default; the
row labelled ``flat profile`` is today's default (``--setting initial_variance=0.01`` alone), run
under its name of then.
    python benchmarks/hopper_shift.py --runs runs/hopper-shift/* \\
        --study benchmarks/results/locomotion-ars-budgets-summary.csv

Each sweep's runs are summarised as the study summarises a method (`summary_row`: the final and
best return of the mean policy on the environment's own return, the seeds reaching ARS's threshold
of 3120 and their episodes) and written with the study's Hopper-v5 rows to
``benchmarks/results/hopper-shift-summary.csv``, where the rows of sweeps not given keep their
place; ``python scripts/summary_table.py`` renders it
as the study's table (``hopper-shift.md``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from groupps.experiments import store
from groupps.experiments.locomotion import methods, summary_row

RESULTS = Path(__file__).parent / "results"
ENVIRONMENT = "Hopper-v5"


def sweep_runs(folder: Path) -> tuple[tuple[str, str], str, list[list[dict[str, str]]]]:
    """The (algorithm, grouping) of a sweep of one method on Hopper-v5 with the shift, its
    profile and settings as a label's tail (``", flat profile, initial variance 0.01"``; empty at
    the default profile and settings) and its
    finished runs' rows (each run's ``metrics.csv``, seeds in order); ``ValueError`` if a run is
    of another task, another method or without the shift."""
    runs, keys = [], set()
    configs = {run: json.loads((run / "config.json").read_text()) for run in folder.glob("runs/*")}
    for run, config in sorted(configs.items(), key=lambda item: item[1]["seed"]):
        options = json.loads(config["task_options"] or "{}")
        if config["task"] != f"gym-state:{ENVIRONMENT}" or options != {"shift": 1}:
            raise ValueError(f"{run} is not a run on {ENVIRONMENT} with shift=1: {config}")
        keys.add((config["algorithm"], config["grouping"], config["profile"], config["settings"]))
        if (run / "metrics.csv").exists():  # a run still going has none yet
            runs.append(store.read_csv(run / "metrics.csv"))
    if len(keys) != 1 or not runs:
        raise ValueError(f"{folder} must hold finished runs of one method, got {sorted(keys)}")
    algorithm, grouping, profile, settings = keys.pop()
    tail = "" if profile == "default" else f", {profile} profile"
    tail += "".join(
        f", {name.replace('_', ' ')} {value}" for name, value in json.loads(settings or "{}").items()
    )
    return (algorithm, grouping), tail, runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--runs",
        type=Path,
        nargs="+",
        required=True,
        help="sweeps with the shift, one method each",
    )
    parser.add_argument("--study", type=Path, required=True, help="the locomotion study's summary.csv")
    args = parser.parse_args()
    rows = [row for row in store.read_csv(args.study) if row["environment"] == ENVIRONMENT]
    new = []
    for folder in args.runs:
        key, settings, runs = sweep_runs(folder)
        label = f"{dict(methods(ENVIRONMENT))[key]}, with the shift{settings}"
        new.append(summary_row(ENVIRONMENT, key, label, runs))
    summary = RESULTS / "hopper-shift-summary.csv"
    study = {row["method"] for row in rows}
    ran = {row["method"] for row in new}
    earlier = [  # the sweeps not given now keep their rows
        row for row in (store.read_csv(summary) if summary.exists() else [])
        if row["method"] not in study | ran
    ]  # fmt: skip
    rows += earlier + new
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(summary, rows, list(rows[0]))
    print(f"wrote {summary}")


if __name__ == "__main__":
    main()
