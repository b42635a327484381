"""How strongly GrouPS's factors couple the groups, over the finished runs of sweep folders.

For every sweep folder given (written by ``groupps run`` or ``groupps reproduce``), for every GrouPS
run in it, the coupling of :func:`groupps.experiments.factors.group_coupling` of its final policy;
writes per group the mean over seeds of the share of its latent variance from factors active in any
other group, and in each group (its own: the share from factors active in it at all), to
``benchmarks/results/group_coupling.csv`` and ``.md``::

    groupps run --task bimanual --algorithm groups --grouping arms --profile rotation --out runs/arms
    python benchmarks/group_coupling.py runs/arms [more sweep folders ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from groupps.experiments import store
from groupps.experiments.factors import group_coupling, shared_fraction
from groupps.experiments.runner import load_run

RESULTS = Path(__file__).parent / "results"
GROUP_NAMES = {
    ("bimanual", "arms"): ("left arm", "right arm"),
    ("humanoid", "five"): ("torso", "left arm", "right arm", "left leg", "right leg"),
}
"""Readable names of the groups of the groupings this study reports."""


def groups_policies(sweep: Path) -> dict[tuple[str, str, str], list[dict[str, np.ndarray]]]:
    """The final policies of a sweep folder's finished GrouPS runs, by (task, profile, grouping), in
    the order of their folder names."""
    found: dict[tuple[str, str, str], list[dict[str, np.ndarray]]] = {}
    for folder in sorted((sweep / "runs").glob("groups-*")):
        spec, policy = load_run(folder)
        found.setdefault((spec.task, spec.profile, spec.grouping), []).append(policy)
    return found


def coupling_rows(sweep: Path) -> list[dict[str, object]]:
    """One row per (profile, grouping, group) of the sweep's GrouPS runs: means over seeds."""
    rows = []
    for (task, profile, grouping), policies in groups_policies(sweep).items():
        runs = [
            (shared_fraction(*arrays), group_coupling(*arrays))
            for arrays in ((p["W"], p["group_of"], p["alpha"]) for p in policies)
        ]
        shared = np.mean([s for s, _ in runs], axis=0)
        coupling = np.mean([c for _, c in runs], axis=0)
        names = GROUP_NAMES.get((task, grouping), tuple(f"g{m + 1}" for m in range(len(shared))))
        for m, name in enumerate(names):
            rows.append(
                {
                    "task": task,
                    "profile": profile,
                    "grouping": grouping,
                    "seeds": len(runs),
                    "group": name,
                    "any other group": float(shared[m]),
                    **{f"with {other}": float(coupling[m, n]) for n, other in enumerate(names)},
                }
            )
    return rows


def table(rows: list[dict[str, object]]) -> str:
    """Markdown, one block of rows per task and grouping (their columns differ)."""
    blocks = []
    for key in dict.fromkeys((r["task"], r["grouping"]) for r in rows):
        mine = [r for r in rows if (r["task"], r["grouping"]) == key]
        columns = list(mine[0])
        lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        for r in mine:
            lines.append(
                "| " + " | ".join(f"{v:.2f}" if isinstance(v, float) else str(v) for v in r.values()) + " |"
            )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", type=Path, nargs="+", help="sweep folders (OUT of groupps run)")
    args = parser.parse_args()
    rows = [row for sweep in args.sweeps for row in coupling_rows(sweep)]
    if not rows:
        raise SystemExit("no finished GrouPS runs in the folders given")
    RESULTS.mkdir(exist_ok=True)
    fields = list(dict.fromkeys(name for row in rows for name in row))
    store.write_csv(RESULTS / "group_coupling.csv", rows, fields)
    (RESULTS / "group_coupling.md").write_text(table(rows))
    print(table(rows))


if __name__ == "__main__":
    main()
