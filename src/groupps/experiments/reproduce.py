"""The paper's named experiments: which methods run, what is compared and what is drawn.

Every experiment writes into its output folder ``results.csv`` (as ``groupps run``), ``summary.csv``
(per method: mean and std of the metric at iterations 10, 25, 50, 100, the rollouts used and Welch's
p-value at the last iteration against the reference method) and ``<name>.png`` / ``.pdf``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groupps.algorithms import reuses_samples
from groupps.checks import check_integer
from groupps.experiments import leglift, store
from groupps.experiments.figures import learning_curves, save_figure
from groupps.experiments.profiles import profile_for
from groupps.experiments.runner import SweepOptions, run_sweep
from groupps.experiments.spec import NO_GROUPING, RunSpec
from groupps.experiments.summary import MethodKey, summarise, summary_columns
from groupps.names import unknown_name
from groupps.tasks import make_task
from groupps.weighting import KEEP, POPULATION_SIZE

DEFAULT_SEEDS = 10
"""Runs per method unless an experiment or the command line says otherwise."""
DEFAULT_ITERATIONS = 100
"""Updates per run unless the command line says otherwise."""


@dataclass(frozen=True)
class Experiment:
    """A comparison on one task: methods as ((algorithm, grouping), legend label), a reference."""

    title: str
    task: str
    methods: tuple[tuple[MethodKey, str], ...]
    reference: MethodKey
    rollouts: int = POPULATION_SIZE
    keep: int = KEEP
    reuse: int = 0
    """Earlier samples told again each iteration, for the methods that can take them (CMA-ES runs
    with the same new rollouts and no reuse)."""
    seeds: int = DEFAULT_SEEDS
    """The default number of seeds."""
    illustrate: Callable[[Path, Sequence[Mapping[str, Any]]], list[Path]] | None = None
    """Draws extra pictures from the output folder and the result rows, after the runs."""
    populations: Mapping[MethodKey, Population] = field(default_factory=dict)
    """Methods that run with a population, settings and task options of their own (ARS with its
    paper's hyperparameters): they get as many iterations as give them the others' training
    rollouts."""


@dataclass(frozen=True)
class Population:
    """A method's own rollouts an iteration, and settings that replace its profile's."""

    rollouts: int
    settings: str = ""
    """As [`RunSpec.settings`][groupps.experiments.spec.RunSpec.settings]: a JSON object."""
    task_options: str = ""
    """As [`RunSpec.task_options`][groupps.experiments.spec.RunSpec.task_options], for this method's
    runs alone (ARS's reward shift)."""

    def iterations(self, iterations: int, rollouts: int) -> int:
        """The iterations that give at least the training rollouts of ``iterations`` updates of
        ``rollouts`` each."""
        return -(-iterations * rollouts // self.rollouts)


def cma_family(suffix: str = "") -> tuple[tuple[MethodKey, str], ...]:
    """CMA-ES and its restricted-covariance variants, the peers of every comparison, with ``suffix``
    appended to their labels."""
    return (
        (("cmaes", NO_GROUPING), f"CMA-ES (pycma){suffix}"),
        (("sepcma", NO_GROUPING), f"sep-CMA-ES (pycma){suffix}"),
        (("vkdcma", NO_GROUPING), f"VkD-CMA-ES (pycma){suffix}"),
    )


def _leg_lift(title: str, task: str) -> Experiment:
    """The paper's leg-lift protocol on a humanoid task: 10 new and 10 reused rollouts an iteration,
    the best 10 used, 3 seeds by default."""
    return Experiment(
        title=title,
        task=task,
        methods=(
            (("groups", "five"), "GrouPS, 5 groups (torso, arms, legs)"),
            (("groups", "one"), "GrouPS, 1 group"),
            (("pepper", NO_GROUPING), "PePPEr"),
            (("power", NO_GROUPING), "PoWER"),
            *cma_family(", no reuse"),
        ),
        reference=("groups", "five"),
        rollouts=10,
        keep=10,
        reuse=10,
        seeds=3,
        illustrate=leglift.illustrate,
    )


EXPERIMENTS: dict[str, Experiment] = {
    "fig4": Experiment(
        title="Bimanual reaching (paper Fig. 4)",
        task="bimanual",
        methods=(
            (("groups", "four"), "GrouPS, 4 groups"),
            (("groups", "arms"), "GrouPS, 2 groups (arms)"),
            (("groups", "one"), "GrouPS, 1 group"),
            (("pepper", NO_GROUPING), "PePPEr"),
            (("power", NO_GROUPING), "PoWER"),
            (("enac", NO_GROUPING), "episodic NAC"),
            *cma_family(),
        ),
        reference=("groups", "four"),
    ),
    "leglift": _leg_lift("Humanoid lifting its left leg (paper Fig. 7, on MuJoCo)", "humanoid"),
    "leglift-small-feet": _leg_lift(
        "Humanoid lifting its left leg, the first version: 22 x 10 cm soles", "humanoid-small-feet"
    ),
    "fig5": Experiment(
        title="Bimanual reaching, other split points (paper Fig. 5)",
        task="bimanual",
        methods=(
            (("groups", "four"), "original: (1l-4l) (5l 6l) (1r-4r) (5r 6r)"),
            (("groups", "swap1"), "Swap1: (1l 2l) (3l-6l) (1r 2r) (3r-6r)"),
            (("groups", "swap2"), "Swap2: pairs (1 2) (3 4) (5 6) per arm"),
            (("groups", "swap3"), "Swap3: (1l-3l) (4l-6l) (1r-3r) (4r-6r)"),
        ),
        reference=("groups", "four"),
    ),
    "fig6": Experiment(
        title="Bimanual reaching, joints swapped between arms (paper Fig. 6)",
        task="bimanual",
        methods=(
            (("groups", "four"), "original: (1l-4l) (5l 6l) (1r-4r) (5r 6r)"),
            (("groups", "swap4"), "Swap4: (1l 2l 2r 4l) (5l 5r) (1r 3l 3r 4r) (6l 6r)"),
            (("groups", "swap5"), "Swap5: (1l 6r 2r 4l) (3r 6l) (1r 3l 5l 4r) (5r 2l)"),
        ),
        reference=("groups", "four"),
    ),
}


def experiment(name: str) -> Experiment:
    """The experiment called ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise unknown_name("experiment", name, [*EXPERIMENTS, "scaling", "valley", "locomotion"]) from None


def specs(exp: Experiment, *, seeds: int, iterations: int, profile: str) -> list[RunSpec]:
    """The runs of an experiment (checked by [`run_sweep`][groupps.experiments.runner.run_sweep], or by
    `check_sweep` before)."""
    check_integer("seeds", seeds)
    runs = []
    for (algorithm, grouping), _ in exp.methods:
        own = exp.populations.get((algorithm, grouping))
        for seed in range(seeds):
            runs.append(
                RunSpec(
                    task=exp.task,
                    algorithm=algorithm,
                    grouping=grouping,
                    seed=seed,
                    iterations=iterations if own is None else own.iterations(iterations, exp.rollouts),
                    rollouts=exp.rollouts if own is None else own.rollouts,
                    keep=exp.keep,
                    profile=profile_for(profile, algorithm),
                    reuse=exp.reuse if reuses_samples(algorithm) else 0,
                    settings="" if own is None else own.settings,
                    task_options="" if own is None else own.task_options,
                )
            )
    return runs


def run_experiment(
    exp: Experiment,
    out: Path,
    stem: str,
    *,
    seeds: int | None = None,
    iterations: int = DEFAULT_ITERATIONS,
    profile: str = "default",
    options: SweepOptions | None = None,
) -> list[dict[str, Any]]:
    """Run ``exp`` (with ``exp.seeds`` seeds unless ``seeds`` is given) as ``options`` say, and write
    ``results.csv``, ``summary.csv`` and ``<stem>.png`` / ``.pdf`` into ``out``; started again on the
    same folder, it skips finished runs and resumes the others (see
    [`run_sweep`][groupps.experiments.runner.run_sweep]).

    Returns the summary rows (see [`summarise`][groupps.experiments.summary.summarise]) with the
    method's label and the profile.
    """
    runs = specs(exp, seeds=exp.seeds if seeds is None else seeds, iterations=iterations, profile=profile)
    metric = make_task(exp.task).metric
    rows = run_sweep(runs, out, options)
    summary = summarise(rows, metric, reference=exp.reference)
    labels = dict(exp.methods)
    for entry in summary:
        entry["method"] = labels[(entry["algorithm"], entry["grouping"])]
        entry["profile"] = profile_for(profile, entry["algorithm"])
    columns = ["method", "profile", *(k for k in summary_columns(summary) if k not in ("method", "profile"))]
    store.write_csv(Path(out) / "summary.csv", summary, columns)
    fig = learning_curves(
        rows,
        metric,
        exp.methods,
        title=f"{exp.title}, profile '{profile}': mean ± std over seeds",
        ylabel=f"{metric.replace('_', ' ')} of the mean policy",
        rollouts_per_iteration=None if exp.populations else exp.rollouts,
    )
    save_figure(fig, Path(out) / stem)
    if exp.illustrate is not None:
        exp.illustrate(Path(out), rows)
    return summary


def reproduce(name: str, out: Path, **kwargs: Any) -> list[dict[str, Any]]:
    """Run the named experiment (``fig4``, ``fig5``, ``fig6``) into ``out``; keyword arguments as
    for `run_experiment`."""
    return run_experiment(experiment(name), out, name, **kwargs)
