"""Any gymnasium environment with a Box action space as an episodic task.

A controller K (D, p) acts for ``horizon`` steps, ``a_t = clip(K phi_t, low, high)``, with either

- ``features="time"``: open-loop normalised Gaussian bases in time (p = ``n_time_features``), or
- ``features="state"``: closed-loop features of the observation, ``phi(s_t) = [s_t / scale, 1]``
  (p = observation size + 1), where ``scale`` is the observation space's bound where it is finite
  and 1 elsewhere; the bias keeps ``phi . phi > 0``. :meth:`GymTask.rollout` then also hands back the
  features each rollout saw, shape (H, T, p), which the runner passes on to ``tell``.

An episode that ends before ``horizon`` steps is padded with its last features (and its return
stops growing). Every rollout resets the environment with a seed drawn from the task's ``rng``.

Returns: the weighting methods need positive returns, so the episode returns G_h of a batch are
transformed to ``R_h = exp((G_h - max G) / (std G + 1e-8))`` (standardised within the batch, so the
best rollout gets 1 whatever the reward's scale). The metric is the noise-free policy's
``negative_return`` -G (lower is better); ``return`` is G itself.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from groupps.features import gaussian_time_features
from groupps.grouping import Grouping

Array = NDArray[np.float64]


def positive_weights(episode_returns: Array) -> Array:
    """The documented transformation of episode returns (H,) into positive returns (H,)."""
    g = np.asarray(episode_returns, dtype=np.float64)
    return np.exp((g - g.max()) / (g.std() + 1e-8))


class GymTask:
    """A gymnasium environment as an episodic task (see the module's documentation).

    Parameters
    ----------
    env_id : a registered environment id, for example ``"Pendulum-v1"``
    horizon : steps per episode, T
    features : ``"time"`` or ``"state"``
    n_time_features : bases for ``features="time"``
    seed : seeds the environments' resets
    """

    metric = "negative_return"
    default_grouping = "one"

    def __init__(
        self,
        env_id: str,
        horizon: int = 200,
        features: Literal["time", "state"] = "time",
        n_time_features: int = 10,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        try:
            import gymnasium
        except ImportError:
            raise ValueError('the gym task needs gymnasium: pip install "groupps[mujoco]"') from None
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1, got {horizon}")
        if features not in ("time", "state"):
            raise ValueError(f"features must be 'time' or 'state', got {features!r}")
        try:
            self.env = gymnasium.make(env_id)
        except gymnasium.error.Error as error:
            raise ValueError(f"cannot make gymnasium environment {env_id!r}: {error}") from None
        space = self.env.action_space
        if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"{env_id} has action space {space}; a one-dimensional Box is needed")
        self.name = f"gym-state:{env_id}" if features == "state" else f"gym:{env_id}"
        self.horizon = int(horizon)
        self.state_features = features == "state"
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
        self.action_dim = space.shape[0]
        self.joint_names = tuple(f"a{i + 1}" for i in range(self.action_dim))
        self.groupings = {"one": Grouping.from_lists([list(range(self.action_dim))], "one")}
        if self.state_features:
            observations = self.env.observation_space
            if not isinstance(observations, gymnasium.spaces.Box) or len(observations.shape) != 1:
                raise ValueError(
                    f"{env_id} has observation space {observations}; state features need a 1-D Box"
                )
            bound = np.abs(observations.high.astype(np.float64))
            self.obs_scale = np.where(np.isfinite(bound) & (bound > 0), bound, 1.0)
            n = self.obs_scale.size + 1
        else:
            n = n_time_features
        # the features the controller acts on in time mode, and a stand-in of the right shape in state mode
        self.features: Array = gaussian_time_features(
            self.horizon, np.linspace(1, self.horizon, n), self.horizon / n
        )
        self.rng = np.random.default_rng(seed)

    def _phi(self, observation: Array) -> Array:
        return np.append(np.asarray(observation, dtype=np.float64) / self.obs_scale, 1.0)

    def episodes(self, controllers: Array) -> tuple[Array, Array]:
        """Episode returns (H,) and the features seen (H, T, p) of controllers (H, D, p)."""
        k = np.asarray(controllers, dtype=np.float64)
        if k.ndim != 3 or k.shape[1:] != (self.action_dim, self.features.shape[1]):
            raise ValueError(
                f"controllers must have shape (H, {self.action_dim}, {self.features.shape[1]}), got {k.shape}"
            )
        returns = np.zeros(k.shape[0])
        seen = np.empty((k.shape[0], self.horizon, self.features.shape[1]))
        for h, controller in enumerate(k):
            observation, _ = self.env.reset(seed=int(self.rng.integers(2**31)))
            done = False
            for t in range(self.horizon):
                if not done:
                    phi = self._phi(observation) if self.state_features else self.features[t]
                    action = np.clip(controller @ phi, self.low, self.high)
                    observation, reward, terminated, truncated, _ = self.env.step(action.astype(np.float32))
                    returns[h] += float(reward)
                    done = terminated or truncated
                seen[h, t] = phi
        return returns, seen

    def rollout(self, controllers: Array) -> Array | tuple[Array, Array]:
        """Positive returns (H,) (see :func:`positive_weights`), and with state features also the
        features seen, (H, T, p)."""
        returns, seen = self.episodes(controllers)
        weights = positive_weights(returns)
        return (weights, seen) if self.state_features else weights

    def evaluate(self, controller: Array) -> dict[str, float]:
        """The episode return of one controller (one episode)."""
        g = float(self.episodes(np.asarray(controller, dtype=np.float64)[None])[0][0])
        return {"negative_return": -g, "return": g}
