"""ARS's own code and this library's ARS, one update at a time from the same state (run on demand):

    python benchmarks/ars_lockstep.py --ars-code /tmp/ARS/code [--environment Swimmer-v5]
                                      [--seeds 3] [--updates 100]

Where ``ars_original.py`` compares the two by their success rates, this compares what each
computes. ARS's ``ars.py`` (loaded with ``ars_original``'s stand-ins) trains, one worker, with
each episode's reset seeded as this library's task seeds the same episode, so that an episode is a
function of the controller and the observation statistics alone. Before each of its updates the
weights and its worker's filter are read; after it, the directions it drew, the returns of their
two rollouts and its new weights. This library's V2 (`groupps.tasks.gym.GymTask` with normalised
state features and no bias, and `groupps.algorithms.ars.ars_step`) is then given the same weights,
the same statistics (the count, mean and squared deviations, so that its standard deviation is
``ars.py``'s) and the same directions, rolls the same controllers out and takes its step from
``ars.py``'s returns. Per update it records the largest relative difference of the returns and of
the step; what a float32 cast of the action (this library passes float32 actions, ``ars.py``
float64) does to the update's first episode; and how far the running mean of the observations
moves over the update, in the filter's standard deviations.

Run twice: as ``ars.py`` is, and with ``--frozen-mean`` (the filter's mean frozen between updates,
see ``ars_original``). Results to ``benchmarks/results/ars-lockstep.csv`` (one row per seed, update
and mode) and a table per mode to ``ars-lockstep.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import sys
import tempfile
import types
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import ars_original

from groupps.algorithms.ars import ars_step
from groupps.experiments import store
from groupps.experiments.locomotion import ARS_HYPERPARAMETERS
from groupps.state import StateReader
from groupps.tasks.gym import GymTask

RESULTS = Path(__file__).parent / "results"
FIELDS = (
    "environment",
    "mode",
    "seed",
    "update",
    "return_difference",
    "rounding_difference",
    "weight_difference",
    "mean_moved",
)


class _QueuedResets(ars_original.OldGymEnv):
    """The old-API environment with every reset seeded by the next seed of ``queue``."""

    def __init__(self, env_id: str) -> None:
        super().__init__(env_id)
        self.queue: list[int] = []

    def reset(self) -> np.ndarray:
        observation, _ = self._env.reset(seed=self.queue.pop(0))
        return observation


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of a and b relative to the largest magnitude of b (0 where both are 0)."""
    scale = float(np.abs(b).max())
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max())


def _episode(
    env: Any, controller: np.ndarray, mean: np.ndarray, std: np.ndarray, seed: int, cast: bool
) -> float:
    """The return of one episode as ``ars.py`` runs it (``(s - mean) / (std + 1e-8)``, the action
    unclipped), with the action cast to float32 (as this library passes it) or not."""
    observation, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(env.spec.max_episode_steps):
        action = controller @ ((observation - mean) / (std + 1e-8))
        observation, reward, terminated, truncated, _ = env.step(
            action.astype(np.float32) if cast else action
        )
        total += float(reward)
        if terminated or truncated:
            break
    return total


def _learner(ars: types.ModuleType, task: GymTask, seed: int, logdir: str) -> Any:
    """``ars.py``'s learner, one worker, as ``ars.run_ars`` builds it with V2-t's settings, for the
    task's environment and its observation and action sizes."""
    hyper = ARS_HYPERPARAMETERS[task.env_id]
    return ars.ARSLearner(
        env_name=task.env_id,
        policy_params={
            "type": "linear",
            "ob_filter": "MeanStdFilter",
            "ob_dim": task.obs_scale.size,
            "ac_dim": task.action_dim,
        },
        num_workers=1,
        num_deltas=hyper.directions,
        deltas_used=hyper.top,
        step_size=hyper.step_size,
        delta_std=hyper.noise,
        logdir=logdir,
        rollout_length=1000,
        shift=hyper.shift,
        params={},
        seed=seed,
    )


