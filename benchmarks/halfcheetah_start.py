"""GrouPS's initial variance on HalfCheetah-v5 at ARS's budget, beside ARS run here (run on demand):
what limits GrouPS there.

The runs are sweeps of ``groupps run`` and the locomotion study, read from their folders:

    groupps reproduce locomotion --environments HalfCheetah-v5 --out runs/locomotion
    groupps run --task gym-state:HalfCheetah-v5 --grouping legs --iterations 57 --seeds 5 \\
        --setting initial_variance=V --out runs/hc-start/vV          # V = 0.1, 0.01
    groupps run --task gym-state:HalfCheetah-v5 --algorithm cmaes --iterations 57 --seeds 5 \\
        --setting initial_variance=0.02 --out runs/hc-start-cmaes/v0.02
    python benchmarks/halfcheetah_start.py --study runs/locomotion/HalfCheetah-v5 \\
        --starts runs/hc-start runs/hc-start-cmaes

GrouPS with the legs as groups and CMA-ES at the study's default variances (1.0 and 0.35), at every
``vV`` folder's (the method read from its runs' ``config.json``), and ARS V2-t: per seed the final
and best return of the mean policy, the training episodes to ARS's
threshold of 3430 and the exploration's spread per controller entry at the end (the
``exploration_rms`` column), to ``benchmarks/results/halfcheetah-start.csv``, and per configuration
the seeds reaching the threshold, their median episodes, the final return and the spread at the
end (mean ± std over seeds) to ``halfcheetah-start.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from groupps.experiments import store
from groupps.experiments.locomotion import ARS_TABLE_1, methods, run_outcome

RESULTS = Path(__file__).parent / "results"
ENVIRONMENT = "HalfCheetah-v5"
THRESHOLD = ARS_TABLE_1[ENVIRONMENT].threshold
LABELS = dict(methods(ENVIRONMENT))
"""The study's label of each (algorithm, grouping)."""


def seed_rows(label: str, runs: list[Path]) -> list[dict[str, object]]:
    """One row per finished run folder (its ``metrics.csv``; a run still going has none yet)."""
    found = []
    for run in runs:
        if not (run / "metrics.csv").exists():
            continue
        rows = store.read_csv(run / "metrics.csv")
        outcome = run_outcome(rows, THRESHOLD)
        episodes = outcome.episodes_to_threshold
        found.append({
            "method": label,
            "seed": int(rows[-1]["seed"]),
            "episodes": int(rows[-1]["rollouts"]),
            "final_return": outcome.final_return,
            "best_return": outcome.best_return,
            "episodes_to_threshold": "" if episodes is None else episodes,
            "exploration_rms_end": float(rows[-1]["exploration_rms"]),
        })  # fmt: skip
    return found


def run_method(run: Path) -> tuple[str, str]:
    """(algorithm, grouping) of a run folder, from its ``config.json``."""
    config = json.loads((run / "config.json").read_text())
    return (config["algorithm"], config["grouping"])


def table(rows: list[dict[str, object]]) -> str:
    """Per method: the seeds reaching the threshold, their median episodes, final return and spread."""
    lines = [
        f"| method | seeds | episodes | seeds reaching {THRESHOLD:g} | median episodes to it "
        "| final return | best return (mean) | exploration spread at the end |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label in dict.fromkeys(str(r["method"]) for r in rows):
        mine = [r for r in rows if r["method"] == label]
        reached = [int(r["episodes_to_threshold"]) for r in mine if r["episodes_to_threshold"] != ""]
        final = [float(r["final_return"]) for r in mine]
        rms = [float(r["exploration_rms_end"]) for r in mine]
        best = np.mean([float(r["best_return"]) for r in mine])
        median = f"{np.median(reached):.0f}" if reached else ""
        lines.append(
            f"| {label} | {len(mine)} | {mine[0]['episodes']} | {len(reached)} of {len(mine)} | {median} "
            f"| {np.mean(final):.0f} ± {np.std(final):.0f} | {best:.0f} "
            f"| {np.mean(rms):.2g} ± {np.std(rms):.1g} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--study", type=Path, required=True, help="the locomotion study's HalfCheetah-v5 folder"
    )
    parser.add_argument(
        "--starts", type=Path, nargs="+", required=True, help="folders of vV sweeps, one method each"
    )
    args = parser.parse_args()
    rows = []
    for method, start in ((("groups", "legs"), "1"), (("cmaes", "none"), "0.35")):
        runs = sorted(args.study.glob(f"runs/{'-'.join(method)}-seed*"))
        rows += seed_rows(f"{LABELS[method]}, initial variance {start} (default)", runs)
        for starts in args.starts:
            for folder in sorted(starts.glob("v*"), key=lambda f: -float(f.name[1:])):
                runs = sorted(folder.glob("runs/*"))
                if runs and run_method(runs[0]) == method:
                    rows += seed_rows(f"{LABELS[method]}, initial variance {folder.name[1:]}", runs)
    rows += seed_rows(LABELS[("ars", "none")], sorted(args.study.glob("runs/ars-none-seed*")))
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(RESULTS / "halfcheetah-start.csv", rows, list(rows[0]))
    summary = table(rows)
    (RESULTS / "halfcheetah-start.md").write_text(summary)
    print(summary)


if __name__ == "__main__":
    main()
