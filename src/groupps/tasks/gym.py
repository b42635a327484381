"""Any gymnasium environment with a Box action space as an episodic task.

A controller K (D, p) acts for ``horizon`` steps (by default the environment's own episode length),
``a_t = clip(K phi_t, low, high)``, with either

- ``features="time"``: open-loop normalised Gaussian bases in time (p = ``n_time_features``), or
- ``features="state"``: closed-loop features of the observation, ``phi(s_t) = [x_t, 1]`` with
  p = observation size + 1, where x_t is ``(s_t - mean) / std`` with the running statistics of
  every observation seen in earlier batches (``normalise=True``, the default when the observation
  space has an infinite bound, as every MuJoCo task has; see `groupps.tasks.observations`), or
  else ``s_t / scale`` with the observation space's finite bound (1 where it has none). The bias
  keeps ``phi . phi > 0``; ``bias=False`` leaves it out (ARS's linear policies have none).
  `GymTask.rollout` then also hands back the features each rollout saw, shape (H, T, p), which
  the runner passes on to ``tell``.

An episode that ends before ``horizon`` steps is padded with its last features (and its return
stops growing). Every rollout resets the environment with a seed drawn from the task's ``rng``.

Returns: the weighting methods need positive returns, so the episode returns G_h of a batch are
transformed to ``R_h = exp((G_h - max G) / (std G + 1e-8))`` (standardised within the batch, so the
best rollout gets 1 whatever the reward's scale). With ``shift``, the training episodes' G_h are
the returns less ``shift`` per step taken (ARS's removal of the survival bonus); the evaluations
are not shifted. The metric is the noise-free policy's ``negative_return`` -G (lower is better);
``return`` is G itself.

Groupings: ``one``, and for the MuJoCo bodies with several limbs, named groupings of their actuated
joints (`LIMB_GROUPS`). The joint names are the actuated joints' names where the environment
has a MuJoCo model, else ``a1 .. aD``.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from groupps.arrays import as_controllers
from groupps.checks import check_finite, check_integer
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping
from groupps.state import StateReader
from groupps.tasks.base import Rollouts, Task
from groupps.tasks.observations import ObservationStatistics

Array = NDArray[np.float64]

DEFAULT_HORIZON = 1000
"""The horizon of an environment that sets no episode length of its own."""


LIMB_GROUPS: dict[str, dict[str, tuple[tuple[str, ...], ...]]] = {
    "HalfCheetah": {"legs": (("bthigh", "bshin", "bfoot"), ("fthigh", "fshin", "ffoot"))},
    "Walker2d": {
        "legs": (
            ("thigh_joint", "leg_joint", "foot_joint"),
            ("thigh_left_joint", "leg_left_joint", "foot_left_joint"),
        )
    },
    "Ant": {"legs": (("hip_1", "ankle_1"), ("hip_2", "ankle_2"), ("hip_3", "ankle_3"), ("hip_4", "ankle_4"))},
    "Humanoid": {
        "limbs": (
            ("abdomen_y", "abdomen_z", "abdomen_x"),
            ("right_hip_x", "right_hip_z", "right_hip_y", "right_knee"),
            ("left_hip_x", "left_hip_z", "left_hip_y", "left_knee"),
            ("right_shoulder1", "right_shoulder2", "right_elbow"),
            ("left_shoulder1", "left_shoulder2", "left_elbow"),
        )
    },
}
"""Named groupings by environment (the id without its version), as joint names: HalfCheetah's and
Walker2d's two legs, Ant's four legs, the Humanoid's torso, legs and arms."""


@dataclass(frozen=True)
class _FeatureMap:
    """What a controller acts on in one batch: the time features (T, p), or the observation less
    ``offset``, divided by ``scale`` (n,), and with ``bias`` a constant 1."""

    time_features: Array | None
    offset: Array
    scale: Array
    bias: bool = True

    def __call__(self, t: int, observation: Array) -> Array:
        if self.time_features is not None:
            return self.time_features[t]
        x = (observation - self.offset) / self.scale
        return np.append(x, 1.0) if self.bias else x


class _Episode(NamedTuple):
    total: float
    steps: int  # the environment steps taken before it ended
    seen: Array  # (T, p)
    observations: Array  # (steps, n) when the batch records them, else (0, 0)


