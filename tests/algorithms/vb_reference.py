"""A straightforward implementation of one VB sweep, written from groups-update-equations.md with
explicit loops over groups, rows, rollouts and steps: slow, independent of ``groupps.algorithms.vb``'s
vectorised forms, and the yardstick they are tested against."""

import numpy as np


def sweep(a, phi, omega, groups, prior, q):
    """One sweep M, W, z, alpha, tau. ``a`` (N, T, D), ``phi`` (N, T, p), ``omega`` (N,), ``groups``
    lists of indices, ``prior`` dict, ``q`` dict of the posterior's arrays; returns a new dict."""
    q = {k: np.array(v, dtype=float) for k, v in q.items()}
    n_roll, n_steps, _ = a.shape
    p, k = phi.shape[2], q["w_mean"].shape[1]
    s = np.array([[phi[n, t] @ phi[n, t] for t in range(n_steps)] for n in range(n_roll)])
    steps = [(n, t) for n in range(n_roll) for t in range(n_steps)]

    def etau():
        return q["tau_shape"] / q["tau_rate"]

    # q(M)
    for m, group in enumerate(groups):
        precision = np.eye(p) / prior["sigma2"]
        for n, t in steps:
            precision += etau()[m] * omega[n] * np.outer(phi[n, t], phi[n, t]) / s[n, t]
        cov = np.linalg.inv(precision)
        q["m_cov"][m] = cov
        for j in group:
            rhs = prior["m_prior"][j] / prior["sigma2"]
            for n, t in steps:
                rhs = (
                    rhs
                    + etau()[m]
                    * omega[n]
                    * phi[n, t]
                    * (a[n, t, j] - q["w_mean"][j] @ q["z_mean"][n, t])
                    / s[n, t]
                )
            q["m_mean"][j] = cov @ rhs
    # q(W)
    for m, group in enumerate(groups):
        precision = np.diag(q["alpha_shape"][m] / q["alpha_rate"][m])
        for n, t in steps:
            ezz = np.outer(q["z_mean"][n, t], q["z_mean"][n, t]) + s[n, t] * q["z_scale"]
            precision = precision + etau()[m] * omega[n] * ezz / s[n, t]
        cov = np.linalg.inv(precision)
        q["w_cov"][m] = cov
        for j in group:
            rhs = np.zeros(k)
            for n, t in steps:
                rhs += (
                    etau()[m]
                    * omega[n]
                    * q["z_mean"][n, t]
                    * (a[n, t, j] - q["m_mean"][j] @ phi[n, t])
                    / s[n, t]
                )
            q["w_mean"][j] = cov @ rhs
    # q(z)
    precision = np.eye(k)
    for m, group in enumerate(groups):
        wm = q["w_mean"][group]
        precision += etau()[m] * (wm.T @ wm + len(group) * q["w_cov"][m])
    scale = np.linalg.inv(precision)
    q["z_scale"] = scale
    for n, t in steps:
        total = np.zeros(k)
        for m, group in enumerate(groups):
            r = a[n, t, group] - q["m_mean"][group] @ phi[n, t]
            total += etau()[m] * q["w_mean"][group].T @ r
        q["z_mean"][n, t] = scale @ total
    # q(alpha)
    for m, group in enumerate(groups):
        q["alpha_shape"][m] = prior["a_alpha"] + len(group) / 2
        for kk in range(k):
            sq = sum(q["w_mean"][j, kk] ** 2 + q["w_cov"][m][kk, kk] for j in group)
            q["alpha_rate"][m, kk] = prior["b_alpha"] + sq / 2
    # q(tau), with the paper's expansion of E||a - W z - M phi||^2 (Eq. 26)
    for m, group in enumerate(groups):
        b = 0.0
        wm = q["w_mean"][group]
        eww = wm.T @ wm + len(group) * q["w_cov"][m]
        for n, t in steps:
            r = a[n, t, group] - q["m_mean"][group] @ phi[n, t]
            ezz = np.outer(q["z_mean"][n, t], q["z_mean"][n, t]) + s[n, t] * q["z_scale"]
            e = r @ r - 2 * r @ wm @ q["z_mean"][n, t] + np.trace(eww @ ezz)
            e += len(group) * phi[n, t] @ q["m_cov"][m] @ phi[n, t]
            b += omega[n] * e / s[n, t]
        q["tau_shape"][m] = prior["a_tau"] + len(group) * n_steps * omega.sum() / 2
        q["tau_rate"][m] = prior["b_tau"] + b / 2
    return q
