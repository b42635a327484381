"""ARS V2-t run here against the episode counts of its paper (run on demand):

    python benchmarks/ars_reproduction.py [--environments Swimmer-v5 ...] [--seeds 5] [--workers 2]
                                          [--variants v2-t v1-t] [--out runs/ars-reproduction]

Each environment runs ARS (``groupps.algorithms.ars``) on ``gym-state:<id>`` (normalised observations
and a bias: V2) with the paper's V2-t hyperparameters
(:data:`groupps.experiments.locomotion.ARS_HYPERPARAMETERS`), 2N rollouts an update, for twice the
episodes ARS V2-t needed on average in the paper's Table 1
(:data:`~groupps.experiments.locomotion.ARS_TABLE_1`). ``--variants v1-t`` runs the same on raw
observations (``normalise=False``, ARS V1-t, with the same hyperparameters), ``v2-t-no-bias`` on
the normalised observations without the constant feature (``bias=False``: ARS's policy class),
``v2-t-long`` as ``v2-t`` for five times the paper's count (do the seeds that miss get there
later?), ``v2-t-no-bias-study`` without the constant feature for the episodes ``reproduce
locomotion`` gives every method (to set beside the study's own ARS rows, which have the bias).
The sweeps are resumable in ``--out``. Per seed it records the training episodes until
the noise-free mean policy first reaches the paper's threshold (as ``reproduce locomotion`` counts
them) and the final and best returns, to ``benchmarks/results/ars-reproduction.csv``, and a table
per environment to ``ars-reproduction.md``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groupps.experiments import store
from groupps.experiments.backends import ProcessBackend
from groupps.experiments.locomotion import ARS_HYPERPARAMETERS, ARS_TABLE_1, run_outcome
from groupps.experiments.runner import NO_GROUPING, RunSpec, SweepOptions, run_sweep

RESULTS = Path(__file__).parent / "results"


@dataclass(frozen=True)
class Variant:
    """How a variant differs from ARS V2-t as the paper ran it: its label in the tables, the task
    options it adds (V1 acts on raw observations; ``v2-t-no-bias`` on the normalised ones alone,
    without the constant feature: ARS's own policies have no bias; the environment's ``shift``
    joins them where it has one) and its training episodes as a multiple of the paper's average
    count of V2-t."""

    label: str
    options: dict[str, object] = field(default_factory=dict)
    budget: int | None = 2
    """None: the episodes ``reproduce locomotion`` gives every method on the body."""


VARIANTS = {
    "v2-t": Variant("V2-t"),
    "v2-t-long": Variant("V2-t, five times the episodes", budget=5),
    "v1-t": Variant("V1-t", {"normalise": False}),
    "v2-t-no-bias": Variant("V2-t without the bias", {"bias": False}),
    "v2-t-no-bias-study": Variant("V2-t without the bias, the study's episodes", {"bias": False}, None),
}
"""The variants, in the tables' order."""