@dataclass(frozen=True)
class _Batch:
    """How the episodes of one batch run (picklable, for the worker processes)."""

    horizon: int
    features: _FeatureMap
    low: Array
    high: Array
    record: bool  # keep the observations, for the statistics

    def run(self, env: Any, controllers: Array, seeds: list[int]) -> list[_Episode]:
        """One episode per controller (D, p), each reset with its seed."""
        results = []
        for controller, seed in zip(controllers, seeds, strict=True):
            observation, _ = env.reset(seed=seed)
            total, done, observed, steps = 0.0, False, [], 0
            seen = np.empty((self.horizon, controller.shape[1]))
            for t in range(self.horizon):
                if not done:
                    x = np.asarray(observation, dtype=np.float64)
                    if self.record:
                        observed.append(x)
                    phi = self.features(t, x)
                    action = np.clip(controller @ phi, self.low, self.high)
                    observation, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
                    total += float(reward)
                    steps += 1
                    done = terminated or truncated
                seen[t] = phi
            results.append(_Episode(total, steps, seen, np.array(observed) if observed else np.zeros((0, 0))))
        return results


class MujocoWarning(UserWarning):
    """A warning of the MuJoCo library, for example about a model's XML (HalfCheetah's uses a
    deprecated attribute). MuJoCo prints these to the terminal at every model it compiles; here they
    are Python warnings, shown once each and open to ``warnings`` filters."""


def _warn_from_mujoco(message: str) -> None:
    # MuJoCo's C code calls this, and an exception must not cross it (the process would abort):
    # where a filter turns warnings into errors, the warning is printed instead
    try:
        warnings.warn(message, MujocoWarning, stacklevel=2)
    except Warning:
        print(f"MujocoWarning: {message}", file=sys.stderr)


def _make_environment(env_id: str, env_options: dict[str, Any] | None = None) -> Any:
    """``gymnasium.make(env_id, **env_options)``, with MuJoCo's warnings turned into
    `MujocoWarning` unless the process has set its own MuJoCo warning handler; ``ValueError`` for
    options that are not a dict."""
    import gymnasium

    if env_options is not None and not isinstance(env_options, dict):
        raise ValueError(
            f"env_options must be a dict of gymnasium.make's keyword arguments, got {env_options!r}"
        )

    try:
        import mujoco
    except ImportError:  # not a MuJoCo environment, or no MuJoCo: nothing to route
        pass
    else:
        if mujoco.get_mju_user_warning() is None:
            mujoco.set_mju_user_warning(_warn_from_mujoco)
    return gymnasium.make(env_id, **(env_options or {}))


_worker_environment: Any = None
"""A rollout worker process's environment, made once when the process starts."""


def _open_worker_environment(env_id: str, env_options: dict[str, Any] | None) -> None:
    """Make the environment of a rollout worker process, for every batch it runs."""
    global _worker_environment
    _worker_environment = _make_environment(env_id, env_options)


def _run_in_worker_environment(job: tuple[_Batch, Array, list[int]]) -> list[_Episode]:
    """A worker process's share of a batch, in its own environment (each episode is reset with its
    seed, so which process runs it does not change it)."""
    batch, controllers, seeds = job
    return batch.run(_worker_environment, controllers, seeds)


def positive_weights(episode_returns: Array) -> Array:
    """The documented transformation of episode returns (H,) into positive returns (H,)."""
    g = np.asarray(episode_returns, dtype=np.float64)
    return np.exp((g - g.max()) / (g.std() + 1e-8))


def _joint_names(env: Any, action_dim: int) -> tuple[str, ...]:
    """The actuated joints' names of a MuJoCo environment, else a1 .. aD."""
    model = getattr(env.unwrapped, "model", None)
    if model is None or getattr(model, "nu", None) != action_dim:
        return tuple(f"a{i + 1}" for i in range(action_dim))
    names = [
        model.actuator(i).name or model.joint(int(model.actuator_trnid[i, 0])).name for i in range(action_dim)
    ]
    return (
        tuple(names)
        if all(names) and len(set(names)) == action_dim
        else tuple(f"a{i + 1}" for i in range(action_dim))
    )


def _limb_groupings(env_id: str, joint_names: tuple[str, ...]) -> dict[str, Grouping]:
    """``one``, and the body's named limb groupings (`LIMB_GROUPS`) where they cover its joints."""
    groupings = {"one": Grouping.from_lists([list(range(len(joint_names)))], "one")}
    index = {name: d for d, name in enumerate(joint_names)}
    for label, groups in LIMB_GROUPS.get(env_id.split("-")[0], {}).items():
        if set(joint_names) == {name for group in groups for name in group}:
            groupings[label] = Grouping.from_lists([[index[n] for n in g] for g in groups], label)
    return groupings


