"""The ask/tell protocol shared by every optimiser of a linear controller.

::

    controllers = opt.ask()               # (H, D, p): one controller per rollout
    returns = task.rollout(controllers)   # (H,) positive returns, computed anywhere
    opt.tell(controllers, returns)        # the method's update
    opt.mean                              # (D, p): the noise-free policy
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps import checkpoint
from groupps.arrays import as_real_array
from groupps.names import unknown_name
from groupps.weighting import check_returns

Array = NDArray[np.float64]

MAX_CONTROLLER = 1e150
"""The largest controller entry :meth:`Optimizer.tell` accepts: squares of entries summed over a
batch must stay finite (float64 overflows at 1.8e308)."""


class Optimizer(ABC):
    """Base of the episodic, parameter-exploring optimisers.

    Parameters
    ----------
    action_dim, n_features : the controller's shape (D, p)
    population_size : H, the number of controllers :meth:`ask` returns
    seed : an int, a ``numpy.random.SeedSequence`` or a ``Generator``; all randomness comes from it
    """

    def __init__(
        self,
        action_dim: int,
        n_features: int,
        population_size: int,
        seed: int | np.random.SeedSequence | np.random.Generator | None,
    ) -> None:
        for name, value in (
            ("action_dim", action_dim),
            ("n_features", n_features),
            ("population_size", population_size),
        ):
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value}")
        self.action_dim = int(action_dim)
        self.n_features = int(n_features)
        self.population_size = int(population_size)
        self.rng = np.random.default_rng(seed)
        self.iteration = 0
        """Number of completed :meth:`tell` calls."""

    def save(self, path: str | Path) -> None:
        """Save the optimiser, random generator state included, to ``path`` (see
        :mod:`groupps.checkpoint`); :meth:`load` continues exactly where it stopped."""
        checkpoint.save(self, Path(path), kind="optimizer")

    @classmethod
    def load(cls, path: str | Path) -> Self:
        """An optimiser saved by :meth:`save`; ``ValueError`` for a damaged file, an unknown
        format version, or an optimiser of another class."""
        opt = checkpoint.load(Path(path), kind="optimizer")
        if not isinstance(opt, cls):
            raise ValueError(f"{path} holds a {type(opt).__name__}, not a {cls.__name__}")
        return opt

    @property
    def shape(self) -> tuple[int, int]:
        """(D, p), the shape of one controller."""
        return (self.action_dim, self.n_features)

    @property
    @abstractmethod
    def mean(self) -> Array:
        """The noise-free policy, shape (D, p)."""

    @abstractmethod
    def ask(self) -> Array:
        """Controllers to roll out, shape (H, D, p)."""

    @abstractmethod
    def tell(self, controllers: ArrayLike, returns: ArrayLike, features: ArrayLike | None = None) -> None:
        """Update from rolled-out controllers (H, D, p) and their returns (H,).

        ``features`` (H, T, p) are the features each rollout saw, for state-dependent features;
        by default the optimiser's own time features are used.
        """

    @abstractmethod
    def policy(self) -> dict[str, Array]:
        """The current parameters as named arrays, for saving; always includes ``M`` (D, p)."""

    def _check_told(self, controllers: ArrayLike, returns: ArrayLike) -> tuple[Array, Array]:
        """Validate what :meth:`tell` received; returns float64 arrays."""
        k = as_real_array(controllers, "controllers")
        if k.ndim != 3 or k.shape[1:] != self.shape:
            raise ValueError(
                f"controllers must have shape (H, {self.action_dim}, {self.n_features}), got {k.shape}"
            )
        if not np.all(np.isfinite(k)):
            raise ValueError("controllers contain non-finite values")
        if k.size and np.abs(k).max() > MAX_CONTROLLER:
            raise ValueError(
                f"controllers reach {np.abs(k).max():.3g}; entries above {MAX_CONTROLLER:g} would overflow "
                "the updates (their squares, summed)"
            )
        return k, check_returns(returns, k.shape[0])


def lookup_profile(profiles: Mapping[str, Mapping[str, Any]], name: str) -> dict[str, Any]:
    """A copy of ``profiles[name]``; ``ValueError`` listing the known profiles otherwise."""
    try:
        return dict(profiles[name])
    except KeyError:
        raise unknown_name("profile", name, profiles) from None