def sweep(env_id: str, variant: str, seeds: int) -> list[RunSpec]:
    """ARS's runs on one environment, for the variant's multiple of the paper's average episode
    count of V2-t, or for the study's episodes."""
    ars = ARS_HYPERPARAMETERS[env_id]
    rollouts = 2 * ars.directions
    multiple, bench = VARIANTS[variant].budget, ARS_TABLE_1[env_id]
    episodes = bench.episodes if multiple is None else multiple * bench.ars_episodes
    iterations = -(-episodes // rollouts)
    settings = json.dumps(ars.settings())
    options = {**VARIANTS[variant].options, **ars.task_options()}
    return [
        RunSpec(
            task=f"gym-state:{env_id}",
            algorithm="ars",
            grouping=NO_GROUPING,
            seed=seed,
            iterations=iterations,
            rollouts=rollouts,
            keep=1,
            settings=settings,
            task_options=json.dumps(options) if options else "",
        )
        for seed in range(seeds)
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--environments", nargs="+", default=["Swimmer-v5"], choices=list(ARS_HYPERPARAMETERS)
    )
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--variants", nargs="+", default=["v2-t"], choices=list(VARIANTS))
    parser.add_argument("--out", type=Path, default=Path("runs/ars-reproduction"))
    args = parser.parse_args()
    ran = [(e, v) for e in args.environments for v in args.variants]
    earlier = RESULTS / "ars-reproduction.csv"
    per_seed = [  # the variants not run now keep their rows
        r for r in (store.read_csv(earlier) if earlier.exists() else [])
        if (r["environment"], r["variant"]) not in ran
    ]  # fmt: skip
    for env_id, variant in ran:
        bench = ARS_TABLE_1[env_id]
        folder = args.out / f"{env_id}-{variant}"
        options = SweepOptions(backend=ProcessBackend(args.workers))
        rows = run_sweep(sweep(env_id, variant, args.seeds), folder, options)
        for seed in range(args.seeds):
            run = sorted((r for r in rows if int(r["seed"]) == seed), key=lambda r: int(r["iteration"]))
            outcome = run_outcome(run, bench.threshold)
            episodes = outcome.episodes_to_threshold
            per_seed.append({
                "environment": env_id, "variant": variant, "seed": seed, "episodes": int(run[-1]["rollouts"]),
                "threshold": bench.threshold, "episodes_to_threshold": "" if episodes is None else episodes,
                "final_return": outcome.final_return, "best_return": outcome.best_return,
                "ars_v2t_episodes_v1_env": bench.ars_episodes,
            })  # fmt: skip
    lines = [variant_line(per_seed, env_id, variant) for env_id, variant in _variants(per_seed)]
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(RESULTS / "ars-reproduction.csv", per_seed, list(per_seed[0]))
    header = [
        "| environment | run here | threshold | ARS V2-t's episodes (paper, v1) | budget here"
        " | seeds reaching it | median episodes to it | per seed | final return (mean ± std)"
        " | best return (mean) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    table = header + lines + ["", *beside_the_study(per_seed)]
    (RESULTS / "ars-reproduction.md").write_text("\n".join(table) + "\n")
    print("\n".join(table))


def _variants(per_seed: list[dict[str, object]]) -> list[tuple[str, str]]:
    """The (environment, variant) pairs of the rows, in order of `VARIANTS` within each environment."""
    pairs = {(str(r["environment"]), str(r["variant"])) for r in per_seed}
    environments = dict.fromkeys(str(r["environment"]) for r in per_seed)
    return [(e, v) for e in environments for v in VARIANTS if (e, v) in pairs]


def _seeds(
    per_seed: list[dict[str, object]], env_id: str, variant: str
) -> tuple[list[dict[str, object]], list[int | None]]:
    """One variant's rows by seed, and each seed's training episodes to the threshold (None: not
    reached)."""
    mine = sorted(
        (r for r in per_seed if (r["environment"], r["variant"]) == (env_id, variant)),
        key=lambda r: int(str(r["seed"])),
    )
    reached = [
        None if r["episodes_to_threshold"] == "" else int(str(r["episodes_to_threshold"])) for r in mine
    ]
    return mine, reached


def variant_line(per_seed: list[dict[str, object]], env_id: str, variant: str) -> str:
    """One variant's row of the table: its seeds reaching the threshold, the median episodes to it,
    each seed's, and the final and best returns."""
    bench = ARS_TABLE_1[env_id]
    mine, reached = _seeds(per_seed, env_id, variant)
    hits = [n for n in reached if n is not None]
    finals = np.array([float(r["final_return"]) for r in mine])
    best = np.array([float(r["best_return"]) for r in mine])
    each = " ".join("-" if n is None else str(n) for n in reached)
    return (
        f"| {env_id} | ARS {VARIANTS[variant].label} | {bench.threshold:g} | {bench.ars_episodes}"
        f" | {mine[0]['episodes']} | {len(hits)} of {len(mine)}"
        f" | {np.median(hits) if hits else '-'} | {each}"
        f" | {finals.mean():.0f} ± {finals.std():.0f} | {best.mean():.0f} |"
    )


def beside_the_study(per_seed: list[dict[str, object]]) -> list[str]:
    """ARS run here beside every method of ``reproduce locomotion`` on the same environments
    (``benchmarks/results/locomotion-ars-budgets-summary.csv``): seeds reaching the threshold and
    the median
    episodes to it."""
    study = store.read_csv(RESULTS / "locomotion-ars-budgets-summary.csv")
    lines = [
        "| environment | method | training episodes | seeds reaching the threshold | median episodes to it |",
        "|---|---|---|---|---|",
    ]
    for env_id in dict.fromkeys(str(r["environment"]) for r in per_seed):
        for row in (r for r in study if r["environment"] == env_id):
            median = row["median_episodes_to_threshold"] or "-"
            lines.append(
                f"| {env_id} | {row['method']} | {row['episodes']} | {row['seeds_reaching']} of"
                f" {row['seeds']} | {median} |"
            )
        for variant in (v for e, v in _variants(per_seed) if e == env_id):
            mine, reached = _seeds(per_seed, env_id, variant)
            hits = [n for n in reached if n is not None]
            median = f"{np.median(hits):g}" if hits else "-"
            lines.append(
                f"| {env_id} | ARS {VARIANTS[variant].label}, run here | {mine[0]['episodes']}"
                f" | {len(hits)} of {len(mine)} | {median} |"
            )
    return lines


if __name__ == "__main__":
    main()
