"""ARS's own code on a gymnasium environment, to tell the environment from this library's ARS (run
on demand):

    git clone https://github.com/modestyachts/ARS /tmp/ARS
    python benchmarks/ars_original.py --ars-code /tmp/ARS/code [--environment Swimmer-v5]
                                      [--first-seed 0] [--seeds 10] [--episodes 2136] [--eval-rollouts 10]
                                      [--frozen-mean]

Mania, Guy & Recht's ``code/ars.py`` (the repository's last commit, 4c8e24e) is imported and run
as it is: its learner, workers, observation filter, shared noise table and SGD step, with the
paper's V2-t hyperparameters for the body (:data:`groupps.experiments.locomotion.ARS_HYPERPARAMETERS`)
and its ``MeanStdFilter`` (V2). Three things written for gym 0.9, Python 3.5 and a Ray cluster are
stood in for, and nothing else is changed but two lines NumPy no longer accepts:

- ``gym``: a shim over ``gymnasium.make`` with the old API (``seed``, ``reset`` returning the
  observation, ``step`` returning four values with ``done = terminated or truncated``,
  ``spec.timestep_limit``);
- ``ray``: the workers are called in this process (``remote`` calls the method, ``get`` and ``put``
  pass values through). The learner's arithmetic, seeds and noise streams are those of a
  one-worker cluster;
- ``parser``, a module Python 3.10 removed, which ``ars.py`` imports and never uses.

Two lines meet NumPy calls that NumPy has since refused, and do what they did then:
``LinearPolicy.get_weights_plus_stats`` builds a ragged array (now an object array; only the saved
policy file uses it), and ``RunningStat.copy`` builds a ``RunningStat()`` of shape ``None`` before
it overwrites its arrays (now of shape ``()``, as ``np.zeros(None)`` once gave).

``--frozen-mean`` runs one change to ``ars.py``, to measure what it does: ``MeanStdFilter.stats_increment``
sets the filter's mean to the running statistic's own array (``self.mean = self.rs.mean``), which
every observation pushed later updates in place, so ``ars.py`` normalises each step of a batch by
the mean of every state seen up to that step, the two rollouts of a direction by different means,
while its standard deviation stays as it was at the last update. The paper's Algorithm 1, and this
library's V2, freeze both between updates; with the flag ``stats_increment`` takes a copy of the
mean, as it does of the standard deviation (results to ``ars-original-frozen-mean.csv``).

``ars.py`` evaluates the mean policy every 10 updates on 100 rollouts; ``--eval-rollouts`` lowers
that count (the evaluations are not training episodes and do not touch the filter). Per seed and
evaluation it appends the training episodes so far and the average return to ``--out``
(``benchmarks/results/ars-original.csv``): a run that is stopped loses only the seed under way,
and seeds already in the file are skipped. Then it writes to the same path with ``.md`` (and
prints) a table of the seeds whose evaluation reached the paper's threshold within 2 and 5 times
ARS V2-t's average episode count of Table 1 (as ``ars_reproduction.py`` counts them, at the
coarser step of ``ars.py``'s evaluations: every 10 updates) and the median episodes to it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import sys
import tempfile
import types
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from groupps.experiments import store
from groupps.experiments.locomotion import ARS_HYPERPARAMETERS, ARS_TABLE_1

RESULTS = Path(__file__).parent / "results"
FIELDS = ("environment", "seed", "iteration", "episodes", "average_return")


class OldGymEnv:
    """A gymnasium environment behind the gym 0.9 API that ``ars.py`` calls (``options``: keyword
    arguments of ``gymnasium.make``)."""

    def __init__(self, env_id: str, **options: Any) -> None:
        self._env = gymnasium.make(env_id, **options)
        self.action_space = self._env.action_space
        self.observation_space = self._env.observation_space
        self.spec = types.SimpleNamespace(timestep_limit=self._env.spec.max_episode_steps)
        self._seed: int | None = None

    def seed(self, seed: int) -> None:
        self._seed = int(seed)

    def reset(self) -> np.ndarray:
        observation, _ = self._env.reset(seed=self._seed)
        self._seed = None  # seeded once, as gym's env.seed was; later resets continue its stream
        return observation

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict]:
        observation, reward, terminated, truncated, info = self._env.step(action)
        return observation, float(reward), bool(terminated or truncated), info


class _LocalActor:
    """A Ray actor handle whose ``method.remote(...)`` calls the method here."""

    def __init__(self, instance: Any) -> None:
        self._instance = instance

    def __getattr__(self, name: str) -> types.SimpleNamespace:
        return types.SimpleNamespace(remote=getattr(self._instance, name))


def _local_remote(target: Any) -> types.SimpleNamespace:
    if isinstance(target, type):
        return types.SimpleNamespace(remote=lambda *args, **kwargs: _LocalActor(target(*args, **kwargs)))
    return types.SimpleNamespace(remote=target)


def _stand_ins() -> dict[str, types.ModuleType]:
    gym = types.ModuleType("gym")
    gym.make = OldGymEnv  # type: ignore[attr-defined]
    ray = types.ModuleType("ray")
    ray.remote = _local_remote  # type: ignore[attr-defined]
    ray.get = lambda value: value  # type: ignore[attr-defined]
    ray.put = lambda value: value  # type: ignore[attr-defined]
    return {"gym": gym, "ray": ray, "parser": types.ModuleType("parser")}


def load_ars(code_dir: Path, frozen_mean: bool = False) -> types.ModuleType:
    """``ars.py`` from ``code_dir`` (the repository's ``code`` folder), imported with the stand-ins;
    with ``frozen_mean`` its filter's mean is frozen between updates (see the module's documentation)."""
    if not (code_dir / "ars.py").is_file():
        raise SystemExit(
            f"error: no ars.py in {code_dir} (give the 'code' folder of a clone of modestyachts/ARS)"
        )
    sys.modules.update(_stand_ins())
    sys.path.insert(0, str(code_dir))
    with contextlib.redirect_stdout(io.StringIO()):
        ars = importlib.import_module("ars")

    def weights_plus_stats(policy: Any) -> np.ndarray:
        mean, std = policy.observation_filter.get_stats()
        stats = np.empty(3, dtype=object)
        stats[:] = [policy.weights, mean, std]
        return stats

    ars.LinearPolicy.get_weights_plus_stats = weights_plus_stats
    running_stat = sys.modules["filter"].RunningStat
    init = running_stat.__init__
    running_stat.__init__ = lambda stat, shape=None: init(stat, () if shape is None else shape)
    if frozen_mean:
        mean_std_filter = sys.modules["filter"].MeanStdFilter
        increment = mean_std_filter.stats_increment

        def frozen_increment(self: Any) -> None:
            increment(self)
            self.mean = np.copy(self.mean)

        mean_std_filter.stats_increment = frozen_increment
    return ars


def run_seed(
    ars: types.ModuleType, env_id: str, seed: int, episodes: int, eval_rollouts: int
) -> list[tuple[int, int, float]]:
    """Train one seed of ARS V2-t with ``ars.run_ars`` for ``episodes`` training episodes; returns
    (updates, training episodes, average return) at each of its evaluations."""
    hyper = ARS_HYPERPARAMETERS[env_id]
    learner_class = ars.ARSLearner
    aggregate = learner_class.aggregate_rollouts
    counts = {"updates": 0}
    evaluations: list[tuple[int, int, float]] = []

    def counted(self: Any, num_rollouts: int | None = None, evaluate: bool = False) -> np.ndarray:
        if not evaluate:
            counts["updates"] += 1
            return aggregate(self, num_rollouts, evaluate)
        rewards = aggregate(self, eval_rollouts, True)
        evaluations.append(
            (counts["updates"], 2 * self.num_deltas * counts["updates"], float(np.mean(rewards)))
        )
        return rewards

    learner_class.aggregate_rollouts = counted
    try:
        with tempfile.TemporaryDirectory() as logdir, contextlib.redirect_stdout(io.StringIO()):
            ars.run_ars(
                {
                    "env_name": env_id,
                    "n_iter": episodes // (2 * hyper.directions),
                    "n_directions": hyper.directions,
                    "deltas_used": hyper.top,
                    "step_size": hyper.step_size,
                    "delta_std": hyper.noise,
                    "n_workers": 1,
                    "rollout_length": 1000,
                    "shift": hyper.shift,
                    "seed": seed,
                    "policy_type": "linear",
                    "dir_path": logdir,
                    "filter": "MeanStdFilter",
                }
            )
    finally:
        learner_class.aggregate_rollouts = aggregate
    return evaluations


def table(rows: list[dict[str, str]], env_id: str, label: str = "ARS's own (`ars.py`, V2-t)") -> str:
    """A Markdown table, one row per multiple (2 and 5) of ARS V2-t's average episodes in Table 1:
    of the seeds trained that far (evaluated within one evaluation's interval of it), those whose
    evaluation reached the threshold within it, the median and each seed's episodes to it, and
    the final and best average returns of the seeds trained five times as far."""
    paper, hyper = ARS_TABLE_1[env_id], ARS_HYPERPARAMETERS[env_id]
    interval = 2 * hyper.directions * 10  # ars.py evaluates every 10 updates
    by_seed: dict[int, list[tuple[int, float]]] = {}
    for row in rows:
        by_seed.setdefault(int(row["seed"]), []).append((int(row["episodes"]), float(row["average_return"])))
    runs = [sorted(points) for _, points in sorted(by_seed.items())]
    lines = [
        "| environment | code | threshold | ARS V2-t's episodes (paper, v1) | budget here "
        "| seeds reaching it | median episodes to it | per seed | final return (mean ± std) "
        "| best return (mean) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for multiple in (2, 5):
        budget = multiple * paper.ars_episodes
        trained = [points for points in runs if points[-1][0] + interval > budget]
        if not trained:
            continue
        firsts = [
            next((n for n, value in points if n <= budget and value >= paper.threshold), None)
            for points in trained
        ]
        reached = [n for n in firsts if n is not None]
        median = f"{np.median(reached):.0f}" if reached else ""
        per_seed = " ".join("-" if n is None else str(n) for n in firsts)
        final = best = ""
        if multiple == 5:
            finals = [points[-1][1] for points in trained]
            spread = f" ± {np.std(finals, ddof=1):.0f}" if len(finals) > 1 else ""
            final = f"{np.mean(finals):.0f}{spread}"
            best = f"{np.mean([max(value for _, value in points) for points in trained]):.0f}"
        lines.append(
            f"| {env_id} | {label} | {paper.threshold:g} | {paper.ars_episodes} "
            f"| {budget} | {len(reached)} of {len(trained)} | {median} | {per_seed} | {final} | {best} |"
        )
    return "\n".join(lines) + "\n"


def add_code_arguments(parser: argparse.ArgumentParser) -> None:
    """``--ars-code`` (the clone's ``code`` folder) and ``--environment``, for the scripts that run
    ``ars.py``."""
    parser.add_argument("--ars-code", type=Path, required=True, help="the 'code' folder of a clone of ARS")
    parser.add_argument("--environment", default="Swimmer-v5", choices=sorted(ARS_HYPERPARAMETERS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_code_arguments(parser)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument(
        "--episodes", type=int, default=None, help="training episodes (default: 2x Table 1's)"
    )
    parser.add_argument(
        "--eval-rollouts", type=int, default=100, help="rollouts per evaluation (ars.py: 100)"
    )
    parser.add_argument(
        "--frozen-mean", action="store_true", help="freeze the filter's mean between updates (the paper's V2)"
    )
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if args.out is None:
        args.out = RESULTS / ("ars-original-frozen-mean.csv" if args.frozen_mean else "ars-original.csv")
    label = "ARS's own (`ars.py`, V2-t), mean frozen" if args.frozen_mean else "ARS's own (`ars.py`, V2-t)"
    env_id = args.environment
    episodes = args.episodes or 2 * ARS_TABLE_1[env_id].ars_episodes
    ars = load_ars(args.ars_code, args.frozen_mean)
    rows = store.read_csv(args.out) if args.out.exists() else []
    done = {row["seed"] for row in rows if row["environment"] == env_id}
    try:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            if str(seed) in done:
                continue
            evaluations = run_seed(ars, env_id, seed, episodes, args.eval_rollouts)
            rows += [
                dict(zip(FIELDS, (env_id, str(seed), str(i), str(n), str(round(value, 3))), strict=True))
                for i, n, value in evaluations
            ]
            store.write_csv(args.out, rows, FIELDS)  # whole seeds only: a stop loses the one under way
            print(
                f"seed {seed}: {len(evaluations)} evaluations, last {rows[-1]['average_return']}", flush=True
            )
    except KeyboardInterrupt:
        raise SystemExit("stopped; the seeds finished are in " + str(args.out)) from None
    text = table([r for r in rows if r["environment"] == env_id], env_id, label)
    store.write_text(args.out.with_suffix(".md"), text)
    print(text, end="")


if __name__ == "__main__":
    main()
