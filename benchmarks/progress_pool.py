"""Run a benchmark's jobs in worker processes, printing how many have finished, and the command line
of a sweep over seeds."""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable, Sequence
from multiprocessing import Pool
from pathlib import Path
from typing import Any


def run_jobs(
    function: Callable[[Any], Any],
    jobs: Sequence[Any],
    workers: int,
    initializer: Callable[[], None] | None = None,
) -> list[Any]:
    """``function`` applied to every job in ``workers`` processes, results in the jobs' order."""
    results = []
    with Pool(workers, initializer=initializer) as pool:
        for i, result in enumerate(pool.imap(function, jobs), 1):
            results.append(result)
            print(f"\r{i}/{len(jobs)} runs", end="", flush=True)
    print()
    return results


def sweep_parser(description: str) -> argparse.ArgumentParser:
    """A benchmark's command line with ``--seeds`` (10), ``--iterations`` (100) and ``--workers`` (2)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    return parser


def measured_rows(
    path: Path, tables_only: bool, measure: Callable[[], list[dict[str, object]]]
) -> list[dict[str, object]]:
    """A benchmark's rows: read from its CSV file ``path`` with ``--tables`` (``tables_only``), else
    measured by ``measure`` and written there, one row per line."""
    if tables_only:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    rows = measure()
    path.parent.mkdir(exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


def report(text: str, path: Path) -> None:
    """Write a benchmark's table to ``path`` and print it."""
    path.write_text(text)
    print(text)
