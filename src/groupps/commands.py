"""What each ``groupps`` command does: its arguments, and the calls into `groupps.experiments`
(imported by [`groupps.cli`][groupps.cli] only for the command that runs, so that ``groupps --help``
starts without NumPy)."""

from __future__ import annotations

import argparse
import ast
import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from groupps.algorithms import ALGORITHMS, uses_groups
from groupps.experiments.backends import BACKENDS, RETRIES, Backend, make_backend
from groupps.experiments.catalogue import algorithm_catalogue, task_catalogue
from groupps.experiments.factors import (
    DEFAULT_THRESHOLD,
)
from groupps.experiments.figures import BANDS, sweep_figure, write_figure
from groupps.experiments.inspection import inspect_run
from groupps.experiments.locomotion import ARS_TABLE_1, DEFAULT_ENVIRONMENTS
from groupps.experiments.profiles import profile_for
from groupps.experiments.reproduce import DEFAULT_ITERATIONS, DEFAULT_SEEDS
from groupps.experiments.results import X_AXES, comparison, read_curves, reference_lines
from groupps.experiments.run_folder import load_run
from groupps.experiments.runner import SweepOptions, check_sweep, run_sweep
from groupps.experiments.spec import NO_GROUPING, RunSpec
from groupps.experiments.studies import NAMES, study
from groupps.experiments.summary import summarise
from groupps.experiments.tables import COMPARE_NOTE, ResultTable, comparison_tables, markdown, summary_table
from groupps.tasks import TASK_FORMS, TASKS, BimanualReaching, make_task
from groupps.weighting import KEEP, POPULATION_SIZE

CURVES_FIGURE = "learning_curves.png"
"""The figure ``groupps run`` draws in its output folder, and ``groupps plot`` by default."""


def profile_help() -> str:
    """The ``--profile`` help, built from the profile names the registry declares (no optimiser module
    is imported for it)."""
    shared = ("default", "paper")
    without_paper = [name for name, entry in ALGORITHMS.items() if "paper" not in entry.profile_names]
    by_profiles: dict[tuple[str, ...], list[str]] = {}
    for name, entry in ALGORITHMS.items():
        extra = tuple(p for p in entry.profile_names if p not in shared)
        if extra:
            by_profiles.setdefault(extra, []).append(name)
    also = "; ".join(f"{_listed(names)} {_listed(list(extra))}" for extra, names in by_profiles.items())
    return (
        f"hyperparameter profile: default for every algorithm, paper for all but {_listed(without_paper)} "
        f"(also: {also}), or one per algorithm, such as groups=progress (the others default) or "
        "paper,groups=rotation; 'groupps list algorithms' shows each profile's settings"
    )


def _listed(words: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} and {words[-1]}"


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--profile",
        default="default",
        help=profile_help(),
    )
    parser.add_argument(
        "--iterations",
        type=int,
        help=f"updates per run (default: {DEFAULT_ITERATIONS}; for locomotion, each environment's budget)",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        help=f"runs with seeds 0..N-1 (default: {DEFAULT_SEEDS}; 3 for the leg-lift experiments, 5 for "
        "locomotion)",
    )
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes")
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        help="where runs execute (default: process with more than one worker, else serial)",
    )
    parser.add_argument("--address", help="the Ray cluster to join, for example auto (--backend ray)")
    parser.add_argument("--checkpoint-every", type=int, default=10, help="save each run every N iterations")
    parser.add_argument(
        "--iteration-timeout",
        type=_positive_seconds,
        metavar="SECONDS",
        help="give an iteration of a run this long (a simulator that hangs): past it the run continues "
        f"from its checkpoint, at most {RETRIES} more times, then is reported as failed and the sweep "
        "goes on; with the process and ray backends a hang outside Python ends the worker; a process's "
        "first iteration gets 300 s more, for compiling (default: none)",
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="output folder; run again to resume an interrupted sweep"
    )


def _add_inspect(inspect: argparse.ArgumentParser) -> None:
    inspect.add_argument("run", type=Path, help="a run folder, for example OUT/runs/groups-four-seed0")
    inspect.add_argument(
        "--threshold",
        type=float,
        default=DEFAULT_THRESHOLD,
        help="a factor is active in a group when its prior std E[alpha]^-1/2 is at least this fraction "
        "of the largest",
    )


def _add_animate(animate: argparse.ArgumentParser) -> None:
    animate.add_argument("run", type=Path, help="a run folder")


def _add_list(listing: argparse.ArgumentParser) -> None:
    listing.add_argument("what", choices=("tasks", "algorithms"))
    listing.add_argument("--json", action="store_true", help="print JSON to standard output, for scripts")


