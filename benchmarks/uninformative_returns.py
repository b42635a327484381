"""How anisotropic the exploration ends under returns that carry no information (run on demand):

    python benchmarks/uninformative_returns.py [--seeds 10] [--iterations 40] [--workers 2] [--tables]

GrouPS and PePPEr on D = 60 joints in two groups with 5 Gaussian time features, told returns drawn
uniformly from [1, 2] whatever the controllers, as in the test of the default's levers
(``tests/algorithms/test_latent_search.py``, which asserts seeds 0 and 1 only). After the last
update it records the largest eigenvalue of the exploration ``W W^T + diag(1/tau)`` over its
median, per seed, for the default, its flat share kept (``flat_evidence="kept"``), the curvatures'
ratio counted from t = 2 (``evidence_t=2``), the ``moment`` profile and ``es`` (the memory and
mirrored sampling alone). Rows go to ``benchmarks/results/uninformative-returns.csv`` and a table
to ``uninformative-returns.md``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from progress_pool import measured_rows, report, run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.experiments.backends import one_blas_thread
from groupps.features import gaussian_time_features

RESULTS = Path(__file__).parent / "results"
ARMS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("default", "default", {}),
    ("default, flat share kept", "default", {"flat_evidence": "kept"}),
    ("default, ratio counted from t = 2", "default", {"evidence_t": 2.0}),
    ("moment", "moment", {}),
    ("es", "es", {}),
)
"""(label, profile, settings changed)."""
METHODS = ("groups", "pepper")


def anisotropy(job: tuple[str, str, str, int, int]) -> float:
    """The exploration's largest eigenvalue over its median after ``iterations`` updates."""
    method, label, profile, seed, iterations = job
    settings = next(s for name, p, s in ARMS if (name, p) == (label, profile))
    phi = gaussian_time_features(20, np.linspace(0, 21, 5), 3.0)
    grouping = [list(range(30)), list(range(30, 60))]
    opt = make_optimizer(method, phi, grouping, profile=profile, seed=seed, **settings)
    returns = np.random.default_rng(seed)
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, returns.random(k.shape[0]) + 1.0)
    values = np.linalg.eigvalsh(opt.exploration_covariance)
    return float(values[-1] / np.median(values))


def table(rows: list[dict[str, object]]) -> str:
    """The markdown table: per method and arm, the ratio per seed, its median and its largest."""
    lines = ["| method | settings | per seed | median | largest |", "|---|---|---|---|---|"]
    for method in METHODS:
        for label, _, _ in ARMS:
            values = [float(r["anisotropy"]) for r in rows if (r["method"], r["arm"]) == (method, label)]
            per_seed = ", ".join(f"{v:.1f}" for v in values)
            lines.append(f"| {method} | {label} | {per_seed} | {np.median(values):.1f} | {max(values):.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = sweep_parser(__doc__.splitlines()[0])
    parser.set_defaults(iterations=40)
    parser.add_argument("--tables", action="store_true", help="write the table from the CSV file only")
    args = parser.parse_args()

    def measure() -> list[dict[str, object]]:
        jobs = [
            (method, label, profile, seed, args.iterations)
            for method in METHODS
            for label, profile, _ in ARMS
            for seed in range(args.seeds)
        ]
        ratios = run_jobs(anisotropy, jobs, args.workers, initializer=one_blas_thread)
        return [
            {"method": m, "arm": label, "seed": seed, "anisotropy": ratio}
            for (m, label, _, seed, _), ratio in zip(jobs, ratios, strict=True)
        ]

    rows = measured_rows(RESULTS / "uninformative-returns.csv", args.tables, measure)
    report(table(rows), RESULTS / "uninformative-returns.md")


if __name__ == "__main__":
    main()
