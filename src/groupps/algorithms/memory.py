"""The memory of the exploration: the statistics of the kept steps of many iterations, each
iteration's weight forgotten by a factor (1 - c) per iteration, as the data of one fit.

A fit with M fixed at 0 sees its data only through three sums over the steps, each linear in the
rollouts' weights (:meth:`~groupps.algorithms.vb.GFAData.from_moment`): the weighted second moment
of the steps (D, D), the weighted step count and the weighted sum of log(2 pi s). Decaying every
remembered rollout's weight by (1 - c) therefore decays the sums by (1 - c), and the memory holds
the sums instead of the steps: D x D numbers, whatever the number of iterations it remembers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.algorithms import vb
from groupps.grouping import Grouping
from groupps.state import StateReader

Array = NDArray[np.float64]


@dataclass
class StepMemory:
    """Exponentially forgotten sums over the remembered steps.

    Attributes
    ----------
    rate : c, in (0, 1]
    moment : (D, D) sum of omega_h / s_ht a_ht a_ht^T (:meth:`~groupps.algorithms.vb.GFAData.step_moment`)
    weighted_steps : sum of omega_h over the steps
    log_2pi_s : sum of omega_h log(2 pi s_ht) over the steps
    """

    rate: float
    moment: Array
    weighted_steps: float = 0.0
    log_2pi_s: float = 0.0

    @classmethod
    def empty(cls, rate: float, action_dim: int) -> StepMemory:
        """A memory of nothing at ``rate``, for D = ``action_dim``."""
        return cls(rate, np.zeros((action_dim, action_dim)))

    def remember(self, steps: vb.GFAData) -> None:
        """Decay the memory by (1 - c) and add c times the sums of ``steps``."""
        rate, decay = self.rate, 1.0 - self.rate
        self.moment = decay * self.moment + rate * steps.step_moment()
        self.weighted_steps = decay * self.weighted_steps + rate * steps.weighted_steps
        self.log_2pi_s = decay * self.log_2pi_s + rate * steps.log_2pi_s

    def as_data(self, weighted_steps: float, grouping: Grouping, n_features: int) -> vb.GFAData:
        """The memory as the data of a fit with M at 0, rescaled to ``weighted_steps`` (one
        iteration's count), so that the priors weigh as much as in a fit to one iteration."""
        scale = weighted_steps / self.weighted_steps
        return vb.GFAData.from_moment(
            scale * self.moment, weighted_steps, scale * self.log_2pi_s, grouping, n_features
        )

    def state(self) -> dict[str, Any]:
        return {"moment": self.moment, "weighted_steps": self.weighted_steps, "log_2pi_s": self.log_2pi_s}

    @classmethod
    def read(cls, state: StateReader, rate: float, action_dim: int) -> StepMemory:
        """The memory at ``rate`` in ``state`` (as :meth:`state` writes it), checked."""
        moment = state.array("moment", (action_dim, action_dim))
        if not np.allclose(moment, moment.T) or np.linalg.eigvalsh(moment).min() < -1e-8 * max(
            1.0, float(np.abs(moment).max())
        ):
            raise state.error("moment", "must be symmetric positive semi-definite")
        weighted_steps = state.number("weighted_steps")
        if weighted_steps < 0 or (weighted_steps == 0 and np.any(moment)):
            problem = f"must be > 0 (or 0 with a zero moment), got {weighted_steps}"
            raise state.error("weighted_steps", problem)
        return cls(rate, moment, weighted_steps, state.number("log_2pi_s"))
