"""Linear state-feedback policies on gymnasium's MuJoCo locomotion tasks, against ARS's sample counts.

``groupps reproduce locomotion --out DIR`` runs, on each environment (by default Swimmer-v5,
Hopper-v5 and HalfCheetah-v5; Walker2d-v5 and Ant-v5 on request), GrouPS with every named limb
grouping of the body and with one group, ARS V2-t with its paper's hyperparameters for the body
(`ARS_HYPERPARAMETERS`), PoWER, CMA-ES, sep-CMA-ES and VkD-CMA-ES, each for the same training
episodes (`ARS_TABLE_1`'s budget: 30 an iteration, and 2N for ARS, which runs more iterations). The
policy is linear in the running-normalised observation and a bias (``gym-state:<id>``, the
environment's own 1000-step episodes; see `groupps.tasks.gym`), ARS's without the bias, its own
policy class. It writes one experiment folder
per environment (as ``reproduce fig4`` does), and:

- ``DIR/summary.csv``: per environment and method, the final return of the noise-free mean policy,
  the best it reached after an update, how many seeds reached ARS's reward threshold and the training episodes
  they needed (median and each seed's), beside the episodes ARS needed (`ARS_TABLE_1`);
- ``DIR/locomotion.png`` / ``.pdf``: the return against the training episodes, one panel per
  environment, with the threshold drawn.

Episodes to the threshold count the training rollouts told before the first update whose mean
policy's return reaches it; the noise-free evaluations are not counted (ARS counts its training
episodes too).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from groupps.checks import check_integer
from groupps.experiments import store
from groupps.experiments.figures import draw_curve, finish_axes, legend_outside, save_figure
from groupps.experiments.metrics import metric_label
from groupps.experiments.reproduce import Experiment, Population, cma_family, run_experiment, specs
from groupps.experiments.runner import SweepOptions, check_sweep
from groupps.experiments.spec import NO_GROUPING, RunSpec
from groupps.experiments.summary import MethodKey
from groupps.names import unknown_name
from groupps.tasks.gym import LIMB_GROUPS
from groupps.weighting import POPULATION_SIZE

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn
    from matplotlib.figure import Figure


SEEDS = 5
"""Runs per method by default: an hour on 2 cores for the default environments."""


@dataclass(frozen=True)
class Benchmark:
    """One environment of the study: its budget, and ARS's threshold and result on its v1 version."""

    episodes: int
    """Training episodes per run, the study's budget: at least ARS V2-t's count on the three
    default bodies (30 an iteration for every method but ARS, which takes 2N)."""
    threshold: float
    """ARS's reward threshold (Table 1)."""
    ars_episodes: int
    """Episodes ARS V2-t needed on average to reach the threshold on the v1 environment (Table 1)."""


ARS_TABLE_1: dict[str, Benchmark] = {
    "Swimmer-v5": Benchmark(episodes=900, threshold=325, ars_episodes=427),
    "Hopper-v5": Benchmark(episodes=1980, threshold=3120, ars_episodes=1973),
    "HalfCheetah-v5": Benchmark(episodes=1710, threshold=3430, ars_episodes=1707),
    "Walker2d-v5": Benchmark(episodes=1200, threshold=4390, ars_episodes=24000),
    "Ant-v5": Benchmark(episodes=600, threshold=3580, ars_episodes=20800),
}
"""Per environment: this study's budget, and from Mania, Guy & Recht, "Simple random search provides
a competitive approach to reinforcement learning" (NeurIPS 2018, arXiv:1803.07055), Table 1, the
reward threshold and the average episodes ARS V2-t needed to reach it. ARS ran the v1 environments
(MuJoCo 1.31, gym 0.9); the v5 environments differ in their models, rewards and termination, so the
thresholds are the published ones, not calibrated to v5."""

DEFAULT_ENVIRONMENTS = ("Swimmer-v5", "Hopper-v5", "HalfCheetah-v5")


