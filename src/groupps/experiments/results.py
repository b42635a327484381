"""Any sweep folder's results as learning curves, and a comparison table of them.

A sweep folder holds ``runs/<run>/`` folders (`groupps.experiments.runner`): ``groupps run``
and every ``reproduce`` experiment write one; a study (``reproduce scaling``, ``valley``,
``locomotion``) writes one per task, in folders of its own. The curves are read from the run folders,
not from ``results.csv``, so that a sweep still running or interrupted is read too: a finished run
from its ``metrics.csv``, one under way from its checkpoint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.experiments import stats, store
from groupps.experiments.locomotion import threshold_line
from groupps.experiments.metrics import better
from groupps.experiments.run_folder import RunFolder
from groupps.experiments.spec import BASE_COLUMNS, NO_GROUPING
from groupps.names import unknown_name

X_AXES = ("iterations", "rollouts")
"""What a learning curve's x axis can count: updates, or the training rollouts (episodes) told."""


@dataclass(frozen=True)
class Curves:
    """One method's learning curves on one task, over every seed with rows, up to the last iteration
    all of those seeds reached.

    Attributes
    ----------
    task, algorithm, grouping, profile
        what ran
    label
        the method's name in figures and tables, unique among the curves read together
    metric
        the metric of ``values``
    iterations
        (n,) 0, 1, ..., n - 1
    rollouts
        (n,) training rollouts told per seed by each iteration
    values
        (n, seeds) the metric of the mean policy after each iteration, a column per seed
    seeds
        the seeds of the columns
    runs
        the method's runs in the folder, started or not
    """

    task: str
    algorithm: str
    grouping: str
    profile: str
    label: str
    metric: str
    iterations: NDArray[np.int64]
    rollouts: NDArray[np.int64]
    values: NDArray[np.float64]
    seeds: tuple[int, ...]
    runs: int

    @property
    def last(self) -> int:
        """The last iteration every seed reached."""
        return int(self.iterations[-1])

    def x(self, axis: str) -> NDArray[np.int64]:
        """The x values of ``axis`` (one of `X_AXES`), shape (n,)."""
        return self.iterations if axis == "iterations" else self.rollouts