def _add_run(run: argparse.ArgumentParser) -> None:
    run.add_argument(
        "--task",
        default="bimanual",
        help=f"one of: {', '.join(TASKS)}; or {', '.join(TASK_FORMS)} ('groupps list tasks' describes them)",
    )
    run.add_argument(
        "--task-option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an option of the task (a keyword of its constructor), for example --task-option horizon=1000, "
        "--task-option normalise=False or --task-option \"env_options={'ctrl_cost_weight': 0.1}\" for a "
        "gymnasium task; VALUE is a Python literal or else a string; repeat for several",
    )
    run.add_argument("--algorithm", default="groups", help=f"one of: {', '.join(ALGORITHMS)}")
    run.add_argument(
        "--grouping",
        nargs="+",
        help="one or more of the task's named groupings (default: the task's own, for example four for "
        f"bimanual, five for humanoid, true for the synergy tasks, one for gymnasium; {NO_GROUPING!r} "
        "for methods without groups), or groupings written out: groups separated by ';', members by ',', "
        "each an action index or a joint name, for example '0,1,2;3,4,5'",
    )
    run.add_argument("--rollouts", type=int, default=POPULATION_SIZE, help="rollouts sampled per iteration")
    run.add_argument("--keep", type=int, default=KEEP, help="best rollouts used for each update")
    run.add_argument(
        "--reuse", type=int, default=0, help="earlier samples told again with each iteration's new rollouts"
    )
    run.add_argument(
        "--cma-option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a pycma option for cmaes, sepcma or vkdcma, for example --cma-option CMA_elitist=True; "
        "VALUE is a Python literal (a number, True, a quoted string, ...) or else taken as a string; "
        "repeat for several",
    )
    run.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a setting of the algorithm that replaces its profile's, for example --setting latent_dim=1 "
        "or --setting initial_variance=0.1 (taken as it is, without the task's exploration scale); "
        "'groupps list algorithms' shows each algorithm's settings; VALUE as for --cma-option; "
        "repeat for several",
    )
    run.add_argument(
        "--no-plot",
        action="store_true",
        help=f"do not draw the learning curves (OUT/{CURVES_FIGURE}, as groupps plot OUT draws them)",
    )
    _add_common(run)


def _add_reproduce(rep: argparse.ArgumentParser) -> None:
    rep.add_argument("name", help=f"one of: {', '.join(NAMES)}")
    rep.add_argument(
        "--environments",
        nargs="+",
        metavar="ID",
        help=f"locomotion only: the environments (default: {' '.join(DEFAULT_ENVIRONMENTS)}; "
        f"known: {', '.join(ARS_TABLE_1)})",
    )
    rep.add_argument(
        "--budget",
        type=int,
        metavar="EPISODES",
        help="locomotion only: training episodes per run in each environment, instead of --iterations "
        "(default: each environment's budget, at least ARS V2-t's episode count)",
    )
    _add_common(rep)


def _add_sweeps(parser: argparse.ArgumentParser) -> None:
    """The arguments ``plot`` and ``compare`` share: the folders and the metric."""
    parser.add_argument(
        "folders",
        nargs="+",
        type=Path,
        metavar="DIR",
        help="sweep folders (the --out of groupps run or reproduce, finished, running or interrupted); "
        "a study's folder (reproduce scaling, valley, locomotion) stands for its tasks' folders",
    )
    parser.add_argument(
        "--metric",
        help="a metric the runs recorded, for example policy_return or exploration_rms "
        "(default: each task's own, lower is better)",
    )


def _add_plot(plot: argparse.ArgumentParser) -> None:
    _add_sweeps(plot)
    plot.add_argument(
        "--out",
        type=Path,
        help=f"the figure: .png, .pdf or .svg (default: {CURVES_FIGURE} in the first folder)",
    )
    plot.add_argument("--x", choices=X_AXES, default="iterations", help="what the x axis counts")
    plot.add_argument(
        "--band",
        choices=BANDS,
        default="bootstrap",
        help="the band around the mean over seeds: its 95%% bootstrap interval, the interquartile "
        "range of the seeds, or ± their std",
    )
    plot.add_argument("--log-y", action="store_true", help="a logarithmic y axis")


def _add_compare(compare: argparse.ArgumentParser) -> None:
    _add_sweeps(compare)
    compare.add_argument(
        "--at", type=int, help="the iteration compared (default: the last one every run reached)"
    )
    compare.add_argument(
        "--reference",
        help="the method the others are tested against: its label in the table, or ALGORITHM or "
        "ALGORITHM-GROUPING (default: each task's first method)",
    )
    form = compare.add_mutually_exclusive_group()
    form.add_argument("--json", action="store_true", help="print JSON to standard output, for scripts")
    form.add_argument(
        "--markdown", action="store_true", help="print Markdown tables, for a paper, an issue or docs"
    )


