"""The cost's curvature over the joints, read from one iteration's mirrored pairs: where the landscape
is a valley, its flat directions are the synergies the exploration should open up.

On a quadratic cost ``f`` a mirrored pair ``M +- y`` gives ``f(M + y) + f(M - y) = 2 f(M) + tr(H_y)``
with no trace of the gradient. When the exploration is ``Sigma (x) I_p`` and the cost's Hessian is
``I_p (x) A`` in the features' metric (the valley task's, and any cost whose curvature is shared
by the time features), that is ``2 f(M) + tr(A S)`` with ``S = y C y^T`` (D, D). The pairs' sums
are linear measurements of A, and for steps with iid ``N(0, Sigma)`` columns

    Cov(tr(A S), S) = 2 tr(C^2) Sigma A Sigma,

so the sample covariance of the sums with ``S``, whitened on both sides by ``Sigma^-1``, estimates A
up to a positive factor. The sums are first regressed on ``tr S`` and the residuals used, which takes
the isotropic part of A (unknown, and the largest part of every sum's spread) out of the noise; it
shifts the estimate by a multiple of the identity, which moves none of its eigenvectors. The
eigenvectors of the lowest eigenvalues are the directions the cost curves least along: on the
valley, span(W*).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

MINIMUM_PAIRS = 4
"""Fewer pairs leave too few residuals after the regression on an intercept and ``tr S``."""


def curvature_estimate(pair_sums: Array, steps: Array, metric: Array, covariance: Array) -> Array | None:
    """One iteration's estimate of the cost's curvature over the joints, ``A - beta I`` up to a
    positive factor (module docstring).

    Parameters
    ----------
    pair_sums
        (J,) ``f(M + y_j) + f(M - y_j)``, ``f`` the cost
    steps
        (J, D, p) the pairs' steps y_j
    metric
        (p, p) the features' metric C (symmetric positive definite)
    covariance
        (D, D) Sigma, the covariance of the steps' columns that drew them (symmetric positive
        definite; any positive multiple gives the same estimate up to a positive factor)

    Returns
    -------
    (D, D) symmetric, or None with fewer than `MINIMUM_PAIRS` pairs or sums that the regression
    explains exactly (no residual to read A from).
    """
    j, d, p = steps.shape
    if pair_sums.shape != (j,) or metric.shape != (p, p) or covariance.shape != (d, d):
        raise ValueError(
            f"for steps of shape {steps.shape}, pair_sums, metric and covariance must have shapes "
            f"{(j,)}, {(p, p)} and {(d, d)}, got {pair_sums.shape}, {metric.shape} and {covariance.shape}"
        )
    if j < MINIMUM_PAIRS:
        return None
    in_metric = steps @ np.linalg.cholesky(metric)  # y_j L with L L^T = C
    moments = np.einsum("jdp,jep->jde", in_metric, in_metric)  # S_j = y_j C y_j^T
    design = np.column_stack([np.ones(j), np.trace(moments, axis1=1, axis2=2)])
    residuals = pair_sums - design @ np.linalg.lstsq(design, pair_sums, rcond=None)[0]
    if not np.any(np.abs(residuals) > 1e-12 * np.max(np.abs(pair_sums))):
        return None
    spread = np.tensordot(residuals, moments - moments.mean(axis=0), axes=1) / j
    inverse = np.linalg.inv(covariance)
    estimate = inverse @ spread @ inverse
    return (estimate + estimate.T) / 2
