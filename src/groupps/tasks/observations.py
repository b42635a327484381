"""Running mean and variance of observations, for normalised state features.

Augmented Random Search's "V2" (Mania, Guy & Recht, "Simple random search provides a competitive
approach to reinforcement learning", NeurIPS 2018) acts on ``(s - mean) / std`` with the mean and the
standard deviation of every observation seen so far, updated after each batch of rollouts and frozen
within it, so that all rollouts of a batch are compared under the same features. The statistics are
then part of the policy: the same controller means something else under other statistics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from groupps.state import StateReader

Array = NDArray[np.float64]

MIN_STD = 1e-8
"""Dimensions whose standard deviation is below this (constant so far) are divided by 1 instead."""


@dataclass
class ObservationStatistics:
    """Count, mean and sum of squared deviations (M2) of the observations seen, per dimension.

    Attributes
    ----------
    dimension
        n, the observation's size
    count
        observations seen
    mean
        (n,)
    m2
        (n,) sum of squared deviations from the mean
    """

    dimension: int
    count: int = 0
    mean: Array = field(default_factory=lambda: np.zeros(0))
    m2: Array = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if self.mean.size == 0:
            self.mean = np.zeros(self.dimension)
            self.m2 = np.zeros(self.dimension)

    @property
    def std(self) -> Array:
        """(n,) the standard deviation (population form), with 1 where it is below `MIN_STD`
        or nothing was seen yet."""
        if self.count == 0:
            return np.ones(self.dimension)
        std = np.sqrt(self.m2 / self.count)
        return np.where(std < MIN_STD, 1.0, std)

    def update(self, observations: Array) -> None:
        """Add a batch of observations (N, n), merged with Chan et al.'s pairwise formulas (exact
        for any split of the stream into batches, up to rounding)."""
        x = np.asarray(observations, dtype=np.float64).reshape(-1, self.dimension)
        if x.shape[0] == 0:
            return
        n, batch_mean = x.shape[0], x.mean(axis=0)
        batch_m2 = ((x - batch_mean) ** 2).sum(axis=0)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean = self.mean + delta * (n / total)
        self.m2 = self.m2 + batch_m2 + delta**2 * (self.count * n / total)
        self.count = total

    def normalise(self, observation: Array) -> Array:
        """``(observation - mean) / std``, any shape ending in n."""
        return (np.asarray(observation, dtype=np.float64) - self.mean) / self.std

    def state(self) -> dict[str, object]:
        """The statistics as a state tree (`groupps.state`)."""
        return {"count": self.count, "mean": self.mean, "m2": self.m2}

    def restore_state(self, state: StateReader) -> None:
        """Set the statistics from `state`'s tree, validated."""
        self.count = state.integer("count", minimum=0)
        self.mean = state.array("mean", (self.dimension,))
        m2 = state.array("m2", (self.dimension,))
        if np.any(m2 < 0):
            raise state.error("m2", "must be >= 0 everywhere")
        self.m2 = m2
