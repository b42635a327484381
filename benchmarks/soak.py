"""Long-run soundness: every method for 1000 iterations on the Fig. 4 task, and GrouPS on synergy-120.

At every iteration it checks that every state array of the optimiser is finite, and it records the
extremes of the quantities that could under- or overflow: GrouPS's and PePPEr's noise precisions tau,
ARD precisions alpha, |W| and the condition number of the search covariance W W^T + diag(1/tau);
PoWER's and eNAC's variance; the CMA family's sigma and the condition number of its covariance (for
sep- and VkD-CMA-ES, whose pycma samplers give none, the squared ratio of the largest to the smallest
standard deviation of a coordinate). It
writes ``benchmarks/results/soak.json`` (one entry per run: the first non-finite field, if any, the
extremes, the final metric, the time) as each run finishes:

    python benchmarks/soak.py [--iterations 1000] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np

from groupps.algorithms import ALGORITHMS
from groupps.algorithms.cmaes import CMAES
from groupps.algorithms.groups import GrouPS
from groupps.experiments.backends import one_blas_thread
from groupps.experiments.runner import NO_GROUPING, RunSpec

RESULTS = Path(__file__).parent / "results" / "soak.json"
RUNS = [("bimanual", name, "four" if name == "groups" else NO_GROUPING) for name in ALGORITHMS] + [
    ("synergy-120", "groups", "true")
]


def watched(opt: Any) -> dict[str, float]:
    """The quantities that could drift, of one optimiser's state."""
    if isinstance(opt, GrouPS):  # and PePPEr
        eigenvalues = np.linalg.eigvalsh(opt.exploration_covariance)
        return {
            "tau": opt.tau,
            "alpha": opt.alpha,
            "w_abs": np.abs(opt.w),
            "condition": eigenvalues.max() / eigenvalues.min(),
            "sigma": opt.sigma,
        }
    if isinstance(opt, CMAES) and opt.config.variant == "full":
        return {"sigma": opt.es.sigma, "condition": float(opt.es.sm.condition_number)}
    if isinstance(opt, CMAES):  # pycma's restricted samplers give no condition number
        stds = np.asarray(opt.es.stds)
        return {"sigma": opt.es.sigma, "axis_ratio_squared": float((stds.max() / stds.min()) ** 2)}
    return {"variance": getattr(opt, "variance", np.nan)}


def soak(job: tuple[str, str, str, int]) -> dict[str, Any]:
    task_name, algorithm, grouping, iterations = job
    spec = RunSpec(task=task_name, algorithm=algorithm, grouping=grouping, iterations=iterations)
    start = time.perf_counter()
    extremes: dict[str, list[float]] = {}
    first_non_finite = None
    with one_blas_thread():
        task, opt = spec.build()
        for iteration in range(1, iterations + 1):
            k = opt.ask()
            opt.tell(k, task.returns(k))
            state = {**opt.policy(), **watched(opt)}
            for name, value in state.items():
                array = np.asarray(value, dtype=np.float64)
                if first_non_finite is None and not np.all(np.isfinite(array)):
                    first_non_finite = {"iteration": iteration, "field": name}
                if name in ("M", "features", "group_of", "C", "stds", "D", "V") or array.size == 0:
                    continue
                low, high = float(np.nanmin(array)), float(np.nanmax(array))
                seen = extremes.setdefault(name, [low, high])
                seen[0], seen[1] = min(seen[0], low), max(seen[1], high)
            if first_non_finite is not None:
                break
    return {
        "task": task_name,
        "algorithm": algorithm,
        "grouping": grouping,
        "iterations": iteration,
        "first_non_finite": first_non_finite,
        "extremes": extremes,
        "final_metric": task.evaluate(opt.mean)[task.metric],
        "metric": task.metric,
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    RESULTS.parent.mkdir(exist_ok=True)
    report = []
    with Pool(args.workers) as pool:
        for entry in pool.imap_unordered(soak, [(*run, args.iterations) for run in RUNS]):
            report.append(entry)
            RESULTS.write_text(json.dumps(report, indent=2))
            problem = entry["first_non_finite"]
            status = "finite throughout" if problem is None else f"NON-FINITE {problem}"
            final = f"{entry['metric']} {entry['final_metric']:.4g}"
            print(
                f"{entry['task']} {entry['algorithm']}: {status}, {final}, {entry['seconds']:.0f} s",
                flush=True,
            )


if __name__ == "__main__":
    main()
