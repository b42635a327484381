"""The ``groupps`` command: a thin layer that parses, calls :mod:`groupps.experiments`, prints."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from groupps.algorithms import ALGORITHMS
from groupps.experiments.runner import RunSpec, check_sweep, run_sweep
from groupps.experiments.summary import summarise
from groupps.tasks import TASKS, make_task


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="groupps", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run an algorithm on a task over several seeds")
    run.add_argument("--task", default="bimanual", help=f"one of: {', '.join(TASKS)}")
    run.add_argument("--algorithm", default="groups", help=f"one of: {', '.join(ALGORITHMS)}")
    run.add_argument(
        "--grouping", nargs="+", default=["four"], help="one or more of the task's named groupings"
    )
    run.add_argument("--profile", default="default", help="hyperparameter profile: default or paper")
    run.add_argument("--iterations", type=int, default=100)
    run.add_argument("--rollouts", type=int, default=30, help="rollouts sampled per iteration")
    run.add_argument("--keep", type=int, default=15, help="best rollouts used for each update")
    run.add_argument("--seeds", type=int, default=10, help="runs with seeds 0..N-1")
    run.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes")
    run.add_argument("--out", type=Path, required=True, help="output folder")
    return parser


def _print_summary(console: Console, rows: list[dict], metric: str) -> None:
    summary = summarise(rows, metric)
    checkpoints = [k.split("@")[1] for k in summary[0] if k.startswith(f"{metric}_mean@")]
    table = Table(title=f"{metric} of the mean policy (mean ± std over seeds)")
    for name in ("algorithm", "grouping", "seeds", *(f"iter {i}" for i in checkpoints)):
        table.add_column(name)
    for entry in summary:
        cells = [f"{entry[f'{metric}_mean@{i}']:.1f} ± {entry[f'{metric}_std@{i}']:.1f}" for i in checkpoints]
        table.add_row(entry["algorithm"], entry["grouping"], str(entry["seeds"]), *cells)
    console.print(table)


def _run(args: argparse.Namespace, console: Console) -> None:
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    specs = [
        RunSpec(
            task=args.task,
            algorithm=args.algorithm,
            grouping=grouping,
            seed=seed,
            iterations=args.iterations,
            rollouts=args.rollouts,
            keep=args.keep,
            profile=args.profile,
        )
        for grouping in args.grouping
        for seed in range(args.seeds)
    ]
    check_sweep(specs, args.workers)
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=False) as bar:
        job = bar.add_task(f"{args.algorithm} on {args.task}", total=len(specs) * args.iterations)
        rows = run_sweep(specs, args.out, workers=args.workers, progress=lambda n: bar.advance(job, n))
    _print_summary(console, rows, make_task(args.task).metric)
    console.print(f"wrote {args.out / 'results.csv'} and {len(specs)} run folders in {args.out / 'runs'}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``groupps`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    console = Console(stderr=True)
    if not console.is_terminal:
        console.width = 120  # rich's default of 80 would fold the summary table in logs
    try:
        if args.command == "run":
            _run(args, console)
    except ValueError as error:
        console.print(f"[bold red]groupps: error:[/] {error}")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
