"""The rotation step of the Variational Bayes fit: W R and R^-1 z for the R that maximises the
bound, which lets the ARD prune surplus factors and separate group-specific ones."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from groupps.algorithms import vb_kernel
from groupps.algorithms.vb_model import GFAData, GFAPosterior, Priors, _expected_wtw, latent_gram

Array = NDArray[np.float64]


def rotation_bound(
    rotation: Array,
    latent_gram: Array,
    weighted_steps: float,
    expected_wtw: Array,
    sizes: Array,
    a_alpha: float,
    b_alpha: float,
    alpha: Array | None = None,
) -> tuple[float, Array]:
    """The ELBO's dependence on R under W <- W R, z <- R^-1 z, with q(alpha) at its optimum, and its
    gradient (derivation: ``docs/model.md``, "The rotation step"). With ``alpha`` (G, K) given (the
    log-linear ARD's point estimates, held fixed), the last sum is
    ``- sum_mk alpha_mk (R^T A_m R)_kk / 2`` instead.

    Up to a constant that does not depend on R::

        f(R) = -tr(R^-1 L R^-T) / 2 + (D - N_w) log|det R|
               - sum_mk (a_alpha + D_m / 2) log(b_alpha + (R^T A_m R)_kk / 2)

    with L = ``latent_gram`` (sum_h omega_h sum_t E[z z^T] / s), N_w = ``weighted_steps`` and
    A_m = ``expected_wtw[m]`` (E[W^(m)T W^(m)]). The likelihood term is unchanged by any R.

    Parameters
    ----------
    rotation
        (K, K) R, invertible
    latent_gram
        (K, K)
    expected_wtw
        (G, K, K)
    sizes
        (G,) D_m

    Returns
    -------
    (f(R), df/dR (K, K))
    """
    inverse = np.linalg.inv(rotation)
    _, logdet = np.linalg.slogdet(rotation)
    rotated_gram = inverse @ latent_gram @ inverse.T
    scale = np.einsum("ik,gij,jk->gk", rotation, expected_wtw, rotation)  # (G, K): (R^T A_m R)_kk
    dims = float(np.sum(sizes))
    value = -np.trace(rotated_gram) / 2.0 + (dims - weighted_steps) * logdet
    if alpha is None:
        shape = a_alpha + sizes[:, None] / 2.0
        value -= np.sum(shape * np.log(b_alpha + scale / 2.0))
        weight = shape / (b_alpha + scale / 2.0)  # d/d scale_mk of the alpha terms, times -2
    else:
        value -= np.sum(alpha * scale) / 2.0
        weight = alpha
    gradient = (
        inverse.T @ rotated_gram
        + (dims - weighted_steps) * inverse.T
        - np.einsum("gij,jk,gk->ik", expected_wtw, rotation, weight)
    )
    return float(value), gradient


def optimal_rotation(
    post: GFAPosterior, data: GFAData, priors: Priors, max_steps: int = vb_kernel.ROTATION_MAX_STEPS
) -> Array:
    """The R (K, K) that maximises `rotation_bound` for ``post`` (with alpha held fixed under
    the log-linear ARD), searched from R = I by the
    compiled BFGS of `groupps.algorithms.vb_kernel.optimal_rotation` with at most
    ``max_steps`` steps (CCAGFA uses L-BFGS from R = I too; the tests check this one against
    scipy's)."""
    problem = (
        latent_gram(post, data),
        float(data.weighted_steps),
        _expected_wtw(post, data),
        data.grouping.sizes.astype(np.float64),
        float(priors.a_alpha),
        float(priors.b_alpha),
        np.empty((0, 0)) if priors.ard_rank is None else post.alpha_mean,
    )
    return vb_kernel.optimal_rotation(problem, int(max_steps))


def apply_rotation(post: GFAPosterior, rotation: Array) -> GFAPosterior:
    """W <- W R and z <- R^-1 z for R = ``rotation`` (K, K): the means and covariances of q(W) and
    q(z) transformed accordingly (q(alpha) is left to `update_alpha`)."""
    inverse = np.linalg.inv(rotation)
    return replace(
        post,
        w_mean=post.w_mean @ rotation,
        w_cov=rotation.T @ post.w_cov @ rotation,
        z_mean=post.z_mean @ inverse.T,
        z_scale=inverse @ post.z_scale @ inverse.T,
    )


def rotate(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """The rotation step (Luttinen & Ilin 2010; Virtanen et al. 2012): `apply_rotation` with
    the R of `optimal_rotation`. Followed by `update_alpha` it never lowers the ELBO, and
    it leaves ``E[W] E[z]`` and the expected squared residual unchanged."""
    return apply_rotation(post, optimal_rotation(post, data, priors))
