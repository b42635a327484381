"""GrouPS's options side by side with a reference profile and the CMA-ES family, on three tasks (run
on demand).

Four studies, each ten seeds, 100 iterations, 30 rollouts (best 15) on the Fig. 4 task (``bimanual``,
four groups), ``bimanual-25`` (four groups) and ``synergy-30`` (the true grouping), or on the tasks
that ``--tasks`` names (``synergy-60``, ``synergy-120`` and the valley family too, written to files
named after them);
each run is built by :class:`groupps.experiments.runner.RunSpec`, so its numbers are those of
``groupps run``:

- ``factor-model``: the rotation step, K grown from 1 (``max_latent_dim``) and the log-linear ARD of
  Eq. 11 (``ard_rank``);
- ``exploration``: rank weights (``weights="rank"``), cumulative step-size adaptation
  (``step_size="csa"``), both (the ``adaptive`` profile), and both with a memory of the exploration
  (``memory=0.3``, the ``memory`` profile), the memory shrunk (``memory_shrinkage=True``, the
  ``unmirrored`` profile), and that with mirrored sampling (``mirrored=True``, the ``default``
  profile); PePPEr with its classic, ``memory``, ``unmirrored`` and ``default`` profiles (the same
  levers); CMA-ES and VkD-CMA-ES with and without mirrored sampling;
- ``latent-dim``: the ``memory``, ``unmirrored`` and ``es`` profiles with K = 1, 2, 6 (the
  profiles') and 12 factors, ``memory`` with 6 and the rotation step, which lets the ARD prune
  factors, and ``es`` with K grown from 1 while every factor is active (``max_latent_dim``);
- ``latent-dim-default``: the default profile with K = 6 (its own), 1, 2 and 12, beside mirrored
  CMA-ES and VkD-CMA-ES;
- ``flat-factors``: the default profile against itself with the flat directions read from the
  curvature fitted as factors (``flat_estimate="factors"``) at flat shares 0.1 (the default's), 0.2
  and 0.3, and at 0.3 and 0.2 with the path's gate from the first iteration
  (``flat_gate="path-from-start"``), at 0.3, 0.5 and 0.7 so gated with the share earned only by
  the evidence (``flat_evidence="earned"``), beside the mirrored CMA-ES family (``docs/valley.md``);
- ``progress``: ``es`` against itself with the priors in absolute units (as before
  ``relative_priors``), with each lever of the ``progress`` profile alone (M started at the kept
  mean, the memory around the previous M, the evolution path in the memory), the first and the last
  together (the ``progress`` profile, also with K = 2) and all three, PePPEr's default and
  ``progress``, and the CMA-ES family with and without mirrored sampling (``docs/valley.md``).

``GrouPS default`` in ``latent-dim-default``, ``flat-factors`` and ``progress`` is the default
they measured, the ``moment`` profile today (the default before the curvature fitted as factors):
the arm of ``flat-factors`` at 0.3 gated from the start with the share earned only is today's
default.

Writes one row per run to ``benchmarks/results/ablation-<study>.csv``, the summary table (mean ±
std over seeds, Welch's p against the study's first method: GrouPS's classic profile, ``es`` for
``progress``, the default for ``latent-dim-default`` and ``evidence-t``, the ``moment`` profile for
``flat-factors``) to
``ablation-<study>.md``, the final values alone, one column per task (the README's table), to
``ablation-<study>-final.md``, and on the tasks with known synergies how many seeds end with W
within 20 degrees of them to ``ablation-<study>-angles.md``; ``--tables`` writes the tables from
the CSV file without running anything:

    python benchmarks/ablation.py factor-model|exploration [--seeds 10] [--workers 2] [--methods ...]

``--first-seed A`` runs the seeds from A on, into files named ``...-seeds<A>-<B>`` (fresh seeds to
confirm a choice made on the first ten). ``--methods`` runs only the methods with those labels;
their rows replace their old rows in the CSV file and the other methods' rows are kept, so that a
new method is measured beside the old ones.

Per GrouPS run it also records the VB sweeps used per update (the convergence stop at tol 1e-6, at
most 20), K and the effective latent dimension of the final policy (factors active in some group,
see :mod:`groupps.algorithms.activity`), the final step size sigma and, on the synergy task, the
largest principal angle between span(W*) and W's dominant subspace and whether the active factors
per group match the truth; per PePPEr run K, sigma and the angle of its W; for CMA-ES, on the
synergy task, the same angle for the dominant subspace of its covariance of the actions' weights
(summed over the features).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from progress_pool import run_jobs
from scipy.stats import ttest_ind

from groupps import GrouPS
from groupps.algorithms import cmaes
from groupps.algorithms.activity import effective_latent_dim, factor_activity
from groupps.algorithms.vb import fit_group_factor_analysis
from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.experiments.runner import NO_GROUPING, RunSpec
from groupps.tasks.synergy import PlantedSynergyTask, subspace_angles_deg

RESULTS = Path(__file__).parent / "results"
TASKS = (
    ("bimanual", "four"),
    ("bimanual-25", "four"),
    ("bimanual-50", "four"),
    ("synergy-30", "true"),
    ("synergy-60", "true"),
    ("synergy-120", "true"),
    ("valley-36", "true"),
    ("valley-72", "true"),
    ("valley-144", "true"),
)
DEFAULT_TASKS = ("bimanual", "bimanual-25", "synergy-30")
"""The tasks a study runs unless ``--tasks`` names others (whose results go to files of their own)."""
Method = tuple[str, str, str, dict[str, object]]
"""(label, algorithm, profile, keyword overrides of the profile)."""
CLASSIC: Method = ("GrouPS (classic)", "groups", "classic", {})
CMAES: Method = ("CMA-ES", "cmaes", "default", {})
FACTORS: dict[str, object] = {"flat_estimate": "factors"}
STUDIES: dict[str, tuple[Method, ...]] = {
    "factor-model": (
        CLASSIC,
        ("GrouPS + rotation", "groups", "rotation", {}),
        (
            "GrouPS + rotation, K grown from 1 (at most 12)",
            "groups",
            "rotation",
            {"latent_dim": 1, "max_latent_dim": 12},
        ),
        ("GrouPS + rotation + rank-1 log-linear ARD", "groups", "rotation", {"ard_rank": 1}),
        CMAES,
    ),
    "exploration": (
        CLASSIC,
        ("GrouPS + rank weights", "groups", "classic", {"weights": "rank"}),
        ("GrouPS + step-size control (CSA)", "groups", "classic", {"step_size": "csa"}),
        ("GrouPS + rank weights + CSA", "groups", "adaptive", {}),
        ("GrouPS + rank weights + CSA + memory 0.3", "groups", "memory", {}),
        ("GrouPS + rank weights + CSA + shrunk memory 0.3", "groups", "unmirrored", {}),
        ("PePPEr (classic)", "pepper", "classic", {}),
        ("PePPEr + rank weights + CSA + memory 0.3", "pepper", "memory", {}),
        ("PePPEr + rank weights + CSA + shrunk memory 0.3", "pepper", "unmirrored", {}),
        (
            "GrouPS es: rank weights + CSA + shrunk memory 0.3 + mirrored sampling",
            "groups",
            "es",
            {},
        ),
        (
            "PePPEr es: rank weights + CSA + shrunk memory 0.3 + mirrored sampling",
            "pepper",
            "es",
            {},
        ),
        CMAES,
        ("CMA-ES + mirrored sampling", "cmaes", "mirrored", {}),
        ("VkD-CMA-ES", "vkdcma", "default", {}),
        ("VkD-CMA-ES + mirrored sampling", "vkdcma", "mirrored", {}),
    ),
    "latent-dim": (
        CLASSIC,
        *((f"GrouPS memory, K = {k}", "groups", "memory", {"latent_dim": k}) for k in (1, 2, 6, 12)),
        ("GrouPS memory, K = 6 with the rotation step", "groups", "memory", {"rotation": True}),
        *((f"GrouPS unmirrored, K = {k}", "groups", "unmirrored", {"latent_dim": k}) for k in (1, 2, 6, 12)),
        *((f"GrouPS es, K = {k}", "groups", "es", {"latent_dim": k}) for k in (1, 2, 6, 12)),
        (
            "GrouPS es, K grown from 1 (at most 12)",
            "groups",
            "es",
            {"latent_dim": 1, "max_latent_dim": 12},
        ),
        CMAES,
    ),
    "latent-dim-default": (
        ("GrouPS default, K = 6", "groups", "moment", {}),
        *((f"GrouPS default, K = {k}", "groups", "moment", {"latent_dim": k}) for k in (1, 2, 12)),
        ("CMA-ES + mirrored sampling", "cmaes", "mirrored", {}),
        ("VkD-CMA-ES + mirrored sampling", "vkdcma", "mirrored", {}),
    ),
    "flat-factors": (
        ("GrouPS default", "groups", "moment", {}),
        *(
            (
                f"GrouPS default, flat directions from factors at {share}",
                "groups",
                "moment",
                FACTORS | {"flat_share": share},
            )
            for share in (0.1, 0.2, 0.3)
        ),
        *(
            (
                f"GrouPS default, flat directions from factors at {share} gated from the start",
                "groups",
                "moment",
                FACTORS | {"flat_share": share, "flat_gate": "path-from-start"},
            )
            for share in (0.3, 0.2)
        ),
        *(
            (
                f"GrouPS default, flat directions from factors at {share} gated from the start, "
                "the share earned only",
                "groups",
                "moment",
                FACTORS | {"flat_share": share, "flat_gate": "path-from-start", "flat_evidence": "earned"},
            )
            for share in (0.3, 0.5, 0.7)
        ),
        ("CMA-ES + mirrored sampling", "cmaes", "mirrored", {}),
        ("sep-CMA-ES + mirrored sampling", "sepcma", "mirrored", {}),
        ("VkD-CMA-ES + mirrored sampling", "vkdcma", "mirrored", {}),
    ),
    "evidence-t": (
        ("GrouPS default", "groups", "default", {}),
        (
            "GrouPS default, the curvatures' ratio counted from t = 2",
            "groups",
            "default",
            {"evidence_t": 2.0},
        ),
        ("CMA-ES + mirrored sampling", "cmaes", "mirrored", {}),
        ("VkD-CMA-ES + mirrored sampling", "vkdcma", "mirrored", {}),
    ),
    "progress": (
        ("GrouPS es", "groups", "es", {}),
        ("GrouPS es, absolute priors (before)", "groups", "es", {"relative_priors": False}),
        ("GrouPS es + M started at the kept mean", "groups", "es", {"mean_start": "kept"}),
        ("GrouPS es + memory around the previous M", "groups", "es", {"memory_centre": "previous"}),
        ("GrouPS es + evolution path in the memory", "groups", "es", {"path_weight": 0.2}),
        ("GrouPS progress: M at the kept mean + path", "groups", "progress", {}),
        (
            "GrouPS progress + memory around the previous M",
            "groups",
            "progress",
            {"memory_centre": "previous"},
        ),
        ("GrouPS progress, K = 2", "groups", "progress", {"latent_dim": 2}),
        ("GrouPS progress, the path's share by curvature", "groups", "progress", {"path_share": "curvature"}),
        *(
            (f"GrouPS curvature, path rate {rate}", "groups", "curvature", {"path_rate": rate})
            for rate in (0.05, 0.03, 0.02, 0.01)
        ),
        ("GrouPS es + two-point step size (TPA)", "groups", "es", {"step_size": "tpa"}),
        ("GrouPS curvature + two-point step size (TPA)", "groups", "curvature", {"step_size": "tpa"}),
        (
            "GrouPS curvature, path rate 0.03 + two-point step size (TPA)",
            "groups",
            "curvature",
            {"path_rate": 0.03, "step_size": "tpa"},
        ),
        ("GrouPS es + the pairs' flat directions", "groups", "es", {"flat_share": 0.3}),
        (
            "GrouPS curvature, path rate 0.03 + the pairs' flat directions",
            "groups",
            "curvature",
            {"path_rate": 0.03, "flat_share": 0.3},
        ),
        *(
            (
                f"GrouPS curvature, path rate 0.03 + the pairs' flat directions at {share}",
                "groups",
                "curvature",
                {"path_rate": 0.03, "flat_share": share},
            )
            for share in (0.1, 0.2, 0.5)
        ),
        (
            "GrouPS curvature, path rate 0.03 + the pairs' flat directions at 0.1 gated by the path",
            "groups",
            "curvature",
            {"path_rate": 0.03, "flat_share": 0.1, "flat_gate": "path"},
        ),
        ("GrouPS default (the row above, by name)", "groups", "moment", {}),
        (
            "GrouPS curvature, path rate 0.03 + the pairs' flat directions + TPA",
            "groups",
            "curvature",
            {"path_rate": 0.03, "flat_share": 0.3, "step_size": "tpa"},
        ),
        ("PePPEr es", "pepper", "es", {}),
        ("PePPEr progress", "pepper", "progress", {}),
        CMAES,
        ("CMA-ES + mirrored sampling", "cmaes", "mirrored", {}),
        ("sep-CMA-ES", "sepcma", "default", {}),
        ("sep-CMA-ES + mirrored sampling", "sepcma", "mirrored", {}),
        ("VkD-CMA-ES", "vkdcma", "default", {}),
        ("VkD-CMA-ES + mirrored sampling", "vkdcma", "mirrored", {}),
    ),
}
"""Each study's methods; its first is the reference of its p-values."""


