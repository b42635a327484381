"""One-at-a-time sweep of hyperparameters around a profile on the bimanual task (run on demand).

Each configuration is a JSON object of keyword overrides of the profile (``"grouping"`` picks the
grouping); every configuration runs 10 seeds x 100 iterations (30 rollouts, best 15) and prints the
summed distance of the mean policy at iterations 10, 25, 50, 100 and the sorted final values. Results
are appended to ``benchmarks/results/profile_sweep.jsonl`` as each configuration finishes, with the
profile; the records without one were measured before 0.3.0's default became the ``classic``
profile, around ``classic`` for GrouPS and PePPEr and ``default`` for the others.

    python benchmarks/profile_sweep.py groups '[{}, {"resize": 1.05}, {"latent_dim": 12}]' [--profile classic]
"""

from __future__ import annotations

import argparse
import json
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from groupps.algorithms import make_optimizer
from groupps.tasks import BimanualReaching

TASK = BimanualReaching()
RESULTS = Path(__file__).parent / "results" / "profile_sweep.jsonl"


def curve(args: tuple[str, str, dict, int]) -> list[float]:
    algorithm, profile, overrides, seed = args
    overrides = dict(overrides)
    grouping = TASK.groupings[overrides.pop("grouping", "four")]
    opt = make_optimizer(
        algorithm, TASK.features, grouping, profile=profile, seed=np.random.SeedSequence(seed), **overrides
    )
    distances = []
    for _ in range(100):
        k = opt.ask()
        opt.tell(k, TASK.returns(k))
        distances.append(TASK.evaluate(opt.mean)["summed_distance"])
    return distances


def main(algorithm: str, profile: str, configs: list[dict]) -> None:
    RESULTS.parent.mkdir(exist_ok=True)
    with Pool(2) as pool:
        for config in configs:
            runs = np.array(pool.map(curve, [(algorithm, profile, config, s) for s in range(10)]))
            stats = {
                f"iter{i}": [float(runs[:, i - 1].mean()), float(runs[:, i - 1].std())]
                for i in (10, 25, 50, 100)
            }
            record = {
                "algorithm": algorithm,
                "profile": profile,
                "overrides": config,
                **stats,
                "final": sorted(runs[:, -1].tolist()),
            }
            with RESULTS.open("a") as handle:
                handle.write(json.dumps(record) + "\n")
            print(json.dumps(config), " | ".join(f"{m:.1f} ± {s:.1f}" for m, s in stats.values()), flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algorithm")
    parser.add_argument("configs", type=json.loads, help="a JSON list of objects of overrides")
    parser.add_argument("--profile", default="default")
    args = parser.parse_args()
    main(args.algorithm, args.profile, args.configs)
