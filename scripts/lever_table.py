"""One lever against the same search without it, task by task, from the ablations' CSV files, beside
the best peer measured on the same task and budget (so that no result is typed by hand):

    python scripts/lever_table.py --without LABEL --with LABEL --peers LABEL [LABEL ...] \\
        --csv benchmarks/results/ablation-A.csv benchmarks/results/ablation-B.csv:300 > NAME.md

Each CSV file is given with its runs' iterations after a colon (100 without). Per task and budget
where both labels ran: the final mean ± std of each over seeds,
Welch's p between them, and the lowest final mean among the peers' rows of any of the files at that
task and budget.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import ttest_ind

from groupps.experiments.store import read_csv


def csv_and_budget(argument: str) -> tuple[Path, int]:
    """``FILE`` or ``FILE:ITERATIONS`` (100 without)."""
    name, _, iterations = argument.partition(":")
    return Path(name), int(iterations) if iterations else 100


def finals(rows: list[dict[str, str]], label: str) -> list[float]:
    return [float(r["final"]) for r in rows if r["method"] == label]


def stat(values: list[float]) -> str:
    return f"{np.mean(values):.3g} ± {np.std(values):.2g}"


def lever_table(files: list[tuple[Path, int]], without: str, with_: str, peers: list[str]) -> str:
    """The table (module docstring) over the rows of ``files``, each with its runs' iterations."""
    rows: dict[tuple[str, int], list[dict[str, str]]] = {}
    for path, iterations in files:
        for row in read_csv(path):
            rows.setdefault((row["task"], iterations), []).append(row)
    lines = [
        f"| task | iterations | {without} | {with_} | p | best peer |",
        "|---|---|---|---|---|---|",
    ]
    for (task, iterations), mine in rows.items():
        base, lever = finals(mine, without), finals(mine, with_)
        if not base or not lever:
            continue
        p = ttest_ind(lever, base, equal_var=False).pvalue
        measured = {label: finals(mine, label) for label in peers if finals(mine, label)}
        best = min(measured, key=lambda label: np.mean(measured[label]), default=None)
        peer = "" if best is None else f"{np.mean(measured[best]):.3g} ({best})"
        lines.append(f"| `{task}` | {iterations} | {stat(base)} | {stat(lever)} | {p:.2g} | {peer} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--without", required=True, help="the search without the lever (a method label)")
    parser.add_argument("--with", dest="with_", required=True, help="the search with it")
    parser.add_argument("--peers", nargs="+", required=True, help="the peers' method labels")
    parser.add_argument(
        "--csv",
        nargs="+",
        type=csv_and_budget,
        required=True,
        help="the ablations' CSV files, FILE[:ITERATIONS]",
    )
    args = parser.parse_args()
    print(lever_table(args.csv, args.without, args.with_, args.peers), end="")


if __name__ == "__main__":
    main()