def warm_up() -> None:
    """Compile the VB kernels (with and without rotation, and the memory's fit) before any run is
    timed."""
    rng = np.random.default_rng(0)
    for rotation in (False, True):
        fit_group_factor_analysis(
            rng.standard_normal((5, 2, 3)), np.ones((2, 1)), np.ones(5), [[0, 1, 2]], latent_dim=2,
            max_sweeps=3, tol=None, rotation=rotation,
        )  # fmt: skip
    opt = GrouPS(np.ones((2, 1)), [[0, 1, 2]], latent_dim=2, population_size=4, keep=4, memory=0.5, seed=0)
    for _ in range(2):
        opt.tell(opt.ask(), np.ones(4))


def action_covariance_factor(opt: cmaes.CMAES) -> np.ndarray:
    """A factor F (D, D) of CMA-ES's covariance of the actions' weights, F F^T = sum over features j
    of C[(d, j), (e, j)]: its dominant subspace is compared with the true synergies as GrouPS's W is
    (for full CMA-ES; pycma keeps the (D p) x (D p) matrix C)."""
    d, p = opt.shape
    c = np.asarray(opt.es.sm.covariance_matrix).reshape(d, p, d, p)
    values, vectors = np.linalg.eigh(np.einsum("ipjp->ij", c))
    return vectors * np.sqrt(np.clip(values, 0.0, None))