@contextmanager
def _progress(console: Console, description: str, total: int) -> Iterator[Callable[[int], None]]:
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console) as bar:
        job = bar.add_task(description, total=total)
        yield lambda n: bar.advance(job, n)


def _print_table(console: Console, table: ResultTable, caption: str | None = None) -> None:
    shown = Table(title=escape(table.title), caption=caption)
    for column in table.columns:
        shown.add_column(escape(column), no_wrap=caption is not None)
    for row in table.rows:
        shown.add_row(*(escape(cell) for cell in row))
    console.print(shown)


def _backend(args: argparse.Namespace, console: Console) -> Backend:
    name = args.backend or ("process" if args.workers > 1 else "serial")
    return make_backend(name, workers=args.workers, address=args.address, notify=console.print)


def _run(args: argparse.Namespace, console: Console) -> None:
    args.seeds = DEFAULT_SEEDS if args.seeds is None else args.seeds
    args.iterations = DEFAULT_ITERATIONS if args.iterations is None else args.iterations
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    task = make_task(args.task)  # for its default grouping and its metric
    task.close()
    groupings = args.grouping or [task.default_grouping if uses_groups(args.algorithm) else NO_GROUPING]
    cma_options = _options(args.cma_option, "--cma-option")
    task_options = _options(args.task_option, "--task-option")
    settings = _options(args.setting, "--setting")
    runs = [
        RunSpec(
            task=args.task,
            algorithm=args.algorithm,
            grouping=grouping,
            seed=seed,
            iterations=args.iterations,
            rollouts=args.rollouts,
            keep=args.keep,
            profile=profile_for(args.profile, args.algorithm),
            reuse=args.reuse,
            cma_options=cma_options,
            task_options=task_options,
            settings=settings,
        )
        for grouping in groupings
        for seed in range(args.seeds)
    ]
    check_sweep(runs)
    backend = _backend(args, console)
    with _progress(console, f"{args.algorithm} on {args.task}", len(runs) * args.iterations) as advance:
        rows = run_sweep(runs, args.out, _sweep_options(args, backend, advance))
    _print_table(console, summary_table(summarise(rows, task.metric), task.metric))
    console.print(f"wrote {args.out / 'results.csv'} and {len(runs)} run folders in {args.out / 'runs'}")
    if not args.no_plot:
        figure = write_figure(sweep_figure(read_curves([args.out])), args.out / CURVES_FIGURE)
        console.print(
            f"wrote {figure}: the learning curves (groupps plot and groupps compare take the folder too)"
        )


def _plot(args: argparse.Namespace, console: Console) -> None:
    curves = read_curves(args.folders, args.metric)
    if args.log_y and any((c.values <= 0).any() for c in curves):
        raise ValueError(f"--log-y needs positive values, and {curves[0].metric} has values <= 0")
    fig = sweep_figure(curves, x=args.x, band=args.band, log_y=args.log_y, lines=reference_lines(curves))
    path = write_figure(fig, args.out or args.folders[0] / CURVES_FIGURE)
    methods = len({c.label for c in curves})
    console.print(f"wrote {path}: {methods} methods on {len({c.task for c in curves})} task(s)")


def _compare(args: argparse.Namespace, console: Console) -> None:
    if args.at is not None and args.at < 0:
        raise ValueError(f"--at must be >= 0, got {args.at}")
    curves = read_curves(args.folders, args.metric)
    rows = comparison(curves, args.at, args.reference)
    if args.json:
        print(json.dumps([{k: _json_number(v) for k, v in row.items()} for row in rows], indent=2))
        return
    tables = comparison_tables(rows, curves[0].metric)
    if args.markdown:
        print("\n".join(markdown(table) for table in tables) + "\n" + COMPARE_NOTE + ".")
        return
    out = Console(width=max(Console().width, 150))  # standard output; no column folds
    for table in tables:
        _print_table(out, table, caption=COMPARE_NOTE)


def _json_number(value: Any) -> Any:
    """A value for JSON: null for NaN, which JSON has not."""
    return None if isinstance(value, float) and math.isnan(value) else value


def _options(pairs: Sequence[str], flag: str) -> str:
    """``NAME=VALUE`` pairs of ``flag`` as a JSON object (``RunSpec.cma_options``, ``task_options``
    or ``settings``; ``""`` for none), values read as Python literals or, failing that, as JSON
    (``true``, ``false`` and ``null`` as well as ``True``, ``False`` and ``None``), else as the text;
    the names are checked when the runs are built."""
    if not pairs:
        return ""
    options: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise ValueError(f"{flag} takes NAME=VALUE, got {pair!r}")
        try:
            options[name] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            try:
                options[name] = json.loads(text)
            except ValueError:
                options[name] = text
    try:
        return json.dumps(options, sort_keys=True)
    except TypeError as error:
        kinds = "numbers, strings, booleans, lists or dicts"
        raise ValueError(f"{flag} values must be {kinds}: {error}") from None


