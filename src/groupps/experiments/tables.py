"""The tables the commands print, as cells of text: built here from result rows, drawn by the
command line."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from groupps.experiments.metrics import better
from groupps.experiments.summary import mean_column, p_column, std_column, summarised_iterations


@dataclass(frozen=True)
class ResultTable:
    """A table to print: its title, its column names, and each row's cells."""

    title: str
    columns: tuple[str, ...]
    rows: list[list[str]]


def sig3(value: Any) -> str:
    """A number at 3 significant digits, trailing zeros kept (0.0160); blank for NaN or for the
    empty cell of a test a row has not (the reference's own)."""
    if value == "" or (isinstance(value, float) and math.isnan(value)):
        return ""
    return f"{float(value):#.3g}".rstrip(".")


def summary_table(summary: Sequence[Mapping[str, Any]], metric: str) -> ResultTable:
    """The metric's mean ± std over seeds at each summarised iteration, a row per method, and
    Welch's p against the reference where the summary has it
    ([`summarise`][groupps.experiments.summary.summarise])."""
    checkpoints = summarised_iterations(summary[0], metric)
    p_at = p_column(checkpoints[-1])
    names = ("method",) if "method" in summary[0] else ("algorithm", "grouping")
    reference = (f"p vs {summary[0]['reference']}",) if p_at in summary[0] else ()
    rows = [
        [
            *(str(entry[n]) for n in names),
            str(entry["seeds"]),
            *(
                f"{sig3(entry[mean_column(metric, i)])} ± {sig3(entry[std_column(metric, i)])}"
                for i in checkpoints
            ),
            *((sig3(entry[p_at]),) if reference else ()),
        ]
        for entry in summary
    ]
    columns = (*names, "seeds", *(f"iter {i}" for i in checkpoints), *reference)
    return ResultTable(f"{metric} of the mean policy (mean ± std over seeds)", columns, rows)


def scaling_table(rows: Sequence[Mapping[str, Any]], iterations: int) -> ResultTable:
    """A study over task families (``reproduce scaling``, ``valley``): the final metric per task and
    method, Welch's p against the matching grouping, and for the synergy tasks how close W came."""
    cells = [
        [
            r["task"],
            str(r["action_dim"]),
            r["method"],
            f"{sig3(r['mean'])} ± {sig3(r['std'])}",
            sig3(r["welch_p_vs_matching"]),
            "" if r["angle_deg"] == "" else f"{r['angle_deg']:.0f}",
            "" if r["activity_match"] == "" else f"{r['activity_match']:.0%}",
        ]
        for r in rows
    ]
    columns = ("task", "D", "method", "final", "p vs matching", "angle to W* (deg)", "activity = truth")
    return ResultTable(f"final metric at iteration {iterations} (mean ± std over seeds)", columns, cells)


def locomotion_table(rows: Sequence[Mapping[str, Any]]) -> ResultTable:
    """The locomotion study: the final return per environment and method, and the training episodes
    to ARS's threshold."""
    cells = [
        [
            r["environment"],
            r["method"],
            str(r["episodes"]),
            f"{r['final_return_mean']:.1f} ± {r['final_return_std']:.1f}",
            f"{r['seeds_reaching']} of {r['seeds']} ({r['threshold']:g})",
            "" if r["median_episodes_to_threshold"] == "" else f"{r['median_episodes_to_threshold']:.0f}",
            f"{r['ars_v2t_episodes_v1_env']} (v1)",
        ]
        for r in rows
    ]
    columns = ("environment", "method", "episodes", "final return", "reached", "median episodes", "ARS V2-t")
    title = "return of the mean policy at the end, and training episodes to ARS's threshold"
    return ResultTable(title, columns, cells)


COMPARISON_COLUMNS = (
    *("method", "seeds", "rollouts", "mean ± std", "median"),
    *("p", "Holm", "d", "P(better)", "curve"),
)
COMPARE_NOTE = (
    "p: Welch's t-test, two-sided; Holm: p corrected over the rows (Holm-Bonferroni); d: Cohen's d, "
    "> 0 when better than the reference; P(better): chance that a seed's value is better than a "
    "reference seed's; curve: mean of the metric over iterations 0 to the one compared"
)
"""What the comparison's columns hold, printed under its tables."""


def comparison_tables(rows: Sequence[Mapping[str, Any]], metric: str) -> list[ResultTable]:
    """The rows of [`comparison`][groupps.experiments.results.comparison] as one table per task."""
    tables = []
    for task in dict.fromkeys(r["task"] for r in rows):
        mine = [r for r in rows if r["task"] == task]
        title = (
            f"{task}: {metric} at iteration {mine[0]['iteration']}, against {mine[0]['reference']} "
            f"({better(metric)} is better)"
        )
        cells = [
            [
                r["method"],
                str(r["seeds"]) if r["seeds"] == r["runs"] else f"{r['seeds']} of {r['runs']}",
                str(r["rollouts"]),
                f"{sig3(r['mean'])} ± {sig3(r['std'])}",
                sig3(r["median"]),
                *(sig3(r[k]) for k in ("welch_p", "holm_p", "cohens_d", "superiority")),
                f"{sig3(r['curve_mean'])} ± {sig3(r['curve_std'])}",
            ]
            for r in mine
        ]
        tables.append(ResultTable(title, COMPARISON_COLUMNS, cells))
    return tables


def markdown(table: ResultTable) -> str:
    """The table in Markdown, its title above it."""
    lines = [f"| {' | '.join(table.columns)} |", "|---" * len(table.columns) + "|"]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in table.rows]
    return f"{table.title}:\n\n" + "\n".join(lines) + "\n"