def one_run(job: tuple[str, str, str, str, str, dict[str, object], int, int]) -> dict[str, object]:
    task_name, grouping, label, algorithm, profile, overrides, seed, iterations = job
    spec = RunSpec(
        task=task_name,
        algorithm=algorithm,
        grouping=grouping if algorithm == "groups" else NO_GROUPING,
        seed=seed,
        profile=profile,
        iterations=iterations,
    )
    with one_blas_thread():
        task, opt = spec.build(overrides)
        curve, sweeps, seconds = [], [], 0.0
        for _ in range(spec.iterations):
            controllers = opt.ask()
            returns = task.returns(controllers)
            start = time.perf_counter()
            opt.tell(controllers, returns)
            seconds += time.perf_counter() - start
            curve.append(task.evaluate(opt.mean)[task.metric])
            if algorithm == "groups":
                sweeps.append(opt.posterior.sweeps)
    row: dict[str, object] = {
        "task": task_name,
        "method": label,
        "seed": seed,
        "metric": task.metric,
        "at25": curve[24],
        "at50": curve[49],
        "final": curve[-1],
        "ms_per_tell": 1e3 * seconds / spec.iterations,
        "mean_sweeps": float(np.mean(sweeps)) if sweeps else "",
        "latent_dim": "",
        "effective_k": "",
        "sigma": "",
        "angle_deg": "",
        "activity_match": "",
    }
    if algorithm in ("groups", "pepper"):
        row["latent_dim"] = opt.latent_dim
        row["sigma"] = opt.sigma
        if isinstance(task, PlantedSynergyTask):
            row["angle_deg"] = float(subspace_angles_deg(task.synergies, opt.w).max())
    if algorithm == "groups":  # PePPEr's EM has no ARD precisions
        row["effective_k"] = effective_latent_dim(opt.alpha)
        if isinstance(task, PlantedSynergyTask):
            active = factor_activity(opt.alpha)[: task.n_groups]
            found = sorted(tuple(int(m) for m in np.flatnonzero(col)) for col in active.T if col.any())
            row["activity_match"] = int(found == sorted(task.patterns))
    elif algorithm == "cmaes" and isinstance(task, PlantedSynergyTask):
        row["angle_deg"] = float(subspace_angles_deg(task.synergies, action_covariance_factor(opt)).max())
    return row


