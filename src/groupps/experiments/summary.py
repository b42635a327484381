"""Summaries of result rows: mean and standard deviation of a metric at chosen iterations."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

CHECKPOINTS = (10, 25, 50, 100)


def metric_by_method(
    rows: Iterable[Mapping[str, Any]], metric: str, iteration: int
) -> dict[tuple[str, str], np.ndarray]:
    """The metric at ``iteration`` for every (algorithm, grouping), one value per seed, seed order."""
    found: dict[tuple[str, str], list[tuple[int, float]]] = {}
    for row in rows:
        if int(row["iteration"]) == iteration:
            key = (str(row["algorithm"]), str(row["grouping"]))
            found.setdefault(key, []).append((int(row["seed"]), float(row[metric])))
    return {key: np.array([v for _, v in sorted(values)]) for key, values in found.items()}


def summarise(
    rows: Sequence[Mapping[str, Any]], metric: str, checkpoints: Sequence[int] = CHECKPOINTS
) -> list[dict[str, Any]]:
    """One dictionary per (algorithm, grouping): ``seeds`` and ``<metric>_mean@i``, ``_std@i`` for
    every checkpoint i before the last iteration and for the last (population std, ddof=0)."""
    last = max(int(row["iteration"]) for row in rows)
    reached = [i for i in checkpoints if i < last] + [last]
    summary: dict[tuple[str, str], dict[str, Any]] = {}
    for i in reached:
        for key, values in metric_by_method(rows, metric, i).items():
            entry = summary.setdefault(key, {"algorithm": key[0], "grouping": key[1], "seeds": values.size})
            entry[f"{metric}_mean@{i}"] = float(values.mean())
            entry[f"{metric}_std@{i}"] = float(values.std())
    return list(summary.values())