def sweep_folders(folder: Path) -> list[Path]:
    """``folder`` if it is a sweep folder, else its sub-folders that are (a study's), sorted;
    ``ValueError`` if there is none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder")
    if (folder / "runs").is_dir():
        return [folder]
    found = sorted(sub for sub in folder.iterdir() if (sub / "runs").is_dir())
    if not found:
        raise ValueError(
            f"{folder} is not a sweep folder: neither it nor a folder in it has a runs/ folder "
            "(groupps run --out and groupps reproduce --out write one)"
        )
    return found


def read_curves(folders: Sequence[Path], metric: str | None = None) -> list[Curves]:
    """The curves of every method in the sweep folders (each as `sweep_folders` finds them):
    per folder, the methods of its ``results.csv`` in its order (the order the sweep listed them),
    then any others by name; ``metric`` None is each task's headline metric. A method found in more
    than one folder is labelled with its folder's name too. ``ValueError`` if a folder is not a
    sweep, if no run has rows yet, or if the metric was not recorded."""
    found = [
        (sweep, key, by_seed)
        for given in folders
        for sweep in sweep_folders(given)
        for key, by_seed in _methods(sweep).items()
    ]
    started = [(sweep, key, by_seed) for sweep, key, by_seed in found if any(by_seed.values())]
    if not started:
        raise ValueError(f"no run in {', '.join(map(str, folders))} has results yet")
    keys = [key for _, key, _ in started]
    return [_curves(sweep, key, by_seed, metric, keys.count(key) > 1) for sweep, key, by_seed in started]


Method = tuple[str, str, str, str]
"""(task, algorithm, grouping, profile): what tells the methods of sweeps apart."""
METHOD_FIELDS = ("task", "algorithm", "grouping", "profile")


def _methods(sweep: Path) -> dict[Method, dict[int, list[dict[str, Any]] | None]]:
    """The runs of a sweep folder by method and seed: their rows, None for a run not started."""
    methods: dict[Method, dict[int, list[dict[str, Any]] | None]] = {}
    for path in sorted((sweep / "runs").iterdir()):
        folder = RunFolder(path)
        spec = folder.spec() if path.is_dir() else None
        if spec is None:
            continue
        key: Method = (spec.task, spec.algorithm, spec.grouping, spec.profile)  # METHOD_FIELDS
        methods.setdefault(key, {})[spec.seed] = folder.saved_rows()
    listed = store.read_csv(sweep / "results.csv") if (sweep / "results.csv").is_file() else []
    order = list(dict.fromkeys(tuple(row[name] for name in METHOD_FIELDS) for row in listed))
    return dict(sorted(methods.items(), key=lambda item: (_index(order, item[0]), item[0])))


def _index(order: list[tuple[str, ...]], key: Method) -> int:
    return order.index(key) if key in order else len(order)


def _curves(
    sweep: Path,
    key: Method,
    runs: dict[int, list[dict[str, Any]] | None],
    metric: str | None,
    ambiguous: bool,
) -> Curves:
    by_seed = {seed: rows for seed, rows in sorted(runs.items()) if rows}
    task, algorithm, grouping, profile = key
    first = next(iter(by_seed.values()))
    names = list(first[0])
    metric = metric or headline_metric(names)
    if metric not in names:
        recorded = [n for n in names if n not in BASE_COLUMNS]
        raise unknown_name("metric", metric, recorded, f" in {sweep}")
    n = min(len(rows) for rows in by_seed.values())
    label = algorithm + ("" if grouping == NO_GROUPING else f" ({grouping})")
    label += "" if profile == "default" else f", {profile}"
    return Curves(
        task=task,
        algorithm=algorithm,
        grouping=grouping,
        profile=profile,
        label=f"{sweep.name}: {label}" if ambiguous else label,
        metric=metric,
        iterations=np.arange(n),
        rollouts=np.array([int(row["rollouts"]) for row in first[:n]]),
        values=np.array([[_number(rows[i][metric]) for rows in by_seed.values()] for i in range(n)]),
        seeds=tuple(by_seed),
        runs=len(runs),
    )


def headline_metric(columns: Sequence[str]) -> str:
    """The task's metric among a run's result columns: the first after the base columns (see
    [`columns`][groupps.experiments.spec.columns])."""
    return next(name for name in columns if name not in BASE_COLUMNS)


def _number(cell: Any) -> float:
    """A result cell as a float: NaN for the empty cell of a metric that iteration 0 has not."""
    return math.nan if cell == "" else float(cell)


def comparison(
    curves: Sequence[Curves], at: int | None = None, reference: str | None = None
) -> list[dict[str, Any]]:
    """One row per curve, grouped by task: the metric at iteration ``at`` (None: the last one every
    curve of the task reached) against the task's reference curve (the one labelled ``reference``,
    or the task's first).

    Keys: ``task``, ``method``, ``reference``, ``seeds``, ``runs``, ``iteration``, ``rollouts``,
    ``mean``, ``std`` (ddof 0, as the summaries), ``median``, ``welch_p``, ``holm_p`` (Holm's
    correction over the task's rows), ``cohens_d`` and ``superiority`` (see
    [`stats`][groupps.experiments.stats]; positive d and superiority above 0.5 favour the method, lower
    being better but for the metrics of `HIGHER_IS_BETTER`),
    ``curve_mean`` and ``curve_std``: over seeds, the mean of the metric over the curve up to ``at``
    (its area divided by its span in iterations). The reference's own tests are NaN.
    """
    rows: list[dict[str, Any]] = []
    for task in dict.fromkeys(c.task for c in curves):
        mine = [c for c in curves if c.task == task]
        upto = min(c.last for c in mine) if at is None else at
        short = [c for c in mine if c.last < upto]
        if short:
            reached = ", ".join(f"{c.label} {c.last}" for c in short)
            raise ValueError(f"--at {upto}: on {task} not every seed reached it ({reached})")
        ref = _reference(mine, reference, task)
        finals = {c.label: c.values[upto] for c in mine}
        sign = -1.0 if better(ref.metric) == "higher" else 1.0  # the effect sizes count lower as better
        task_rows = []
        for c in mine:
            values, base = finals[c.label], finals[ref.label]
            tests = c is not ref
            auc = stats.mean_over_curve(c.iterations[: upto + 1], c.values[: upto + 1])
            task_rows.append(
                {
                    "task": task,
                    "method": c.label,
                    "reference": ref.label,
                    "seeds": values.size,
                    "runs": c.runs,
                    "iteration": upto,
                    "rollouts": int(c.rollouts[upto]),
                    "mean": float(values.mean()),
                    "std": float(values.std()),
                    "median": float(np.median(values)),
                    "welch_p": stats.welch_p(values, base) if tests else math.nan,
                    "cohens_d": stats.cohens_d(sign * values, sign * base) if tests else math.nan,
                    "superiority": stats.superiority(sign * values, sign * base) if tests else math.nan,
                    "curve_mean": float(np.mean(auc)),
                    "curve_std": float(np.std(auc)),
                }
            )
        for row, p in zip(task_rows, stats.holm([r["welch_p"] for r in task_rows]), strict=True):
            row["holm_p"] = p
        rows.extend(task_rows)
    return rows


def _reference(curves: Sequence[Curves], name: str | None, task: str) -> Curves:
    if name is None:
        return curves[0]
    for c in curves:
        if name in (c.label, f"{c.algorithm}-{c.grouping}", c.algorithm):
            return c
    raise unknown_name("reference", name, [c.label for c in curves], f" on {task}")


def reference_lines(curves: Sequence[Curves]) -> dict[str, list[tuple[str, float]]]:
    """The horizontal lines a figure of ``curves`` draws per task: the start, where every curve of
    the task starts from the same value (mean over seeds at iteration 0), and ARS's reward threshold
    for the locomotion environments (`threshold_line`)."""
    lines: dict[str, list[tuple[str, float]]] = {}
    for task in dict.fromkeys(c.task for c in curves):
        mine = [c for c in curves if c.task == task]
        starts = np.array([c.values[0].mean() for c in mine])
        found = lines.setdefault(task, [])
        if np.isfinite(starts).all() and np.allclose(starts, starts[0], rtol=1e-9, atol=0):
            found.append(("start", float(starts[0])))
        threshold = threshold_line(task, mine[0].metric)
        if threshold is not None:
            found.append(("ARS threshold", threshold))
    return lines