def table(rows: list[dict[str, object]], methods: tuple[Method, ...], iterations: int = 100) -> str:
    """The markdown summary of the per-run rows, p against the study's first method."""
    reference_label = methods[0][0]
    lines = [
        f"| task | method | iter 25 | iter 50 | iter {iterations} | p vs {reference_label} "
        "| sweeps per update | final K | effective K | final sigma | angle (deg) | activity match "
        "| ms per tell |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def stat(values: list[float]) -> str:
        return f"{np.mean(values):.3g} ± {np.std(values):.2g}"

    for task_name, _ in TASKS:
        mine = [r for r in rows if r["task"] == task_name]
        if not mine:
            continue
        reference = [float(r["final"]) for r in mine if r["method"] == reference_label]
        for label, *_ in methods:
            runs = [r for r in mine if r["method"] == label]
            if not runs:
                continue
            final = [float(r["final"]) for r in runs]
            p = ttest_ind(final, reference, equal_var=False).pvalue if label != reference_label else ""
            p = p if p == "" else f"{p:.2g}"

            def optional(column: str, runs: list[dict[str, object]] = runs) -> str:
                values = [float(r[column]) for r in runs if r[column] != ""]
                return stat(values) if values else ""

            match = [int(r["activity_match"]) for r in runs if r["activity_match"] != ""]
            lines.append(
                f"| {task_name} | {label} | {stat([float(r['at25']) for r in runs])} "
                f"| {stat([float(r['at50']) for r in runs])} | {stat(final)} | {p} "
                f"| {optional('mean_sweeps')} | {optional('latent_dim')} | {optional('effective_k')} "
                f"| {optional('sigma')} "
                f"| {optional('angle_deg')} "
                f"| {f'{sum(match)} of {len(match)}' if match else ''} | {optional('ms_per_tell')} |"
            )
    return "\n".join(lines) + "\n"


def final_table(rows: list[dict[str, object]], methods: tuple[Method, ...]) -> str:
    """The final values alone: one row per method, one column per task (mean ± std over seeds,
    Welch's p against the study's first method), the best mean of each column in bold."""
    reference_label = methods[0][0]
    tasks = [t for t, _ in TASKS if any(r["task"] == t for r in rows)]
    finals = {
        (task, label): [float(r["final"]) for r in rows if r["task"] == task and r["method"] == label]  # type: ignore[arg-type]
        for task in tasks
        for label, *_ in methods
    }
    best = {t: min(np.mean(v) for (task, _), v in finals.items() if task == t and v) for t in tasks}
    lines = ["| method | " + " | ".join(tasks) + " |", "|---|" + "---|" * len(tasks)]
    for label, *_ in methods:
        cells = []
        for task in tasks:
            final, reference = finals[(task, label)], finals[(task, reference_label)]
            if not final:
                cells.append("")
                continue
            cell = f"{np.mean(final):.3g} ± {np.std(final):.2g}"
            cell = f"**{cell}**" if np.mean(final) == best[task] else cell
            if label != reference_label:
                cell += f" (p = {ttest_ind(final, reference, equal_var=False).pvalue:.2g})"
            cells.append(cell)
        if any(cells):
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


ANGLE_TARGET = 20.0
"""Degrees: W within this largest principal angle of span(W*) counts as having found the synergies
(the target of ``docs/valley.md``)."""


def angle_table(rows: list[dict[str, object]], methods: tuple[Method, ...]) -> str:
    """Per method and task with the synergies known: how many seeds end with the largest principal
    angle between span(W*) and W's dominant subspace within `ANGLE_TARGET`, and the median angle;
    empty when no run has an angle."""
    tasks = [t for t, _ in TASKS if any(r["task"] == t and r["angle_deg"] != "" for r in rows)]
    if not tasks:
        return ""
    lines = [
        f"| method | {' | '.join(tasks)} |",
        "|---|" + "---|" * len(tasks),
    ]
    for label, *_ in methods:
        cells = []
        for task in tasks:
            angles = [
                float(r["angle_deg"])
                for r in rows
                if r["task"] == task and r["method"] == label and r["angle_deg"] != ""
            ]
            within = sum(a <= ANGLE_TARGET for a in angles)
            cells.append(f"{within} of {len(angles)} (median {np.median(angles):.0f})" if angles else "")
        if any(cells):
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", choices=list(STUDIES))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument(
        "--first-seed", type=int, default=0, help="seeds from this one on (not 0: -seeds<A>-<B> files)"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=100, help="a longer budget writes -<N> files")
    parser.add_argument("--tasks", nargs="+", choices=[t for t, _ in TASKS], default=list(DEFAULT_TASKS))
    parser.add_argument("--methods", nargs="+", help="labels of the study's methods to run (default: all)")
    parser.add_argument("--tables", action="store_true", help="write the tables from the CSV file only")
    args = parser.parse_args()
    labels = [label for label, *_ in STUDIES[args.study]]
    chosen = labels if args.methods is None else args.methods
    if unknown := [m for m in chosen if m not in labels]:
        parser.error(f"unknown methods {unknown}; the study's: {labels}")
    name = f"ablation-{args.study}" + ("" if args.iterations == 100 else f"-{args.iterations}")
    if tuple(args.tasks) != DEFAULT_TASKS:
        name += "-" + "-".join(args.tasks)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if args.first_seed:
        name += f"-seeds{seeds[0]}-{seeds[-1]}"
    path = RESULTS / f"{name}.csv"
    if args.tables:
        rows = store.read_csv_numbers(path)
    else:
        jobs = [
            (task_name, grouping, label, algorithm, profile, overrides, seed, args.iterations)
            for task_name, grouping in TASKS
            if task_name in args.tasks
            for label, algorithm, profile, overrides in STUDIES[args.study]
            if label in chosen
            for seed in seeds
        ]
        rows = run_jobs(one_run, jobs, args.workers, initializer=warm_up)
        RESULTS.mkdir(exist_ok=True)
        if path.exists():  # keep the other methods' rows, in the study's order
            kept = [r for r in store.read_csv_numbers(path) if r["method"] not in chosen]
            rows = sorted(
                kept + rows,
                key=lambda r: (
                    [t for t, _ in TASKS].index(str(r["task"])),
                    labels.index(str(r["method"])),
                    r["seed"],
                ),
            )
        store.write_csv(path, rows, list(rows[0]))
    summary = table(rows, STUDIES[args.study], args.iterations)
    (RESULTS / f"{name}.md").write_text(summary)
    (RESULTS / f"{name}-final.md").write_text(final_table(rows, STUDIES[args.study]))
    if angles := angle_table(rows, STUDIES[args.study]):
        (RESULTS / f"{name}-angles.md").write_text(angles)
    print(summary)


if __name__ == "__main__":
    main()
