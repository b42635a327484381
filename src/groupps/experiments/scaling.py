"""Where latent synergies should pay off: the same methods on task families of growing dimension.

``groupps reproduce valley --out DIR`` runs the same comparison on the valley family (``valley-36``
and ``valley-72``, ``docs/valley.md``), where the exploration that pays lies in GrouPS's model class.

``groupps reproduce scaling --out DIR`` runs, on every task of the bimanual family (6, 12, 25, 50
links per arm) and of the synergy family (D = 16, 30, 60, 120), GrouPS with the task's matching
grouping and with one group, PePPEr, PoWER, CMA-ES, sep-CMA-ES and VkD-CMA-ES, all with the same
rollout budget. It writes one experiment folder per task (as ``reproduce fig4`` does), and
``DIR/summary.csv`` and ``DIR/scaling.png`` / ``.pdf``: the final metric against the number of action
dimensions.

For the synergy tasks the summary also says how close each latent method's W came to the true
synergies: the largest principal angle between span(W*) and W's dominant subspace, and for GrouPS
with the true grouping whether the factor activity per group (see
`groupps.algorithms.activity`) found exactly the true patterns.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from groupps.algorithms.activity import factor_activity
from groupps.experiments import store
from groupps.experiments.figures import legend_outside, line_style, save_figure
from groupps.experiments.reproduce import (
    DEFAULT_ITERATIONS,
    DEFAULT_SEEDS,
    Experiment,
    cma_family,
    run_experiment,
    specs,
)
from groupps.experiments.run_folder import load_run
from groupps.experiments.runner import SweepOptions, check_sweep
from groupps.experiments.spec import NO_GROUPING, RunSpec, run_name
from groupps.experiments.summary import MethodKey, mean_column, p_column, std_column
from groupps.tasks import make_task
from groupps.tasks.synergy import PlantedSynergyTask, subspace_angles_deg

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn
    from matplotlib.figure import Figure

FAMILIES: dict[str, tuple[tuple[str, ...], str]] = {
    "bimanual": (("bimanual", "bimanual-12", "bimanual-25", "bimanual-50"), "four"),
    "synergy": (("synergy", "synergy-30", "synergy-60", "synergy-120"), "true"),
    "valley": (("valley-36", "valley-72"), "true"),
}
"""Family -> (its tasks, the grouping that matches their structure). ``valley-144`` is left out of
its family's study: full CMA-ES takes 1.5 s an iteration there on 2 cores (its covariance has 1584^2
entries), so it is measured with the cheaper peers in ``benchmarks/ablation.py progress``."""

STUDIES: dict[str, tuple[str, ...]] = {"scaling": ("bimanual", "synergy"), "valley": ("valley",)}
"""The ``reproduce`` studies built on these families: ``scaling`` (the many-joints study) and
``valley`` (where the latent space must pay off, ``docs/valley.md``)."""


def methods(matching: str) -> tuple[tuple[MethodKey, str], ...]:
    """The compared methods, given the family's matching grouping."""
    return (
        (("groups", matching), f"GrouPS, matching groups ({matching})"),
        (("groups", "one"), "GrouPS, 1 group"),
        (("pepper", NO_GROUPING), "PePPEr"),
        (("power", NO_GROUPING), "PoWER"),
        *cma_family(),
    )


def experiments(families: tuple[str, ...] = STUDIES["scaling"]) -> list[tuple[str, Experiment]]:
    """(family, experiment) for every task of the chosen families."""
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown task families {unknown}; known: {', '.join(FAMILIES)}")
    found = []
    for family in families:
        tasks, matching = FAMILIES[family]
        for task in tasks:
            exp = Experiment(
                title=f"{task} ({make_task(task).action_dim} action dimensions)",
                task=task,
                methods=methods(matching),
                reference=("groups", matching),
            )
            found.append((family, exp))
    return found


def check(seeds: int, iterations: int, profile: str, families: tuple[str, ...]) -> list[RunSpec]:
    """Check every run of the study (``ValueError`` naming the problem); returns them all."""
    found = [
        specs(exp, seeds=seeds, iterations=iterations, profile=profile) for _, exp in experiments(families)
    ]
    for runs in found:
        check_sweep(runs)
    return [spec for runs in found for spec in runs]


