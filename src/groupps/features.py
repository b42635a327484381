"""Feature maps phi(t): the bases a linear controller acts on.

A controller ``K`` of shape (D, p) produces the action ``a_t = K @ phi_t`` at step ``t``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.arrays import as_real_array


def gaussian_time_features(
    n_steps: int,
    centres: ArrayLike,
    width: float,
    *,
    normalise: bool = True,
) -> NDArray[np.float64]:
    """Gaussian bases in time, evaluated at t = 1..n_steps.

    Parameters
    ----------
    n_steps
        Number of time steps T.
    centres
        Centres of the p bases, shape (p,).
    width
        Standard deviation of every basis.
    normalise
        If true, each step's features are divided by their sum, so they sum to 1.

    Returns
    -------
    ndarray, shape (T, p)
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if not width > 0:
        raise ValueError(f"width must be > 0, got {width}")
    centres = np.asarray(centres, dtype=np.float64)
    if centres.ndim != 1 or centres.size == 0:
        raise ValueError(f"centres must be a non-empty 1-d array, got shape {centres.shape}")
    t = np.arange(1, n_steps + 1, dtype=np.float64)[:, None]
    phi = np.exp(-0.5 * ((t - centres[None, :]) / width) ** 2) / (width * np.sqrt(2 * np.pi))
    if normalise:
        phi /= phi.sum(axis=1, keepdims=True)
    return phi


def check_features(features: ArrayLike, n_features: int, n_rollouts: int | None = None) -> NDArray:
    """Validate features of shape (T, p) or (N, T, p) and return them as float64.

    Raises
    ------
    ValueError
        If the shape does not fit, an entry is not finite, or a step has an all-zero feature vector
        (the model scales its noise by phi . phi, which must be positive).
    """
    phi = as_real_array(features, "features")
    if phi.ndim not in (2, 3) or phi.shape[-1] != n_features:
        raise ValueError(
            f"features must have shape (T, {n_features}) or (N, T, {n_features}), got {phi.shape}"
        )
    if phi.ndim == 3 and n_rollouts is not None and phi.shape[0] != n_rollouts:
        raise ValueError(f"features have {phi.shape[0]} rollouts, expected {n_rollouts}")
    if not np.all(np.isfinite(phi)):
        raise ValueError("features contain non-finite values")
    if np.any(np.einsum("...p,...p->...", phi, phi) <= 0):
        raise ValueError("features contain an all-zero step (phi . phi must be > 0)")
    return phi