def _sweep_options(
    args: argparse.Namespace, backend: Backend, advance: Callable[[int], None]
) -> SweepOptions:
    """How the command line's sweeps run."""
    return SweepOptions(
        backend=backend,
        checkpoint_every=args.checkpoint_every,
        progress=advance,
        iteration_timeout=args.iteration_timeout,
    )


def _reproduce(args: argparse.Namespace, console: Console) -> None:
    chosen = study(args.name, args.environments, args.budget)
    seeds = chosen.seeds if args.seeds is None else args.seeds
    iterations = chosen.iterations if args.iterations is None else args.iterations
    runs = chosen.runs(seeds, iterations, args.profile)  # before the progress bar: bad input shows alone
    backend = _backend(args, console)
    with _progress(console, f"{args.name} ({args.profile})", sum(r.iterations for r in runs)) as advance:
        rows = chosen.run(args.out, seeds, iterations, args.profile, _sweep_options(args, backend, advance))
    _print_table(console, chosen.table(rows, iterations))
    console.print(f"wrote {chosen.writes} in {args.out}")


def _inspect(args: argparse.Namespace, console: Console) -> None:
    found = inspect_run(args.run, args.threshold)
    for part in found.report:
        if isinstance(part, ResultTable):
            _print_table(console, part)
        else:
            console.print(part)
    console.print("wrote " + ", ".join(str(p) for p in found.written))


def _animate(args: argparse.Namespace, console: Console) -> None:
    spec, policy = load_run(args.run)
    task = make_task(spec.task)
    if not isinstance(task, BimanualReaching):
        raise ValueError(f"animate draws the bimanual task only, not {spec.task!r}")
    from groupps.experiments.animation import animate_run  # matplotlib's animation, for this command only

    written = animate_run(task, policy["M"], args.run)
    console.print("wrote " + ", ".join(str(p) for p in written))


def _list(args: argparse.Namespace, console: Console) -> None:
    out = Console(width=max(Console().width, 120))  # standard output; tables too narrow fold
    catalogue: Any = task_catalogue() if args.what == "tasks" else algorithm_catalogue()
    if args.json:
        print(json.dumps(catalogue, indent=2))
        return
    if args.what == "tasks":
        table = Table(title="tasks (groupps run --task NAME [--grouping NAME]); * marks the default grouping")
        for column in ("task", "D", "p", "T", "metric", "grouping", "groups (joints)"):
            table.add_column(column, no_wrap=column != "groups (joints)")
        for entry in catalogue["tasks"]:
            if not entry["available"]:
                table.add_row(entry["name"], "", "", "", "", "", f"unavailable here: {entry['reason']}")
                continue
            sizes = [str(entry[key]) for key in ("action_dim", "features", "steps")]
            for i, (label, groups) in enumerate(entry["groupings"].items()):
                first = [entry["name"], *sizes, entry["metric"]] if i == 0 else [""] * 5
                mark = "*" if label == entry["default_grouping"] else ""
                table.add_row(*first, label + mark, " | ".join(" ".join(group) for group in groups))
            table.add_section()
        out.print(table)
        out.print("\n".join(f"{form}: {text}" for form, text in catalogue["forms"].items()))
        return
    table = Table(title="algorithms (groupps run --algorithm NAME --profile PROFILE)")
    for column in ("algorithm", "groups", "profile", "settings"):
        table.add_column(column, no_wrap=column != "settings")
    for entry in catalogue:
        for profile, settings in entry["profiles"].items():
            text = ", ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in settings.items()
            )
            table.add_row(entry["name"], "yes" if entry["uses_groups"] else "no", profile, text)
    out.print(table)


def _positive_seconds(text: str) -> float:
    """A command-line number of seconds, finite and > 0."""
    try:
        seconds = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not math.isfinite(seconds) or seconds <= 0:
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text!r}")
    return seconds


ARGUMENTS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "run": _add_run,
    "reproduce": _add_reproduce,
    "plot": _add_plot,
    "compare": _add_compare,
    "inspect": _add_inspect,
    "animate": _add_animate,
    "list": _add_list,
}
"""Each command's arguments, added to its parser."""
COMMANDS: dict[str, Callable[[argparse.Namespace, Console], None]] = {
    "run": _run,
    "reproduce": _reproduce,
    "plot": _plot,
    "compare": _compare,
    "inspect": _inspect,
    "animate": _animate,
    "list": _list,
}
"""Each command's work, given its parsed arguments and the console for messages."""