def _synergy_recovery(
    task: PlantedSynergyTask, folder: Path, key: MethodKey, seeds: int
) -> dict[str, float | str]:
    """Mean largest principal angle (degrees) and, with alpha and the true grouping, the fraction of
    seeds whose active-factor patterns equal the truth."""
    angles, matches = [], []
    for seed in range(seeds):
        _, policy = load_run(folder / "runs" / run_name(key[0], key[1], seed))
        if "W" not in policy:
            return {"angle_deg": "", "activity_match": ""}
        angles.append(float(subspace_angles_deg(task.synergies, policy["W"]).max()))
        if "alpha" in policy and key[1] == "true":
            active = factor_activity(policy["alpha"])[: task.n_groups]  # the idle or extra group holds none
            found = sorted(tuple(int(m) for m in np.flatnonzero(col)) for col in active.T if col.any())
            matches.append(float(found == sorted(task.patterns)))
    return {
        "angle_deg": float(np.mean(angles)),
        "activity_match": float(np.mean(matches)) if matches else "",
    }


def scaling(
    out: Path,
    *,
    seeds: int = DEFAULT_SEEDS,
    iterations: int = DEFAULT_ITERATIONS,
    profile: str = "default",
    families: tuple[str, ...] = STUDIES["scaling"],
    stem: str = "scaling",
    options: SweepOptions | None = None,
) -> list[dict[str, Any]]:
    """Run the study into ``out`` as ``options`` say; returns the rows of ``out/summary.csv``, and
    draws ``out/<stem>.png`` / ``.pdf``."""
    check(seeds, iterations, profile, families)  # everything, before any file is written
    out = Path(out)
    rows: list[dict[str, Any]] = []
    for family, exp in experiments(families):
        task = make_task(exp.task)
        summary = run_experiment(
            exp,
            out / exp.task,
            exp.task,
            seeds=seeds,
            iterations=iterations,
            profile=profile,
            options=options,
        )
        last = iterations
        for entry in summary:
            key = (entry["algorithm"], entry["grouping"])
            row = {
                "family": family,
                "task": exp.task,
                "action_dim": task.action_dim,
                "method": entry["method"],
                "algorithm": key[0],
                "grouping": key[1],
                "seeds": entry["seeds"],
                "rollouts": entry["rollouts"],
                "metric": task.metric,
                "mean": entry[mean_column(task.metric, last)],
                "std": entry[std_column(task.metric, last)],
                "welch_p_vs_matching": entry[p_column(last)],
                "angle_deg": "",
                "activity_match": "",
            }
            if isinstance(task, PlantedSynergyTask):
                row |= _synergy_recovery(task, out / exp.task, key, seeds)
            rows.append(row)
    store.write_csv(out / "summary.csv", rows, list(rows[0]))
    save_figure(scaling_figure(rows), out / stem)
    return rows


def scaling_figure(rows: list[dict[str, Any]]) -> Figure:
    """One panel per family: the final metric (mean ± std over seeds) against the action dimension."""
    families = list(dict.fromkeys(r["family"] for r in rows))
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(3.0 + 5.5 * len(families), 4.5), layout="constrained")
    for i, family in enumerate(families):
        ax = fig.add_subplot(1, len(families), i + 1)
        mine = [r for r in rows if r["family"] == family]
        for j, label in enumerate(dict.fromkeys(r["method"] for r in mine)):
            points = sorted((r["action_dim"], r["mean"], r["std"]) for r in mine if r["method"] == label)
            x, y, e = (np.array(v, dtype=float) for v in zip(*points, strict=True))
            ax.errorbar(x, y, yerr=e, marker="o", capsize=3, label=label, **line_style(j))
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(
            sorted({r["action_dim"] for r in mine}), [str(d) for d in sorted({r["action_dim"] for r in mine})]
        )
        ax.set_xlabel("action dimensions D (controller has D x 11 parameters)")
        ax.set_ylabel(f"{mine[0]['metric'].replace('_', ' ')} at the end (mean ± std)")
        ax.set_title(f"{family} family, {mine[0]['rollouts']} rollouts per run")
        ax.grid(alpha=0.3)
    legend_outside(fig)
    return fig
