"""The log-linear ARD of the paper's Eq. 11: the precisions of W as a low-rank model of their
logarithms, ``log alpha_mk = u_m . v_k + a_m + b_k`` (an option of GrouPS, ``ard_rank``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from groupps.algorithms.vb_model import GFAData, GFAPosterior, LowRankARD, Priors, _expected_w_sq

Array = NDArray[np.float64]


def low_rank_ard_objective(log_alpha: Array, w_sq: Array, sizes: Array) -> tuple[float, Array]:
    """The ELBO's terms in alpha with alpha a point estimate, and their gradient in log alpha::

        sum_mk D_m log(alpha_mk) / 2 - alpha_mk E|w_k^(m)|^2 / 2

    log_alpha, w_sq : (G, K); sizes : (G,) D_m. Returns (value, gradient (G, K)).
    """
    alpha_w = np.exp(log_alpha) * w_sq
    value = float(np.sum(sizes[:, None] * log_alpha - alpha_w) / 2.0)
    return value, (sizes[:, None] - alpha_w) / 2.0


def _low_rank_start(w_sq: Array, sizes: Array, rank: int) -> LowRankARD:
    """The free optimum log(D_m / E|w_k^(m)|^2), double-centred into offsets, its residual truncated
    to rank r by the SVD: a start for `update_low_rank_ard` that is not the saddle U = V = 0."""
    free = np.log(sizes[:, None] / w_sq)
    grand = free.mean()
    group_offset = free.mean(axis=1) - grand / 2.0
    factor_offset = free.mean(axis=0) - grand / 2.0
    left, singular, right = np.linalg.svd(free - group_offset[:, None] - factor_offset)
    root = np.sqrt(singular[:rank])
    return LowRankARD(left[:, :rank] * root, right[:rank].T * root, group_offset, factor_offset)


def update_low_rank_ard(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """The log-linear ARD's U, V and offsets (`LowRankARD`) maximising
    `low_rank_ard_objective` minus the penalty ``ard_strength (|U|^2 + |V|^2) / 2``, by
    L-BFGS from the previous estimates (or `_low_rank_start`), as Klami et al.'s GFA does."""
    w_sq = _expected_w_sq(post, data)
    sizes = data.grouping.sizes.astype(np.float64)
    g, k = w_sq.shape
    if priors.ard_rank is None:
        raise ValueError("update_low_rank_ard needs priors.ard_rank")
    rank = min(int(priors.ard_rank), g, k)
    start = post.ard if post.ard is not None and post.ard.u.shape == (g, rank) else None
    start = start or _low_rank_start(w_sq, sizes, rank)
    cuts = np.cumsum([g * rank, k * rank, g])

    def unpack(flat: Array) -> LowRankARD:
        u, v, mu, nu = np.split(flat, cuts)
        return LowRankARD(u.reshape(g, rank), v.reshape(k, rank), mu, nu)

    def negative(flat: Array) -> tuple[float, Array]:
        ard = unpack(flat)
        value, grad = low_rank_ard_objective(ard.log_alpha, w_sq, sizes)
        gradient = np.concatenate(
            [
                (grad @ ard.v - priors.ard_strength * ard.u).ravel(),
                (grad.T @ ard.u - priors.ard_strength * ard.v).ravel(),
                grad.sum(axis=1),
                grad.sum(axis=0),
            ]
        )
        return -(value - ard.penalty(priors.ard_strength)), -gradient

    from scipy.optimize import minimize  # here: importing it costs every command 0.3 s at start-up

    flat = np.concatenate([start.u.ravel(), start.v.ravel(), start.group_offset, start.factor_offset])
    result = minimize(negative, flat, jac=True, method="L-BFGS-B", options={"maxiter": 500})
    return replace(post, ard=unpack(result.x))
