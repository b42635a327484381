"""What ``groupps inspect`` finds in a finished run: the figure of W, the factors active per group
and the coupling between groups, written beside the run and returned as tables."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from groupps.experiments import store
from groupps.experiments.factors import (
    activity_table,
    effective_latent_dim,
    group_coupling,
    group_members,
    shared_fraction,
)
from groupps.experiments.figures import save_figure, synergy_figure
from groupps.experiments.run_folder import load_run
from groupps.experiments.tables import ResultTable


@dataclass(frozen=True)
class Inspection:
    """What an inspection wrote, and what it has to say, in order: tables and lines of text."""

    written: list[Path]
    report: list[ResultTable | str] = field(default_factory=list)


def inspect_run(folder: Path, threshold: float) -> Inspection:
    """Draw W of the finished run in ``folder`` (``synergies.png`` / ``.pdf``) and, for a method with
    ARD precisions, write ``factor_activity.csv`` and ``coupling.csv`` (a factor is active in a group
    when its prior std is at least ``threshold`` times the largest)."""
    folder = Path(folder)
    spec, policy = load_run(folder)
    names = [str(n) for n in policy["joint_names"]]
    fig = synergy_figure(policy["W"], policy["group_of"], names, title=f"W of {spec.name}")
    found = Inspection(save_figure(fig, folder / "synergies"))
    if "alpha" not in policy:
        found.report.append(f"{spec.algorithm} has no ARD precisions (alpha): only the figure of W is drawn")
        return found
    w, group_of, alpha = policy["W"], policy["group_of"], policy["alpha"]
    rows = activity_table(alpha, group_of, names, threshold)
    store.write_csv(folder / "factor_activity.csv", rows, list(rows[0]))
    cells = [[f"{v:.3g}" if isinstance(v, float) else str(v) for v in row.values()] for row in rows]
    found.report.append(
        ResultTable(f"factor activity of {spec.name} (threshold {threshold})", tuple(rows[0]), cells)
    )
    members = group_members(group_of, names)
    dim = effective_latent_dim(alpha, threshold)
    found.report.extend(
        [
            "groups: " + "; ".join(f"{g} = {joints}" for g, joints in members.items()),
            f"effective latent dimension: {dim} of {w.shape[1]}",
        ]
    )
    coupling = group_coupling(w, group_of, alpha, threshold)
    shared = shared_fraction(w, group_of, alpha, threshold)
    coupling_rows = [
        {"group": label, "any other group": shared[m], **dict(zip(members, coupling[m], strict=True))}
        for m, label in enumerate(members)
    ]
    store.write_csv(folder / "coupling.csv", coupling_rows, list(coupling_rows[0]))
    cells = [[f"{v:.2f}" if isinstance(v, float) else str(v) for v in row.values()] for row in coupling_rows]
    title = "coupling: share of each group's latent variance from factors active in"
    found.report.append(ResultTable(title, tuple(coupling_rows[0]), cells))
    found.written.extend([folder / "factor_activity.csv", folder / "coupling.csv"])
    return found
