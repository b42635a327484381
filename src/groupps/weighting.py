"""From returns to the kept rollouts and their weights."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.arrays import as_real_array

WeightTotal = Literal["one", "kept"]
WeightScheme = Literal["returns", "rank"]


def check_returns(returns: ArrayLike, n_rollouts: int, positive: bool = True) -> NDArray[np.float64]:
    """Validate returns: shape (H,), finite and, with ``positive``, strictly positive.

    The weighted-likelihood methods treat a return as an (unnormalised) probability of success, so a
    return must be positive; transform other rewards first (for example ``exp(beta (R - max R))``).
    The methods that use only differences of returns (ARS) take any sign (``positive=False``).
    """
    r = as_real_array(returns, "returns")
    if r.shape != (n_rollouts,):
        raise ValueError(f"returns must have shape ({n_rollouts},), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"returns must be finite; rollouts {np.flatnonzero(~np.isfinite(r))} are not")
    if positive and np.any(r <= 0):
        raise ValueError(
            f"returns must be > 0; rollouts {np.flatnonzero(r <= 0)} are not "
            "(transform the reward, for example exp(beta * (R - max R)))"
        )
    return r


POPULATION_SIZE = 30
"""Rollouts per iteration by default (the paper's)."""
KEEP = 15
"""Best rollouts used for each update by default (the paper's)."""


def check_keep(keep: int, population_size: int, minimum: int = 1) -> int:
    """Validate the number of rollouts kept for an update; returns it as an int."""
    if int(keep) != keep or not minimum <= keep <= population_size:
        raise ValueError(
            f"keep must be an integer in {minimum}..population_size={population_size}, got {keep}"
        )
    return int(keep)


def rank_weights(keep: int) -> NDArray[np.float64]:
    """CMA-ES's recombination weights for the ``keep`` best, best first, with mean 1, shape (keep,):
    proportional to ``ln(keep + 1/2) - ln(i)`` for rank i = 1..keep (Hansen, "The CMA Evolution
    Strategy: A Tutorial", 2016, Eq. 49 with mu = keep)."""
    raw = np.log(keep + 0.5) - np.log(np.arange(1, keep + 1))
    return raw / raw.mean()


def best_rollouts(
    returns: NDArray[np.float64], keep: int, total: WeightTotal = "one", scheme: WeightScheme = "returns"
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """The indices of the ``keep`` best rollouts and their likelihood weights.

    With ``scheme="returns"`` the weight of kept rollout h is ``w_h = R_h / mean_kept(R)`` (the
    paper's); with ``scheme="rank"`` it is `rank_weights` by rank, which no monotone transform
    of the returns changes. With ``total="one"`` the weights are divided by the number kept, so all
    kept rollouts together count as one trajectory (the paper's sample mean, Eq. 27); with
    ``total="kept"`` each counts as a full observation.

    Returns
    -------
    index
        ndarray of int, shape (keep,), best first
    weights
        ndarray, shape (keep,)
    """
    if not 1 <= keep <= returns.shape[0]:
        raise ValueError(f"keep must be in 1..{returns.shape[0]}, got {keep}")
    if total not in ("one", "kept"):
        raise ValueError(f"total must be 'one' or 'kept', got {total!r}")
    if scheme not in ("returns", "rank"):
        raise ValueError(f"weights must be 'returns' or 'rank', got {scheme!r}")
    index = np.argsort(-returns, kind="stable")[:keep]
    kept = returns[index]
    weights = kept / kept.mean() if scheme == "returns" else rank_weights(keep)
    if total == "one":
        weights = weights / keep
    return index, weights
