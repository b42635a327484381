"""PoWER, Policy learning by Weighting Exploration with the Returns (Kober & Peters 2009)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.algorithms.base import PAPER_VARIANCE
from groupps.algorithms.isotropic import IsotropicConfig, IsotropicSearch
from groupps.grouping import Grouping
from groupps.weighting import KEEP, best_rollouts, check_keep

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class PoWERConfig(IsotropicConfig):
    """PoWER's settings.

    Attributes
    ----------
    variance
        static exploration variance per controller entry (default: see ``docs/fig4.md``)
    keep
        rollouts used for the update (importance sampling: the best by return)
    population_size
        see [`Config`][groupps.algorithms.base.Config]
    """

    variance: float = 0.35
    keep: int = KEEP

    def __post_init__(self) -> None:
        super().__post_init__()
        check_keep(self.keep, self.population_size)


PROFILES: dict[str, PoWERConfig] = {"paper": PoWERConfig(variance=PAPER_VARIANCE), "default": PoWERConfig()}
"""``paper``: the static variance 10^1.5 of the paper; ``default``: see ``docs/fig4.md``."""


def power_update(mean: Array, controllers: Array, returns: Array, keep: int) -> Array:
    """The PoWER mean update with importance sampling over the ``keep`` best rollouts.

    ``mean + sum_h R_h (K_h - mean) / sum_h R_h`` over the best rollouts. With exploration constant
    over an episode and the return in place of every step's reward-to-go, PoWER's per-step weighting
    matrices ``phi_t phi_t^T / (phi_t^T phi_t)`` cancel, leaving this form.

    Parameters
    ----------
    mean
        (D, p)
    controllers
        (H, D, p)
    returns
        (H,) positive
    """
    index, weights = best_rollouts(returns, keep, "one")
    return mean + np.einsum("h,hdp->dp", weights, controllers[index] - mean)


class PoWER(IsotropicSearch):
    """PoWER with a static exploration variance (as the paper runs it).

    Parameters
    ----------
    features
        (T, p) time features (only p is used)
    grouping
        a partition of the D action dimensions (only D is used: PoWER has no groups)
    config
        `PoWERConfig` (by default the ``default`` profile); keyword arguments change
        single settings
    seed
        all randomness comes from it
    """

    config_class = PoWERConfig
    config: PoWERConfig

    def __init__(
        self,
        features: ArrayLike,
        grouping: Grouping | Sequence[Sequence[int]],
        config: PoWERConfig = PROFILES["default"],
        *,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        **settings: Any,
    ) -> None:
        super().__init__(features, grouping, config, seed, settings)
        self.keep = int(self.config.keep)

    @property
    def minimum_told(self) -> int:
        """``keep``: the update uses the best ``keep`` rollouts."""
        return self.keep

    def _update(self, k: Array, r: Array, features: ArrayLike | None) -> None:
        """The PoWER mean update from controllers (H, D, p) and returns (H,)."""
        self._mean = power_update(self._mean, k, r, self.keep)