def lockstep(
    ars: types.ModuleType, env_id: str, seed: int, updates: int
) -> list[tuple[float, float, float, float]]:
    """Per update (of ``updates``): the largest relative difference of this library's returns from
    ``ars.py``'s; the relative difference that casting the action to float32 makes to the update's
    first episode run as ``ars.py`` runs it with the statistics frozen (what a difference at the
    level of rounding does to a return); the largest relative difference
    of this library's step, from ``ars.py``'s returns, from ``ars.py``'s; how far the running mean
    of the observations moved over the update, in the filter's standard deviations (``ars.py``, its
    mean not frozen, normalises each step by the mean so far)."""
    hyper = ARS_HYPERPARAMETERS[env_id]
    told: list[dict[str, Any]] = []
    control = gymnasium.make(env_id)
    task = GymTask(env_id, features="state", bias=False, normalise=True, shift=hyper.shift, seed=seed)
    rows = []
    try:
        with tempfile.TemporaryDirectory() as logdir, contextlib.redirect_stdout(io.StringIO()):
            learner = _learner(ars, task, seed, logdir)
            worker = learner.workers[0]._instance
            worker.env = _QueuedResets(env_id)
            do_rollouts = worker.do_rollouts

            def recorded(*args: Any, **kwargs: Any) -> dict[str, Any]:
                result = do_rollouts(*args, **kwargs)
                told.append(result)
                return result

            worker.do_rollouts = recorded
            worker_filter = worker.policy.observation_filter
            for _ in range(updates):
                weights = learner.w_policy.copy()
                stats = worker_filter.rs
                count, mean, std = stats.n, np.array(worker_filter.mean), np.array(worker_filter.std)
                told.clear()
                # this library's next 2N reset seeds, in ars.py's order of episodes: k+, k-, k+1+, ...
                n, upcoming = hyper.directions, copy.deepcopy(task.rng)
                seeds = [int(upcoming.integers(2**31)) for _ in range(2 * n)]
                worker.env.queue = [seeds[k + half * n] for k in range(n) for half in (0, 1)]
                learner.train(1)
                moved = float(np.abs((worker_filter.mean - mean) / std).max()) if count else 0.0
                deltas = np.stack(
                    [
                        learner.deltas.get(i, weights.size).reshape(weights.shape)
                        for i in told[0]["deltas_idx"]
                    ]
                )
                # (2N,) in this library's order: the N rollouts along +delta, then their mirrors
                theirs = np.array(told[0]["rollout_rewards"], dtype=np.float64).T.ravel()
                # this library's statistics at ars.py's (its std is sqrt(m2 / count), ars.py's S / (n - 1))
                m2 = std**2 * count
                task.statistics.restore_state(  # type: ignore[union-attr]
                    StateReader({"count": count, "mean": mean, "m2": m2}, "ars.py's filter")
                )
                controllers = np.concatenate([weights + hyper.noise * deltas, weights - hyper.noise * deltas])
                ours, _ = task.episodes(controllers, learn=True)  # the training returns, less the shift
                # the update's arithmetic alone: this library's step from ars.py's own returns
                step = ars_step(weights, controllers, theirs, hyper.noise, hyper.step_size, min(hyper.top, n))
                rounded, exact = (
                    _episode(control, controllers[0], mean, std, seeds[0], cast) for cast in (True, False)
                )
                rows.append(
                    (
                        _relative(ours, theirs),
                        _relative(np.array([rounded]), np.array([exact])),
                        _relative(step, learner.w_policy),
                        moved,
                    )
                )
    finally:
        task.close()
        control.close()
    return rows


def table(rows: list[dict[str, str]]) -> str:
    """A Markdown table, one row per environment and mode: the updates compared; the share of them
    whose returns agree to 1e-3 (relative) and the median difference; the largest difference of the
    step from the same returns; the share of first episodes that a float32 cast of the action
    changes by more than 1e-3; the median movement of the running mean over an update."""
    lines = [
        "| environment | ars.py's filter mean | updates compared | returns agreeing to 1e-3 "
        "| return difference (median) | step difference from the same returns (largest) "
        "| episodes a float32 cast of the action changes by > 1e-3 "
        "| running mean's movement over an update (median, stds) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in rows:
        groups.setdefault((row["environment"], row["mode"]), []).append(row)
    for (env_id, mode), group in sorted(groups.items()):
        returns, rounding, step, moved = (
            np.array([float(r[name]) for r in group])
            for name in ("return_difference", "rounding_difference", "weight_difference", "mean_moved")
        )
        lines.append(
            f"| {env_id} | {mode} | {len(group)} | {np.mean(returns <= 1e-3):.0%} | {np.median(returns):.1e} "
            f"| {step.max():.1e} | {np.mean(rounding > 1e-3):.0%} | {np.median(moved):.2f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ars_original.add_code_arguments(parser)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--updates", type=int, default=100)
    parser.add_argument(
        "--frozen-mean", action="store_true", help="freeze ars.py's filter mean between updates"
    )
    parser.add_argument("--out", type=Path, default=RESULTS / "ars-lockstep.csv")
    args = parser.parse_args()
    mode = "frozen between updates" if args.frozen_mean else "as ars.py has it (moves with every state)"
    ars = ars_original.load_ars(args.ars_code, args.frozen_mean)
    rows = store.read_csv(args.out) if args.out.exists() else []
    rows = [r for r in rows if (r["environment"], r["mode"]) != (args.environment, mode)]
    try:
        for seed in range(args.seeds):
            for update, values in enumerate(lockstep(ars, args.environment, seed, args.updates), start=1):
                cells = (args.environment, mode, seed, update, *(f"{v:.3e}" for v in values))
                rows.append(dict(zip(FIELDS, map(str, cells), strict=True)))
            print(f"seed {seed}: {args.updates} updates compared", flush=True)
    except KeyboardInterrupt:
        raise SystemExit("stopped; nothing written") from None
    store.write_csv(args.out, rows, FIELDS)
    text = table(rows)
    store.write_text(args.out.with_suffix(".md"), text)
    print(text, end="")


if __name__ == "__main__":
    main()