@dataclass(frozen=True)
class ARSHyperparameters:
    """ARS V2-t's hyperparameters for one environment (Algorithm 1's names)."""

    step_size: float
    """alpha"""
    noise: float
    """nu, the standard deviation of the perturbations"""
    directions: int
    """N"""
    top: int
    """b, the best directions used"""
    shift: float = 0.0
    """subtracted from every step's reward in training (the gymnasium task's ``shift``): the
    survival bonus, 1 on Hopper, Walker2d and Ant"""

    def settings(self) -> dict[str, float | int]:
        """The ARS settings ([`ARSConfig`][groupps.algorithms.ars.ARSConfig]) besides the population 2N."""
        return {"noise": self.noise, "step_size": self.step_size, "top": self.top}

    def task_options(self) -> dict[str, float]:
        """The gymnasium task's options ARS trains with: its ``shift``, where it has one."""
        return {"shift": self.shift} if self.shift else {}

    def population(self) -> Population:
        """ARS's population 2N, these settings and its task options, for an experiment's methods:
        its ``shift``, and its own policy class, the normalised observations without the constant
        feature (``bias=False``), with which it reaches the thresholds more often than with the
        bias (``docs/locomotion.md``, "ARS run here")."""
        options = {**self.task_options(), "bias": False}
        return Population(2 * self.directions, json.dumps(self.settings()), json.dumps(options))


ARS_HYPERPARAMETERS: dict[str, ARSHyperparameters] = {
    "Swimmer-v5": ARSHyperparameters(step_size=0.02, noise=0.01, directions=1, top=1),
    "Hopper-v5": ARSHyperparameters(step_size=0.01, noise=0.025, directions=8, top=4, shift=1.0),
    "HalfCheetah-v5": ARSHyperparameters(step_size=0.02, noise=0.03, directions=32, top=4),
    "Walker2d-v5": ARSHyperparameters(step_size=0.03, noise=0.025, directions=40, top=30, shift=1.0),
    "Ant-v5": ARSHyperparameters(step_size=0.015, noise=0.025, directions=60, top=20, shift=1.0),
}
"""ARS V2-t's hyperparameters per environment, from the appendix of Mania, Guy & Recht (arXiv:1803.07055,
the table of the hyperparameters behind Table 1), for the v1 environments, with the survival bonus
subtracted from every step's reward in training on Hopper, Walker2d and Ant (their ``shift``)."""


ARS_KEY: MethodKey = ("ars", NO_GROUPING)


def methods(env_id: str) -> tuple[tuple[MethodKey, str], ...]:
    """GrouPS with each named limb grouping of the body and with one group, ARS V2-t, PoWER and the
    CMA-ES family."""
    limbs = LIMB_GROUPS.get(env_id.split("-")[0], {})
    return (
        *((("groups", label), f"GrouPS, {len(groups)} groups ({label})") for label, groups in limbs.items()),
        (("groups", "one"), "GrouPS, 1 group"),
        (ARS_KEY, "ARS V2-t (run here)"),
        (("power", NO_GROUPING), "PoWER"),
        *cma_family(),
    )


def experiments(environments: Sequence[str] = DEFAULT_ENVIRONMENTS) -> list[tuple[str, Experiment]]:
    """(environment, experiment) for each chosen environment; ``ValueError`` for an unknown one."""
    for env_id in environments:
        if env_id not in ARS_TABLE_1:
            raise unknown_name("locomotion environment", env_id, list(ARS_TABLE_1))
    found = []
    for env_id in environments:
        listed = methods(env_id)
        exp = Experiment(
            title=f"{env_id}, linear policy on normalised observations",
            task=f"gym-state:{env_id}",
            methods=listed,
            reference=listed[0][0],
            seeds=SEEDS,
            populations={ARS_KEY: ARS_HYPERPARAMETERS[env_id].population()},
        )
        found.append((env_id, exp))
    return found


