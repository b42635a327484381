"""The VB sweeps of :func:`groupps.algorithms.vb.fit_posterior`, compiled with numba.

At the paper's size the arrays are tiny (15 rollouts of 11 virtual steps, D = 12, K = 6), and the
NumPy form of a sweep spends nearly all its time in the overhead of some 500 calls on them. This is
the same arithmetic as ``vb.update_m``, ``update_w``, ``update_z``, ``update_alpha``,
``update_tau`` and ``vb.elbo``, in the same order, on flat arrays in one compiled function; the tests
check it against those NumPy updates (and they against a loop-by-loop reference).

Shapes: R rows (rollouts times steps, flattened), D action dimensions, P features, K latent
dimensions, G groups. Gamma distributions are (shape, rate).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_2PI = math.log(2.0 * math.pi)


@njit(cache=True)
def _spd_inverse_logdet(precision: np.ndarray, out: np.ndarray) -> float:
    """Write the inverse of a symmetric positive definite (n, n) matrix into ``out`` (n, n) and
    return its log-determinant, by Cholesky factorisation (loops: n is the latent dimension)."""
    n = precision.shape[0]
    chol = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = precision[i, j]
            for k in range(j):
                s -= chol[i, k] * chol[j, k]
            if i == j:
                if s <= 0.0:
                    raise np.linalg.LinAlgError("a precision matrix is not positive definite")
                chol[i, i] = math.sqrt(s)
            else:
                chol[i, j] = s / chol[j, j]
    chol_inv = np.zeros((n, n))  # lower triangular too
    logdet = 0.0
    for i in range(n):
        chol_inv[i, i] = 1.0 / chol[i, i]
        logdet -= 2.0 * math.log(chol[i, i])
        for j in range(i):
            s = 0.0
            for k in range(j, i):
                s -= chol[i, k] * chol_inv[k, j]
            chol_inv[i, j] = s / chol[i, i]
    for i in range(n):  # out = chol_inv^T chol_inv
        for j in range(i + 1):
            s = 0.0
            for k in range(i, n):
                s += chol_inv[k, i] * chol_inv[k, j]
            out[i, j] = s
            out[j, i] = s
    return logdet


@njit(cache=True)
def _frobenius(a: np.ndarray, b: np.ndarray) -> float:
    """sum_ij a_ij b_ij of two (n, n) matrices."""
    total = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            total += a[i, j] * b[i, j]
    return total


@njit(cache=True)
def _gamma_kl(shape, rate, digamma_shape, gammaln_shape, prior_shape, prior_rate, gammaln_prior):
    """KL( Gamma(shape, rate) || Gamma(prior_shape, prior_rate) ) given digamma and gammaln of the
    shapes (they are constant over the sweeps)."""
    return (
        (shape - prior_shape) * digamma_shape
        - gammaln_shape
        + gammaln_prior
        + prior_shape * (math.log(rate) - math.log(prior_rate))
        + shape * (prior_rate - rate) / rate
    )


@njit(cache=True)
def _update_z(residual, w_mean, w_cov, tau, group_of, sizes, z_mean, z_scale):
    """q(z) (vb.update_z) in place on z_mean (R, K) and z_scale (K, K), from the residual a - E[M] phi
    (R, D); returns E[W^(m)]^T E[W^(m)] (G, K, K) and log det z_scale."""
    d, k = w_mean.shape
    outer = np.zeros((sizes.shape[0], k, k))
    for j in range(d):
        for a in range(k):
            for b in range(k):
                outer[group_of[j], a, b] += w_mean[j, a] * w_mean[j, b]
    precision = np.eye(k)
    for m in range(sizes.shape[0]):
        precision += tau[m] * (outer[m] + sizes[m] * w_cov[m])
    z_logdet = _spd_inverse_logdet(precision, z_scale)
    projection = np.empty((d, k))  # diag(tau) E[W] S
    for j in range(d):
        for a in range(k):
            projection[j, a] = tau[group_of[j]] * w_mean[j, a]
    z_mean[:] = residual @ (projection @ z_scale)
    return outer, z_logdet


@njit(cache=True)
def initial_latents(actions, basis, m_mean, w_mean, w_cov, tau, group_of, sizes, z_mean, z_scale):
    """q(z) for a posterior at a point (``vb.initial_posterior``), in place on z_mean (R, K) and
    z_scale (K, K); arguments as for :func:`sweeps`, tau (G,) E[tau]."""
    predicted = basis @ m_mean.T
    n_basis = basis.shape[0]
    residual = np.empty_like(actions)
    for r in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            residual[r, j] = actions[r, j] - predicted[r % n_basis, j]
    _update_z(residual, w_mean, w_cov, tau, group_of, sizes, z_mean, z_scale)


@njit(cache=True)
def sweeps(
    actions,
    basis,
    step_weight,
    group_of,
    sizes,
    gram_vectors,
    gram_values,
    weighted_steps,
    log_2pi_s,
    m_prior,
    hyper,
    shape_stats,
    m_mean,
    m_cov,
    w_mean,
    w_cov,
    z_mean,
    z_scale,
    alpha_rate,
    tau_rate,
    max_sweeps,
    tol,
    elbo_out,
):
    """Run VB sweeps in place on the posterior's arrays; return how many ran.

    Parameters
    ----------
    actions : (R, D), step_weight : (R,): the data's flat arrays
    basis : (B, P) with B dividing R: row r's features are ``basis[r % B]``; either all R rows, or
        one rollout's when every rollout has the same features (then sums over rows that only
        involve the features are done B rows at a time)
    group_of : (D,) int, sizes : (G,) float
    gram_vectors : (P, P), gram_values : (P,): eigenpairs of the feature Gram matrix
    weighted_steps, log_2pi_s : the data's scalars
    m_prior : (D, P); hyper : (5,) sigma2, a_alpha, b_alpha, a_tau, b_tau
    shape_stats : (2, 3, G): for alpha (row 0) and tau (row 1) the posterior shapes (fixed by the
        data and priors), their digamma and their gammaln
    m_mean (D, P), m_cov (G, P, P), w_mean (D, K), w_cov (G, K, K), z_mean (R, K), z_scale (K, K),
    alpha_rate (G, K), tau_rate (G,): the posterior, updated in place
    max_sweeps : int; tol : relative ELBO rise to stop at, negative for never
    elbo_out : (max_sweeps,) receives the ELBO after each sweep
    """
    n_rows, d = actions.shape
    n_basis, p = basis.shape
    k = w_mean.shape[1]
    g = sizes.shape[0]
    sigma2, a_alpha, b_alpha, a_tau, b_tau = hyper[0], hyper[1], hyper[2], hyper[3], hyper[4]
    alpha_shape, tau_shape = shape_stats[0, 0], shape_stats[1, 0]
    gammaln_a_alpha, gammaln_a_tau = math.lgamma(a_alpha), math.lgamma(a_tau)
    spectrum = np.empty((g, p))  # eigenvalues of q(M)'s covariances in the Gram matrix's eigenbasis
    spectrum_sums, spectrum_logs, spectrum_gram = np.empty(g), np.empty(g), np.empty(g)
    w_precision = np.empty((k, k))
    w_logdet = np.empty(g)
    residual = np.empty((n_rows, d))  # a - E[M] phi
    summed = np.empty((n_basis, d))
    per_dim = np.empty(d)
    tau_dim = np.empty(d)
    predicted = basis @ m_mean.T  # E[M] phi for the basis rows, (B, D)
    # sum_r w_r (a_r - E[W] E[z_r]), by feature row: q(M)'s moment before the features
    latent_part = z_mean @ w_mean.T
    summed[:] = 0.0
    for r in range(n_rows):
        row = r % n_basis
        for j in range(d):
            summed[row, j] += step_weight[r] * (actions[r, j] - latent_part[r, j])
    # sum_r w_r E[z_r z_r^T]: q(W) needs it for the current q(z), and so does b' after the new one.
    latent_gram = (z_mean * step_weight[:, None]).T @ z_mean + weighted_steps * z_scale
    for sweep in range(max_sweeps):
        tau = tau_shape / tau_rate
        for j in range(d):
            tau_dim[j] = tau[group_of[j]]
        # q(M): one eigenbasis of the feature Gram matrix serves every group's covariance; the
        # moment sum_r w_r (a_r - E[W] E[z_r]) phi_r^T sums rows of equal features first.
        for m in range(g):  # with the sums over it that the ELBO and b' need
            spectrum_sums[m] = 0.0
            spectrum_logs[m] = 0.0
            spectrum_gram[m] = 0.0
            for i in range(p):
                value = 1.0 / (1.0 / sigma2 + tau[m] * gram_values[i])
                spectrum[m, i] = value
                spectrum_sums[m] += value
                spectrum_logs[m] += math.log(value)
                spectrum_gram[m] += value * gram_values[i]  # tr(Sigma^M_m C)
        rhs = m_prior / sigma2 + (summed.T @ basis) * tau_dim[:, None]
        rotated = rhs @ gram_vectors
        for j in range(d):
            for i in range(p):
                rotated[j, i] *= spectrum[group_of[j], i]
        m_mean[:] = rotated @ gram_vectors.T
        predicted = basis @ m_mean.T
        # q(W): one K x K covariance per group.
        for m in range(g):
            for i in range(k):
                for j in range(k):
                    w_precision[i, j] = tau[m] * latent_gram[i, j]
                w_precision[i, i] += alpha_shape[m] / alpha_rate[m, i]
            w_logdet[m] = _spd_inverse_logdet(w_precision, w_cov[m])
        for r in range(n_rows):
            row = r % n_basis
            for j in range(d):
                residual[r, j] = actions[r, j] - predicted[row, j]
        moment = residual.T @ (z_mean * step_weight[:, None])
        for j in range(d):
            m = group_of[j]
            for a in range(k):
                total = 0.0
                for b in range(k):
                    total += w_cov[m, a, b] * moment[j, b]
                w_mean[j, a] = tau[m] * total
        # q(z): one K x K scale for every z.
        outer, z_logdet = _update_z(residual, w_mean, w_cov, tau, group_of, sizes, z_mean, z_scale)
        # q(alpha)
        w_sq = np.zeros((g, k))
        for m in range(g):
            for i in range(k):
                w_sq[m, i] = outer[m, i, i] + sizes[m] * w_cov[m, i, i]
                alpha_rate[m, i] = b_alpha + w_sq[m, i] / 2.0
        # q(tau), from b' as vb.expected_squared_residual regroups it.
        # b' needs the misfit a - E[M] phi - E[W] E[z]; the next q(M) the same plus E[M] phi.
        latent_part = z_mean @ w_mean.T
        per_dim[:] = 0.0
        summed[:] = 0.0
        for r in range(n_rows):
            row = r % n_basis
            for j in range(d):
                misfit = residual[r, j] - latent_part[r, j]
                per_dim[j] += step_weight[r] * misfit * misfit
                summed[row, j] += step_weight[r] * (misfit + predicted[row, j])
        latent_gram = (z_mean * step_weight[:, None]).T @ z_mean + weighted_steps * z_scale
        squared_residual = np.zeros(g)
        for j in range(d):
            squared_residual[group_of[j]] += per_dim[j]
        for m in range(g):
            squared_residual[m] += weighted_steps * _frobenius(outer[m], z_scale)
            squared_residual[m] += sizes[m] * (_frobenius(w_cov[m], latent_gram) + spectrum_gram[m])
            tau_rate[m] = b_tau + squared_residual[m] / 2.0
        # The ELBO (vb.elbo, term by term).
        elbo = 0.0
        for m in range(g):
            tau_mean = tau_shape[m] / tau_rate[m]
            log_tau = shape_stats[1, 1, m] - math.log(tau_rate[m])
            elbo += (
                -sizes[m] / 2.0 * log_2pi_s
                + sizes[m] / 2.0 * weighted_steps * log_tau
                - tau_mean / 2.0 * squared_residual[m]
            )
        z_sq = 0.0
        for r in range(n_rows):
            for a in range(k):
                z_sq += step_weight[r] * z_mean[r, a] ** 2
        elbo += weighted_steps * (k / 2.0 - np.trace(z_scale) / 2.0 + z_logdet / 2.0) - z_sq / 2.0
        m_kl = np.sum((m_mean - m_prior) ** 2) / (2.0 * sigma2)
        for m in range(g):
            m_kl += 0.5 * sizes[m] * (spectrum_sums[m] / sigma2 - p + p * math.log(sigma2) - spectrum_logs[m])
        elbo -= m_kl
        for m in range(g):
            digamma_alpha, gammaln_alpha = shape_stats[0, 1, m], shape_stats[0, 2, m]
            for i in range(k):
                alpha_mean = alpha_shape[m] / alpha_rate[m, i]
                elbo += (
                    sizes[m] / 2.0 * (digamma_alpha - math.log(alpha_rate[m, i]))
                    - 0.5 * alpha_mean * w_sq[m, i]
                    - _gamma_kl(
                        alpha_shape[m], alpha_rate[m, i], digamma_alpha, gammaln_alpha,
                        a_alpha, b_alpha, gammaln_a_alpha,
                    )
                )  # fmt: skip
            elbo += sizes[m] * (-k / 2.0 * LOG_2PI + k / 2.0 * (LOG_2PI + 1.0) + w_logdet[m] / 2.0)
            digamma_tau, gammaln_tau = shape_stats[1, 1, m], shape_stats[1, 2, m]
            elbo -= _gamma_kl(
                tau_shape[m], tau_rate[m], digamma_tau, gammaln_tau, a_tau, b_tau, gammaln_a_tau
            )
        elbo_out[sweep] = elbo
        if tol >= 0.0 and sweep > 0 and elbo - elbo_out[sweep - 1] <= tol * max(1.0, abs(elbo)):
            break
    for m in range(g):  # q(M)'s covariances, needed by no update: only once, at the end
        m_cov[m] = (gram_vectors * spectrum[m]) @ gram_vectors.T
    return sweep + 1
