"""CMA-ES through pycma (the ``cma`` package), as a thin adapter to the ask/tell protocol."""

from __future__ import annotations

from typing import Any

import cma
import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.algorithms.base import Optimizer
from groupps.grouping import Grouping

Array = NDArray[np.float64]

USES_GROUPS = False
REUSES_SAMPLES = False  # pycma must be told exactly the population it asked for

PROFILES: dict[str, dict[str, Any]] = {
    "paper": dict(initial_variance=10**1.5),
    "default": dict(initial_variance=0.35),
}
"""Initial variance per controller entry (sigma0^2); pycma's own defaults for everything else."""


class _GeneratorRandn:
    """pycma's ``randn`` option drawing from a numpy Generator (a class, not a lambda, so that the
    strategy can be pickled into a checkpoint together with the generator's state)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, lam: int, n: int) -> Array:
        return self.rng.standard_normal((lam, n))


class CMAES(Optimizer):
    """CMA-ES over the flattened controller, starting at zero.

    CMA-ES ranks the rollouts itself, so it uses all H returns (it has no ``keep``); its mean is
    pycma's distribution mean. Randomness comes from ``seed`` through pycma's ``randn`` option, so
    runs do not touch numpy's global generator.

    Parameters
    ----------
    action_dim, n_features : the controller's shape (D, p)
    initial_variance : sigma0^2
    population_size : lambda, rollouts per :meth:`ask`
    seed : all randomness comes from it
    options : further pycma options (``cma.CMAOptions``)
    """

    def __init__(
        self,
        action_dim: int,
        n_features: int,
        *,
        initial_variance: float = PROFILES["default"]["initial_variance"],
        population_size: int = 30,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(action_dim, n_features, population_size, seed)
        if not (np.isfinite(initial_variance) and initial_variance > 0):
            raise ValueError(f"initial_variance must be finite and > 0, got {initial_variance}")
        opts = {
            "popsize": self.population_size,
            "randn": _GeneratorRandn(self.rng),
            "seed": np.nan,  # pycma: do not reseed numpy's global generator
            "verbose": -9,
            **(options or {}),
        }
        self.es = cma.CMAEvolutionStrategy(np.zeros(action_dim * n_features), np.sqrt(initial_variance), opts)

    @property
    def mean(self) -> Array:
        """The distribution mean, shape (D, p)."""
        return np.asarray(self.es.mean, dtype=np.float64).reshape(self.shape).copy()

    def ask(self) -> Array:
        """H controllers sampled by pycma, shape (H, D, p)."""
        return np.asarray(self.es.ask(), dtype=np.float64).reshape(-1, *self.shape)

    def tell(self, controllers: ArrayLike, returns: ArrayLike, features: ArrayLike | None = None) -> None:
        """Pass the asked controllers (H, D, p) and their returns (H,) to pycma (which minimises -R)."""
        k, r = self._check_told(controllers, returns)
        if k.shape[0] != self.population_size:
            raise ValueError(
                f"CMA-ES must be told all {self.population_size} asked controllers, got {k.shape[0]}"
            )
        self.es.tell(list(k.reshape(k.shape[0], -1)), list(-r))
        self.iteration += 1

    def policy(self) -> dict[str, Array]:
        """M (D, p), the step size sigma and the covariance matrix C (D p, D p)."""
        return {"M": self.mean, "sigma": np.array(self.es.sigma), "C": np.asarray(self.es.C)}


def build(features: ArrayLike, grouping: Grouping, *, keep: int | None = None, **kwargs: Any) -> CMAES:
    """Registry constructor: the grouping only sets D; ``keep`` is ignored (CMA-ES ranks all H)."""
    return CMAES(grouping.action_dim, np.asarray(features).shape[1], **kwargs)
