"""Summaries of result rows: mean and standard deviation of a metric at chosen iterations, and
Welch's t-test against a reference method at the last iteration."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from groupps.experiments.stats import welch_p

CHECKPOINTS = (10, 25, 50, 100)

MethodKey = tuple[str, str]
"""(algorithm, grouping)."""


def mean_column(metric: str, iteration: int) -> str:
    """The summary's column of the metric's mean over seeds at ``iteration``."""
    return f"{metric}_mean@{iteration}"


def std_column(metric: str, iteration: int) -> str:
    """The summary's column of the metric's standard deviation over seeds at ``iteration``."""
    return f"{metric}_std@{iteration}"


def p_column(iteration: int) -> str:
    """The summary's column of Welch's p-value against the reference at ``iteration``."""
    return f"welch_p@{iteration}"


def summarised_iterations(entry: Mapping[str, Any], metric: str) -> list[int]:
    """The iterations a summary row (`summarise`, or read back from ``summary.csv``) has the
    metric's mean at, in order."""
    prefix = mean_column(metric, 0)[:-1]
    return [int(key[len(prefix) :]) for key in entry if key.startswith(prefix)]


def metric_by_method(
    rows: Iterable[Mapping[str, Any]], metric: str, iteration: int
) -> dict[MethodKey, np.ndarray]:
    """The metric at ``iteration`` for every (algorithm, grouping), one value per seed, seed order."""
    found: dict[MethodKey, list[tuple[int, float]]] = {}
    for row in rows:
        if int(row["iteration"]) == iteration:
            key = (str(row["algorithm"]), str(row["grouping"]))
            found.setdefault(key, []).append((int(row["seed"]), float(row[metric])))
    return {key: np.array([v for _, v in sorted(values)]) for key, values in found.items()}


def summarise(
    rows: Sequence[Mapping[str, Any]],
    metric: str,
    checkpoints: Sequence[int] = CHECKPOINTS,
    reference: MethodKey | None = None,
) -> list[dict[str, Any]]:
    """One dictionary per (algorithm, grouping), in order of first appearance.

    Keys: ``algorithm``, ``grouping``, ``seeds``, ``rollouts`` (used per seed by the last iteration),
    ``<metric>_mean@i`` and ``<metric>_std@i`` for every checkpoint i before the last iteration and
    for the last (population std, ddof=0), and, with a ``reference``, ``reference`` and
    ``welch_p@last``: Welch's p-value of the metric at the last iteration against the reference.
    """
    last = max(int(row["iteration"]) for row in rows)
    reached = [i for i in checkpoints if i < last] + [last]
    rollouts = {
        (str(r["algorithm"]), str(r["grouping"])): int(r["rollouts"])
        for r in rows
        if int(r["iteration"]) == last
    }
    summary: dict[MethodKey, dict[str, Any]] = {}
    for i in reached:
        for key, values in metric_by_method(rows, metric, i).items():
            entry = summary.setdefault(
                key,
                {"algorithm": key[0], "grouping": key[1], "seeds": values.size, "rollouts": rollouts[key]},
            )
            entry[mean_column(metric, i)] = float(values.mean())
            entry[std_column(metric, i)] = float(values.std())
    if reference is not None:
        finals = metric_by_method(rows, metric, last)
        if reference not in finals:
            raise ValueError(f"the reference {reference} is not among the results")
        for key, entry in summary.items():
            entry["reference"] = "-".join(reference)
            entry[p_column(last)] = "" if key == reference else welch_p(finals[key], finals[reference])
    return list(summary.values())