def budget(env_id: str, iterations: int | None = None, episodes: int | None = None) -> int:
    """The iterations of 30 rollouts a run of ``env_id`` gets: ``iterations``, or enough for
    ``episodes`` training episodes, or for the environment's budget (`ARS_TABLE_1`) when neither
    is given (a 0 stays 0, to be refused); ``ValueError`` when both are."""
    if iterations is not None and episodes is not None:
        raise ValueError("give the iterations or the budget in episodes, not both")
    if iterations is not None:
        return iterations
    episodes = ARS_TABLE_1[env_id].episodes if episodes is None else episodes
    check_integer("budget", episodes)
    return -(-episodes // POPULATION_SIZE)


def sweeps(
    seeds: int,
    iterations: int | None,
    profile: str,
    environments: Sequence[str] = DEFAULT_ENVIRONMENTS,
    episodes: int | None = None,
) -> dict[str, list[RunSpec]]:
    """Environment -> the runs of its sweep (unchecked), for the `budget` of ``iterations`` or
    ``episodes``."""
    return {
        env_id: specs(exp, seeds=seeds, iterations=budget(env_id, iterations, episodes), profile=profile)
        for env_id, exp in experiments(environments)
    }


def check(
    seeds: int,
    iterations: int | None,
    profile: str,
    environments: Sequence[str] = DEFAULT_ENVIRONMENTS,
    episodes: int | None = None,
) -> list[RunSpec]:
    """Check every run of the study (``ValueError`` naming the problem); returns them all."""
    found = sweeps(seeds, iterations, profile, environments, episodes)
    for runs in found.values():
        check_sweep(runs)
    return [spec for runs in found.values() for spec in runs]


def episodes_to_threshold(rows: Sequence[dict[str, Any]], threshold: float) -> int | None:
    """The training rollouts used when one run's mean policy first reaches a return of
    ``threshold``; None if it never does. ``rows``: the run's rows in iteration order."""
    for row in rows:
        if -float(row["negative_return"]) >= threshold:
            return int(row["rollouts"])
    return None


@dataclass(frozen=True)
class RunOutcome:
    """What one run reached: the final and best return of its mean policy (the best after an
    update) and the training rollouts to a threshold (None if it never got there)."""

    final_return: float
    best_return: float
    episodes_to_threshold: int | None


def run_outcome(rows: Sequence[dict[str, Any]], threshold: float) -> RunOutcome:
    """The `RunOutcome` of one run's rows, in iteration order (row 0 before any update)."""
    returns = [-float(row["negative_return"]) for row in rows]
    return RunOutcome(returns[-1], max(returns[1:]), episodes_to_threshold(rows, threshold))


def summary_row(
    env_id: str, key: MethodKey, label: str, runs: Sequence[Sequence[dict[str, Any]]]
) -> dict[str, Any]:
    """The summary row (see the module's docstring) of one method's runs on ``env_id``: ``runs``
    holds each seed's rows of ``results.csv`` or of a run's ``metrics.csv``, in iteration order
    (row 0 before any update), seeds in order."""
    bench = ARS_TABLE_1[env_id]
    outcomes = [run_outcome(run, bench.threshold) for run in runs]
    finals = np.array([o.final_return for o in outcomes])
    best = np.array([o.best_return for o in outcomes])
    reached = [o.episodes_to_threshold for o in outcomes]
    hits = [n for n in reached if n is not None]
    return {
        "environment": env_id,
        "method": label,
        "algorithm": key[0],
        "grouping": key[1],
        "seeds": len(runs),
        "episodes": int(runs[0][-1]["rollouts"]),
        "final_return_mean": float(finals.mean()),
        "final_return_std": float(finals.std()),
        "best_return_mean": float(best.mean()),
        "threshold": bench.threshold,
        "seeds_reaching": len(hits),
        "median_episodes_to_threshold": float(np.median(hits)) if hits else "",
        "episodes_to_threshold": " ".join("-" if n is None else str(n) for n in reached),
        "ars_v2t_episodes_v1_env": bench.ars_episodes,
    }


def _method_rows(
    env_id: str, exp: Experiment, results: Sequence[dict[str, Any]], seeds: int
) -> list[dict[str, Any]]:
    """The summary rows of one environment, one per method of ``exp``."""
    return [
        summary_row(
            env_id,
            key,
            label,
            [
                sorted(
                    (r for r in results if (r["algorithm"], r["grouping"]) == key and int(r["seed"]) == seed),
                    key=lambda r: int(r["iteration"]),
                )
                for seed in range(seeds)
            ],
        )
        for key, label in exp.methods
    ]


def locomotion(
    out: Path,
    *,
    environments: Sequence[str] = DEFAULT_ENVIRONMENTS,
    seeds: int = SEEDS,
    iterations: int | None = None,
    episodes: int | None = None,
    profile: str = "default",
    options: SweepOptions | None = None,
) -> list[dict[str, Any]]:
    """Run the study into ``out`` as ``options`` say, for the `budget` of ``iterations`` or
    ``episodes`` (neither: each environment's of `ARS_TABLE_1`); returns the rows of
    ``out/summary.csv``. Started again on the same folder, it skips finished runs and resumes the
    others."""
    check(seeds, iterations, profile, environments, episodes)  # before any file is written
    out = Path(out)
    rows: list[dict[str, Any]] = []
    curves: dict[str, list[dict[str, Any]]] = {}
    for env_id, exp in experiments(environments):
        run_experiment(
            exp,
            out / env_id,
            env_id,
            seeds=seeds,
            iterations=budget(env_id, iterations, episodes),
            profile=profile,
            options=options,
        )
        results = store.read_csv(out / env_id / "results.csv")
        rows.extend(_method_rows(env_id, exp, results, seeds))
        curves[env_id] = results
    store.write_csv(out / "summary.csv", rows, list(rows[0]))
    save_figure(locomotion_figure(curves, dict(experiments(environments))), out / "locomotion")
    return rows


def locomotion_figure(curves: dict[str, list[dict[str, Any]]], exps: dict[str, Experiment]) -> Figure:
    """One panel per environment: the mean policy's return (mean ± std over seeds) against the
    training episodes, with ARS's threshold dashed."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.0 + 5.0 * len(curves), 4.5), layout="constrained")
    labels = list(dict.fromkeys(label for exp in exps.values() for _, label in exp.methods))
    for i, (env_id, results) in enumerate(curves.items()):
        ax = fig.add_subplot(1, len(curves), i + 1)
        for key, label in exps[env_id].methods:
            mine = [r for r in results if (r["algorithm"], r["grouping"]) == key]
            episodes = sorted({int(r["rollouts"]) for r in mine})
            returns = np.array(
                [[-float(r["negative_return"]) for r in mine if int(r["rollouts"]) == n] for n in episodes]
            )  # (iterations, seeds)
            draw_curve(ax, episodes, returns, label, labels.index(label), "std")
        threshold = ARS_TABLE_1[env_id].threshold
        ax.axhline(threshold, color="0.35", linestyle="--", linewidth=1, label="ARS threshold")
        ylabel = metric_label("policy_return")
        finish_axes(ax, xlabel="training episodes", ylabel=ylabel, title=f"{env_id}: mean ± std")
    legend_outside(fig)
    return fig


def threshold_line(task: str, metric: str) -> float | None:
    """ARS's reward threshold (`ARS_TABLE_1`) in the units of ``metric`` for a gymnasium task
    of the table (``gym:<id>`` or ``gym-state:<id>``) and a return metric; None otherwise."""
    env_id = task.partition(":")[2] if task.startswith(("gym:", "gym-state:")) else ""
    if env_id not in ARS_TABLE_1 or metric not in ("negative_return", "policy_return"):
        return None
    threshold = float(ARS_TABLE_1[env_id].threshold)
    return -threshold if metric == "negative_return" else threshold