class GymTask(Task):
    """A gymnasium environment as an episodic task (see the module's documentation).

    Parameters
    ----------
    env_id
        a registered environment id, for example ``"Pendulum-v1"``
    horizon
        steps per episode, T; by default the environment's episode length
        (``max_episode_steps``), or 1000 when it has none
    features
        ``"time"`` or ``"state"``
    n_time_features
        bases for ``features="time"``
    normalise
        for state features, act on running-normalised observations; by default when the
        observation space has an infinite bound
    bias
        for state features, append a constant 1 to them (``phi = [x, 1]``, the default); False
        acts on ``x`` alone, ARS's policy class (a latent search then needs ``phi . phi > 0`` at
        every step)
    shift
        subtracted from every step's reward of the training episodes (`rollout`), not of the
        evaluations (`evaluate`): ARS's ``shift`` (Mania, Guy & Recht 2018), 1 on Hopper, Walker2d
        and Ant, whose survival bonus (``healthy_reward``, 1 in the v5 environments) it removes, so
        that standing still for the whole episode no longer earns more than falling forward
    env_options
        keyword arguments of ``gymnasium.make``
    workers
        processes that run a batch's episodes, each in an environment of its own (1: this
        process, in one environment); every episode is reset with a seed drawn in order, so the
        numbers do not depend on it
    seed
        seeds the environments' resets
    """

    metric = "negative_return"
    default_grouping = "one"
    rng: np.random.Generator

    def __init__(
        self,
        env_id: str,
        horizon: int | None = None,
        features: Literal["time", "state"] = "time",
        n_time_features: int = 10,
        normalise: bool | None = None,
        bias: bool = True,
        shift: float = 0.0,
        env_options: dict[str, Any] | None = None,
        workers: int = 1,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        try:
            import gymnasium
        except ImportError:
            raise ValueError('the gym task needs gymnasium: pip install "groupps[mujoco]"') from None
        if features not in ("time", "state"):
            raise ValueError(f"features must be 'time' or 'state', got {features!r}")
        try:
            self.env = _make_environment(env_id, env_options)
        except (gymnasium.error.Error, TypeError) as error:
            raise ValueError(f"cannot make gymnasium environment {env_id!r}: {error}") from None
        check_integer("workers", workers)
        self.workers = int(workers)
        self._workers_pool: ProcessPoolExecutor | None = None
        self.env_id, self.env_options = env_id, env_options
        if horizon is None:
            horizon = getattr(self.env.spec, "max_episode_steps", None) or DEFAULT_HORIZON
        check_integer("horizon", horizon)
        space = self.env.action_space
        if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"{env_id} has action space {space}; a one-dimensional Box is needed")
        self.name = f"gym-state:{env_id}" if features == "state" else f"gym:{env_id}"
        self.horizon = int(horizon)
        self.state_features = features == "state"
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
        self.action_dim = space.shape[0]
        self.joint_names = _joint_names(self.env, self.action_dim)
        self.groupings = _limb_groupings(env_id, self.joint_names)
        self.statistics: ObservationStatistics | None = None
        if not isinstance(bias, bool):
            raise ValueError(f"bias must be True or False, got {bias!r}")
        self.bias = bias
        check_finite("shift", shift)
        self.shift = float(shift)
        if self.state_features:
            n = self._set_up_observations(normalise) + int(bias)  # the observation (and a bias)
        elif normalise:
            raise ValueError("normalise applies to state features only (features='state')")
        elif not bias:
            raise ValueError("bias applies to state features only (features='state')")
        else:
            n = n_time_features
        # the features the controller acts on in time mode, and a stand-in of the right shape in state mode
        self.features: Array = gaussian_time_features(
            self.horizon, np.linspace(1, self.horizon, n), self.horizon / n
        )
        self.rng = np.random.default_rng(seed)

    def _set_up_observations(self, normalise: bool | None) -> int:
        """The scale of the observations, and their running statistics when normalised (by default
        where the observation space is unbounded); returns the observation's size."""
        import gymnasium

        observations = self.env.observation_space
        if not isinstance(observations, gymnasium.spaces.Box) or len(observations.shape) != 1:
            raise ValueError(
                f"{self.env_id} has observation space {observations}; state features need a 1-D Box"
            )
        bound = np.abs(observations.high.astype(np.float64))
        self.obs_scale = np.where(np.isfinite(bound) & (bound > 0), bound, 1.0)
        if normalise is None:
            normalise = not bool(np.all(np.isfinite(bound)))
        if normalise:
            self.statistics = ObservationStatistics(bound.size)
        return int(bound.size)

    def _feature_map(self) -> _FeatureMap:
        """What the controllers of the next batch act on (the statistics frozen as they are)."""
        if not self.state_features:
            return _FeatureMap(self.features, np.zeros(0), np.ones(0))
        if self.statistics is None:
            return _FeatureMap(None, np.zeros_like(self.obs_scale), self.obs_scale, self.bias)
        return _FeatureMap(None, self.statistics.mean.copy(), self.statistics.std, self.bias)

    def episodes(self, controllers: Array, learn: bool = False) -> tuple[Array, Array]:
        """Episode returns (H,) and the features seen (H, T, p) of controllers (H, D, p), run in
        ``workers`` processes (the same numbers for any number). With ``learn``, the observation
        statistics, frozen during the batch, are updated after it with its observations, and the
        returns are the training returns: ``shift`` times each episode's steps subtracted."""
        k = as_controllers(controllers, (self.action_dim, self.features.shape[1]))
        seeds = [int(self.rng.integers(2**31)) for _ in range(k.shape[0])]
        batch = _Batch(
            self.horizon, self._feature_map(), self.low, self.high, learn and self.statistics is not None
        )
        if self.workers == 1 or k.shape[0] < 2:
            results = batch.run(self.env, k, seeds)
        else:
            chunks = np.array_split(np.arange(k.shape[0]), min(self.workers, k.shape[0]))
            jobs = [(batch, k[c], [seeds[i] for i in c]) for c in chunks]
            results = [
                episode for part in self._pool().map(_run_in_worker_environment, jobs) for episode in part
            ]
        if batch.record and self.statistics is not None:
            self.statistics.update(np.concatenate([episode.observations for episode in results]))
        shift = self.shift if learn else 0.0
        return np.array([episode.total - shift * episode.steps for episode in results]), np.stack(
            [episode.seen for episode in results]
        )

    def rollout(self, controllers: Array) -> Rollouts:
        """Positive returns (H,) (see `positive_weights`), with state features the features
        seen (H, T, p), and the training returns (H,) they were made from (the episode returns less
        ``shift`` per step); updates the observation statistics after the batch."""
        returns, seen = self.episodes(controllers, learn=True)
        return Rollouts(positive_weights(returns), seen if self.state_features else None, returns)

    def returns(self, controllers: Array) -> Array:
        """Positive returns (H,) of a task with time features; with state features ``ValueError``:
        the returns then go with the features each rollout saw, which `rollout` gives."""
        if self.state_features:
            raise ValueError(
                "the returns of a task with state features go with the features each rollout saw: "
                "call rollout(), which gives both"
            )
        return self.rollout(controllers).returns

    def evaluate(self, controller: Array) -> dict[str, float]:
        """The episode return of one controller (one episode; the statistics are not updated)."""
        g = float(self.episodes(np.asarray(controller, dtype=np.float64)[None])[0][0])
        return {"negative_return": -g, "return": g}

    def policy_arrays(self) -> dict[str, Array]:
        """What a controller of this task needs besides itself: with normalised observations, their
        statistics (saved in ``policy.npz``: ``obs_mean`` and ``obs_std``, what the controller acts
        on, and ``obs_count`` and ``obs_m2``, which `load_policy_arrays` restores exactly)."""
        if self.statistics is None:
            return {}
        stats = self.statistics
        return {
            "obs_mean": stats.mean.copy(),
            "obs_std": stats.std,
            "obs_count": np.array(stats.count),
            "obs_m2": stats.m2.copy(),
        }

    def load_policy_arrays(self, arrays: Mapping[str, Array]) -> None:
        """Use the observation statistics of a saved policy (`policy_arrays`), so that
        `evaluate` runs its controller as it ran; ``ValueError`` if they do not fit."""
        if self.statistics is None:
            return
        tree = {
            "count": int(np.asarray(arrays["obs_count"])),
            "mean": arrays["obs_mean"],
            "m2": arrays["obs_m2"],
        }
        self.statistics.restore_state(StateReader(tree, "policy observation statistics"))

    def state(self) -> dict[str, Any]:
        """The base state (the random generator's) and the observation statistics, for checkpoints."""
        statistics = None if self.statistics is None else self.statistics.state()
        return {**super().state(), "observations": statistics}

    def restore_state(self, state: StateReader) -> None:
        """Set what `state` saved, validated."""
        super().restore_state(state)
        if (self.statistics is None) != state.is_none("observations"):
            raise state.error("observations", f"must be {'null' if self.statistics is None else 'an object'}")
        if self.statistics is not None:
            self.statistics.restore_state(state.child("observations"))

    def _pool(self) -> ProcessPoolExecutor:
        """The ``workers`` rollout processes, each with an environment of its own, started at the
        first batch and kept for the next ones: an environment is made once per process, not once
        per batch."""
        if self._workers_pool is None:
            self._workers_pool = ProcessPoolExecutor(
                max_workers=self.workers,
                initializer=_open_worker_environment,
                initargs=(self.env_id, self.env_options),
            )
        return self._workers_pool

    def close(self) -> None:
        """Close the environment and stop the rollout processes."""
        if self._workers_pool is not None:
            self._workers_pool.shutdown(cancel_futures=True)
            self._workers_pool = None
        self.env.close()
