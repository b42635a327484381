"""The memory of the exploration: the statistics of the kept steps of many iterations, each
iteration's weight forgotten by a factor (1 - c) per iteration, as the data of one fit.

A fit with M fixed at 0 sees its data only through three sums over the steps, each linear in the
rollouts' weights ([`from_moment`][groupps.algorithms.vb.GFAData.from_moment]): the weighted second moment
of the steps (D, D), the weighted step count and the weighted sum of log(2 pi s). Decaying every
remembered rollout's weight by (1 - c) therefore decays the sums by (1 - c), and the memory holds
the sums instead of the steps: D x D numbers, whatever the number of iterations it remembers.

With more dimensions than the remembered steps can pin down, the moment's top eigenvalues are
inflated by sampling noise, and the factors fit that noise. `StepMemory.as_data` can shrink
the moment towards each group's mean variance by the OAS weight (`oas_weight`) of the
memory's effective number of samples, which the memory counts from decayed sums of the rollouts'
weights and of their squares.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.algorithms import vb
from groupps.algorithms.vb_model import symmetric_to_rounding
from groupps.grouping import Grouping
from groupps.state import StateReader

Array = NDArray[np.float64]


def oas_weight(covariance: Array, samples: float) -> float:
    """The oracle approximating shrinkage weight (Chen, Wiesel, Eldar & Hero, IEEE TSP 2010, in the
    form scikit-learn's ``oas`` computes) of a sample covariance (D, D) from ``samples`` effective
    samples towards ``mu I``, ``mu = tr / D``: ``min(1, (a + mu^2) / ((n + 1) (a - mu^2 / D)))`` with
    ``a`` the mean of the squared entries; 1 for a covariance that is already ``mu I``."""
    d = covariance.shape[0]
    mu = np.trace(covariance) / d
    with np.errstate(over="ignore"):
        alpha = np.mean(covariance**2)
    if not np.isfinite(alpha):  # entries above 1e154: the same weight (OAS is scale-free) at scale 1
        return oas_weight(covariance / mu, samples)
    den = (samples + 1) * (alpha - mu**2 / d)
    return 1.0 if den <= 0 else float(min((alpha + mu**2) / den, 1.0))


@dataclass
class StepMemory:
    """Exponentially forgotten sums over the remembered steps.

    Attributes
    ----------
    rate
        c, in (0, 1]
    moment
        (D, D) sum of omega_h / s_ht a_ht a_ht^T ([`step_moment`][groupps.algorithms.vb.GFAData.step_moment])
    weighted_steps
        sum of omega_h over the steps
    log_2pi_s
        sum of omega_h log(2 pi s_ht) over the steps
    rollout_weights, rollout_weight_squares
        the remembered rollouts' sum of omega_h and of
        omega_h^2, each rollout's decayed by (1 - c) and (1 - c)^2 per iteration, for
        `effective_samples`
    """

    rate: float
    moment: Array
    weighted_steps: float = 0.0
    log_2pi_s: float = 0.0
    rollout_weights: float = 0.0
    rollout_weight_squares: float = 0.0

    @classmethod
    def empty(cls, rate: float, action_dim: int) -> StepMemory:
        """A memory of nothing at ``rate``, for D = ``action_dim``."""
        return cls(rate, np.zeros((action_dim, action_dim)))

    def remember(self, steps: vb.GFAData, stand_ins: Sequence[tuple[Array, float]] = ()) -> None:
        """Decay the memory by (1 - c) and add c times the sums of ``steps``; with ``stand_ins``,
        pairs of a moment M_i (D, D) and a share beta_i, the moment added is ``(1 - sum_i beta_i)``
        times the steps' plus ``sum_i beta_i M_i`` (the same step count: each stands in for part
        of the iteration, such as the evolution path)."""
        rate, decay = self.rate, 1.0 - self.rate
        moment = steps.step_moment()
        if stand_ins:
            moment = (1.0 - sum(share for _, share in stand_ins)) * moment + sum(
                share * stand_in for stand_in, share in stand_ins
            )
        self.moment = decay * self.moment + rate * moment
        self.weighted_steps = decay * self.weighted_steps + rate * steps.weighted_steps
        self.log_2pi_s = decay * self.log_2pi_s + rate * steps.log_2pi_s
        self.rollout_weights = decay * self.rollout_weights + rate * float(steps.weights.sum())
        self.rollout_weight_squares = decay**2 * self.rollout_weight_squares + rate**2 * float(
            np.sum(steps.weights**2)
        )

    def effective_samples(self, n_features: int) -> float:
        """The remembered rollouts' effective number, ``(sum w)^2 / sum w^2`` over their decayed
        weights, times ``n_features``: a rollout's p features give p draws of a D-vector (with
        equal iterations of mu_eff rollouts, mu_eff p (2 - c) / c)."""
        return n_features * self.rollout_weights**2 / self.rollout_weight_squares

    def shrunk_moment(self, grouping: Grouping, n_features: int) -> Array:
        """The moment shrunk towards each group's mean variance, ``(1 - lambda) S + lambda T`` with
        `oas_weight` of the per-step covariance and `effective_samples`, shape (D, D)."""
        covariance = self.moment / self.weighted_steps
        weight = oas_weight(covariance, self.effective_samples(n_features))
        variances = np.diag(covariance)
        target = np.zeros_like(variances)
        for group in grouping.groups:
            target[list(group)] = variances[list(group)].mean()
        return (1 - weight) * self.moment + weight * self.weighted_steps * np.diag(target)

    def as_data(
        self, weighted_steps: float, grouping: Grouping, n_features: int, shrink: bool = False
    ) -> vb.GFAData:
        """The memory as the data of a fit with M at 0, rescaled to ``weighted_steps`` (one
        iteration's count), so that the priors weigh as much as in a fit to one iteration; with
        ``shrink``, of the `shrunk_moment`."""
        scale = weighted_steps / self.weighted_steps
        moment = self.shrunk_moment(grouping, n_features) if shrink else self.moment
        return vb.GFAData.from_moment(
            scale * moment, weighted_steps, scale * self.log_2pi_s, grouping, n_features
        )

    def state(self) -> dict[str, Any]:
        return {
            "moment": self.moment,
            "weighted_steps": self.weighted_steps,
            "log_2pi_s": self.log_2pi_s,
            "rollout_weights": self.rollout_weights,
            "rollout_weight_squares": self.rollout_weight_squares,
        }

    @classmethod
    def read_stored(
        cls, state: StateReader, rate: float | None, features: Array, grouping: Grouping
    ) -> StepMemory | None:
        """The memory at ``rate`` (None: the optimiser has none) in an optimiser's ``state``, under
        ``"memory"``, or in the format of groupps 0.3 (`from_remembered_steps`); ``ValueError``
        when there is one and the optimiser has none."""
        if "memory_weights" in state.tree:
            return cls.from_remembered_steps(state, rate, features, grouping)
        if rate is None:
            if not state.is_none("memory"):
                raise state.error("memory", "must be null: this optimiser has no memory")
            return None
        return cls.read(state.child("memory"), rate, grouping.action_dim)

    @classmethod
    def from_remembered_steps(
        cls, state: StateReader, rate: float | None, features: Array, grouping: Grouping
    ) -> StepMemory | None:
        """The memory of a checkpoint of groupps 0.3, which holds the remembered steps
        ``memory_steps`` (N, D, p) and their decayed weights ``memory_weights`` (N,) instead of
        their sums: the sums computed from them."""
        weights = state.array("memory_weights", (None,), positive=True)
        steps = state.array("memory_steps", (weights.size, grouping.action_dim, features.shape[1]))
        if rate is None and weights.size:
            raise state.error("memory_weights", "must be empty: this optimiser has no memory")
        if rate is None:
            return None
        if not weights.size:
            return cls.empty(rate, grouping.action_dim)
        remembered = vb.GFAData.from_controllers(steps, features, weights, grouping)
        # the weights are decayed already: their sums are the memory as it stands
        return cls(rate, remembered.step_moment(), remembered.weighted_steps, remembered.log_2pi_s)

    @classmethod
    def read(cls, state: StateReader, rate: float, action_dim: int) -> StepMemory:
        """The memory at ``rate`` in ``state`` (as `state` writes it), checked."""
        moment = state.array("moment", (action_dim, action_dim))
        if not symmetric_to_rounding(moment) or np.linalg.eigvalsh(moment).min() < -1e-8 * max(
            1.0, float(np.abs(moment).max())
        ):
            raise state.error("moment", "must be symmetric positive semi-definite")
        weighted_steps = state.number("weighted_steps")
        if weighted_steps < 0 or (weighted_steps == 0 and np.any(moment)):
            problem = f"must be > 0 (or 0 with a zero moment), got {weighted_steps}"
            raise state.error("weighted_steps", problem)
        # absent in the memories of earlier versions: the count then starts again from 0
        sums = [
            state.number(name) if name in state.tree else 0.0
            for name in ("rollout_weights", "rollout_weight_squares")
        ]
        if min(sums) < 0 or (sums[0] > 0) != (sums[1] > 0):
            problem = f"must both be >= 0, and > 0 together, got {sums[0]} and {sums[1]}"
            raise state.error("rollout_weights", problem)
        return cls(rate, moment, weighted_steps, state.number("log_2pi_s"), *sums)
