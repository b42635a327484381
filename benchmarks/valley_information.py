"""How fast the rollouts can tell where the valley lies: the subspace that the search's own gradient
evidence points to, beside GrouPS's W, on the valley family (run on demand):

    python benchmarks/valley_information.py [--seeds 10] [--iterations 100] [--workers 2]

GrouPS runs its ``curvature`` profile with the path at 0.03 (the setting that finds W fastest at
no cost to ``valley-72``). Every iteration, its mirrored pairs ``M +- y_j`` give an estimate of
the cost's descent direction that no quadratic term disturbs, ``-sum_j (f(M + y_j) - f(M - y_j))
y_j`` (on a quadratic cost ``f(M + y) - f(M - y) = 2 g . y``), and the mean moves by a shift. Both
are summed over the iterations. Since K\\* = W\\* C\\* lies in the valley, the gradient's columns lie
in span(W\\*), and the top two left singular vectors of either sum estimate it. The same pairs'
sums ``f(M + y_j) + f(M - y_j)`` carry no gradient but the curvature
(`groupps.algorithms.pair_curvature`): the iterations' estimates are summed, each weighed by the
inverse square of its noise (`PairCurvature`, as GrouPS's ``flat_share`` sums them, here without
feeding them back), and the eigenvectors of the two lowest eigenvalues, the flattest directions,
estimate span(W\\*) too. At iterations 10, 25, 50 and the last, the largest principal angle to
span(W\\*) of the pairs' sum, of the shifts' sum, of the curvature's sum and of W. Rows go to
``benchmarks/results/valley-information.csv``, medians per task to ``valley-information.md``, with
the iterations an estimator of fixed direction would need for 20 degrees
(`fixed_direction_iterations`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from progress_pool import run_jobs, sweep_parser

from groupps.algorithms import make_optimizer
from groupps.algorithms.pair_curvature import PairCurvature
from groupps.experiments import store
from groupps.experiments.backends import one_blas_thread
from groupps.tasks import make_task
from groupps.tasks.synergy import subspace_angles_deg
from groupps.tasks.valley import ValleyTask
from groupps.weighting import POPULATION_SIZE

RESULTS = Path(__file__).parent / "results"
TASKS = ("valley-36", "valley-72", "valley-144")
AT = (10, 25, 50)
"""The iterations reported besides the last."""
ESTIMATES = ("pairs", "shifts", "curvature", "W")


def fixed_direction_iterations(
    task: ValleyTask, angle_deg: float = 20.0, pairs: int = POPULATION_SIZE // 2
) -> float:
    """The iterations after which the average of an unbiased gradient estimate from ``pairs`` mirrored
    pairs an iteration, ``g + N`` with ``E|N|^2 = |g|^2 n / pairs`` spread evenly over the n = D p
    entries, has its top two left singular vectors within ``angle_deg`` of span(W*), if g kept its
    direction: by Wedin's bound ``sin(angle) <= |N|_2 / s_2``, with ``|N|_2 ~ |g| (sqrt(D) +
    sqrt(p)) / sqrt(pairs t)`` and ``s_2 = rho_2 |g|``, rho_2 the second singular value of K* over the
    norm of all (in the features' metric). An order of magnitude, not a bound on an adaptive search."""
    d, p = task.optimum.shape
    singular = np.linalg.svd(
        task.optimum @ np.linalg.cholesky(task.features.T @ task.features), compute_uv=False
    )
    rho = singular[1] / np.linalg.norm(singular)
    return float((np.sqrt(d) + np.sqrt(p)) ** 2 / (pairs * rho**2 * np.sin(np.radians(angle_deg)) ** 2))


def top_subspace_angle(task: ValleyTask, total: np.ndarray) -> float:
    """The largest principal angle (degrees) between span(W*) and the top two left singular vectors
    of a (D, p) sum."""
    return float(
        subspace_angles_deg(task.synergies, np.linalg.svd(total, full_matrices=False)[0][:, :2]).max()
    )


def flattest_subspace_angle(task: ValleyTask, curvature: np.ndarray) -> float:
    """The largest principal angle (degrees) between span(W*) and the eigenvectors of the two
    lowest eigenvalues of a (D, D) curvature estimate."""
    return float(subspace_angles_deg(task.synergies, np.linalg.eigh(curvature)[1][:, :2]).max())


def one_run(job: tuple[str, int, int]) -> list[dict[str, object]]:
    """One seed: the four estimates' angles at the reported iterations."""
    name, seed, iterations = job
    task = make_task(name)
    assert isinstance(task, ValleyTask)
    rows = []
    with one_blas_thread():
        opt = make_optimizer(
            "groups", task.features, task.groupings["true"], profile="curvature", seed=seed,
            exploration_scale=task.exploration_scale, population_size=POPULATION_SIZE, path_rate=0.03,
        )  # fmt: skip
        pairs_sum, shifts_sum = np.zeros(opt.shape), np.zeros(opt.shape)
        curvature = PairCurvature.empty(task.action_dim)
        metric = task.features.T @ task.features
        for iteration in range(1, iterations + 1):
            before = opt.mean
            covariance = opt.exploration_covariance  # that draws the steps, up to sigma^2
            k = opt.ask()
            returns = task.returns(k)
            half = (k.shape[0] + 1) // 2
            steps = k[: k.shape[0] - half] - before  # the drawn half; ask mirrors them into the other
            cost = -np.log(returns)
            difference = cost[: k.shape[0] - half] - cost[half:]
            pairs_sum -= np.tensordot(difference, steps, axes=1) / np.mean(np.sum(steps**2, axis=(1, 2)))
            sums = cost[: k.shape[0] - half] + cost[half:]
            curvature.observe(sums, steps, metric, covariance)
            opt.tell(k, returns)
            shifts_sum += opt.mean - before
            if iteration in AT or iteration == iterations:
                angles = {
                    "pairs": top_subspace_angle(task, pairs_sum),
                    "shifts": top_subspace_angle(task, shifts_sum),
                    "curvature": flattest_subspace_angle(task, curvature.total),
                    "W": float(subspace_angles_deg(task.synergies, opt.w).max()),
                }
                rows += [
                    {"task": name, "seed": seed, "iteration": iteration, "estimate": e, "angle_deg": a}
                    for e, a in angles.items()
                ]
    return rows


def main() -> None:
    args = sweep_parser(__doc__.splitlines()[0]).parse_args()
    jobs = [(name, seed, args.iterations) for name in TASKS for seed in range(args.seeds)]
    rows = [row for runs in run_jobs(one_run, jobs, args.workers) for row in runs]
    RESULTS.mkdir(exist_ok=True)
    store.write_csv(RESULTS / "valley-information.csv", rows, list(rows[0]))
    iterations = (*AT, args.iterations)
    labels = {
        "pairs": "the pairs' gradient, summed",
        "shifts": "the mean's shifts, summed",
        "curvature": "the pairs' curvature, summed",
        "W": "GrouPS's W",
    }
    lines = [
        "| task | estimate of span(W\\*) (median largest angle, degrees) | "
        + " | ".join(f"iter {i}" for i in iterations)
        + " | fixed direction: iterations to 20 degrees |",
        "|---|---|" + "---|" * len(iterations) + "---|",
    ]
    for name in TASKS:
        task = make_task(name)
        assert isinstance(task, ValleyTask)
        for estimate in ESTIMATES:
            cells = []
            for i in iterations:
                angles = [
                    float(r["angle_deg"])
                    for r in rows
                    if (r["task"], r["estimate"], r["iteration"]) == (name, estimate, i)
                ]
                cells.append(f"{np.median(angles):.0f}")
            needed = f"{fixed_direction_iterations(task):.0f}" if estimate == "pairs" else ""
            lines.append(f"| {name} | {labels[estimate]} | " + " | ".join(cells) + f" | {needed} |")
    table = "\n".join(lines) + "\n"
    (RESULTS / "valley-information.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
