"""The VB updates against independent computations: coordinate-wise optimality of every update,
Monte Carlo estimates of the expectations, and recovery of a planted group-sparse model."""

from dataclasses import replace

import numpy as np
import pytest

from groupps.algorithms import vb
from groupps.features import gaussian_time_features

GROUPINGS = {
    "one": [list(range(7))],
    "three": [[0, 1, 2], [3, 4], [5, 6]],
    "scattered": [[0, 5], [1, 3, 6], [2, 4]],
}


def make_problem(groups, seed=0, shared_features=True, k=3):
    rng = np.random.default_rng(seed)
    n, t, d = 9, 12, 7
    phi = gaussian_time_features(t, np.linspace(-1, 13, 5), 2.5)
    if not shared_features:
        phi = phi[None] * rng.uniform(0.5, 1.5, size=(n, t, 1)) + 0.05 * rng.random((n, t, 5))
    actions = rng.standard_normal((n, t, d)) + np.linspace(-2, 2, d)
    weights = rng.uniform(0.05, 2.0, size=n)
    data = vb.GFAData.build(actions, phi, weights, groups)
    priors = vb.Priors(
        rng.standard_normal((d, 5)), sigma2=3.0, a_alpha=1.5, b_alpha=0.7, a_tau=2.0, b_tau=3.0
    )
    g = len(groups)
    post = vb.initial_posterior(
        data, priors.m_prior, rng.standard_normal((d, k)), np.full(g, 0.8), np.ones((g, k)), priors
    )
    return data, priors, vb.sweep(post, data, priors)


@pytest.mark.parametrize("grouping", GROUPINGS)
@pytest.mark.parametrize("shared_features", [True, False])
def test_elbo_never_decreases_over_single_updates(grouping, shared_features):
    data, priors, post = make_problem(GROUPINGS[grouping], shared_features=shared_features)
    previous = vb.elbo(post, data, priors)
    for _ in range(15):
        for update in vb.UPDATES:
            post = update(post, data, priors)
            current = vb.elbo(post, data, priors)
            assert current >= previous - 1e-9 * abs(previous), update.__name__
            previous = current


def _perturbations(post, rng, eps):
    """Small perturbations of each factor's parameters, keyed by the update that owns them."""

    def spd_scaled(cov, factor):
        return cov * factor

    def sym_noise(cov):
        a = rng.standard_normal(cov.shape)
        return cov + eps * (a + np.swapaxes(a, -1, -2)) * np.abs(cov).max()

    return {
        "update_m": [
            replace(post, m_mean=post.m_mean + eps * rng.standard_normal(post.m_mean.shape)),
            replace(post, m_cov=spd_scaled(post.m_cov, 1 + 10 * eps)),
            replace(post, m_cov=spd_scaled(post.m_cov, 1 - 10 * eps)),
            replace(post, m_cov=sym_noise(post.m_cov)),
        ],
        "update_w": [
            replace(post, w_mean=post.w_mean + eps * rng.standard_normal(post.w_mean.shape)),
            replace(post, w_cov=spd_scaled(post.w_cov, 1 + 10 * eps)),
            replace(post, w_cov=sym_noise(post.w_cov)),
        ],
        "update_z": [
            replace(post, z_mean=post.z_mean + eps * rng.standard_normal(post.z_mean.shape)),
            replace(post, z_scale=spd_scaled(post.z_scale, 1 - 10 * eps)),
            replace(post, z_scale=sym_noise(post.z_scale)),
        ],
        "update_alpha": [
            replace(post, alpha_rate=post.alpha_rate * (1 + 10 * eps)),
            replace(post, alpha_rate=post.alpha_rate * (1 - 10 * eps)),
            replace(post, alpha_shape=post.alpha_shape * (1 + 10 * eps)),
        ],
        "update_tau": [
            replace(post, tau_rate=post.tau_rate * (1 + 10 * eps)),
            replace(post, tau_rate=post.tau_rate * (1 - 10 * eps)),
            replace(post, tau_shape=post.tau_shape * (1 - 10 * eps)),
        ],
    }


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_perturbing_a_factor_after_its_update_does_not_raise_the_elbo(grouping):
    data, priors, post = make_problem(GROUPINGS[grouping], seed=3)
    post = vb.sweep(post, data, priors)
    rng = np.random.default_rng(7)
    for update in vb.UPDATES:
        post = update(post, data, priors)
        best = vb.elbo(post, data, priors)
        for perturbed in _perturbations(post, rng, 1e-3)[update.__name__]:
            assert vb.elbo(perturbed, data, priors) < best, update.__name__


def test_perturbation_test_detects_a_non_optimal_factor():
    """The check above can fail: a posterior whose M is off its optimum is improved by moving it."""
    data, priors, post = make_problem(GROUPINGS["three"], seed=3)
    post = vb.update_m(post, data, priors)
    shifted = replace(post, m_mean=post.m_mean + 0.5)
    assert vb.elbo(vb.update_m(shifted, data, priors), data, priors) > vb.elbo(shifted, data, priors)


def _sample_squared_residual(post, data, rng, draws):
    """Monte Carlo of sum_h omega_h sum_t ||a - W z - M phi||^2 / s per group, under q."""
    group_of = data.grouping.group_of
    s = np.einsum("ntp,ntp->nt", data.features, data.features)
    chol_m = np.linalg.cholesky(post.m_cov)[group_of]  # (D, p, p)
    chol_w = np.linalg.cholesky(post.w_cov)[group_of]
    chol_z = np.linalg.cholesky(post.z_scale)
    totals = np.zeros((draws, data.grouping.n_groups))
    for i in range(draws):
        m = post.m_mean + np.einsum("dpq,dq->dp", chol_m, rng.standard_normal(post.m_mean.shape))
        w = post.w_mean + np.einsum("dkl,dl->dk", chol_w, rng.standard_normal(post.w_mean.shape))
        z = post.z_mean + np.sqrt(s)[..., None] * (rng.standard_normal(post.z_mean.shape) @ chol_z.T)
        misfit = data.actions - np.einsum("ntk,dk->ntd", z, w) - np.einsum("ntp,dp->ntd", data.features, m)
        per_dim = np.einsum("nt,ntd->d", data.step_weight, misfit**2)
        totals[i] = data.group_sum(per_dim)
    return totals


@pytest.mark.parametrize("grouping", ["one", "scattered"])
def test_expected_squared_residual_matches_monte_carlo(grouping):
    data, priors, post = make_problem(GROUPINGS[grouping], seed=5, shared_features=False)
    post = vb.sweep(post, data, priors)
    samples = _sample_squared_residual(post, data, np.random.default_rng(0), draws=4000)
    estimate = samples.mean(axis=0)
    stderr = samples.std(axis=0) / np.sqrt(samples.shape[0])
    exact = vb.expected_squared_residual(post, data)
    np.testing.assert_array_less(np.abs(exact - estimate), 4 * stderr)


def test_regrouped_squared_residual_equals_the_papers_expansion():
    """Eq. 26 as the paper expands it, computed term by term, equals the regrouped form."""
    data, priors, post = make_problem(GROUPINGS["three"], seed=2, shared_features=False)
    post = vb.sweep(post, data, priors)
    s = np.einsum("ntp,ntp->nt", data.features, data.features)
    r = data.actions - np.einsum("ntp,dp->ntd", data.features, post.m_mean)
    expected = []
    for m, group in enumerate(data.grouping.groups):
        idx = list(group)
        wm = post.w_mean[idx]
        eww = wm.T @ wm + len(idx) * post.w_cov[m]
        ezz = np.einsum("ntk,ntl->ntkl", post.z_mean, post.z_mean) + s[..., None, None] * post.z_scale
        term = (
            np.sum(r[..., idx] ** 2, -1)
            - 2 * np.einsum("ntd,dk,ntk->nt", r[..., idx], wm, post.z_mean)
            + np.einsum("kl,ntlk->nt", eww, ezz)
            + len(idx) * np.einsum("ntp,pq,ntq->nt", data.features, post.m_cov[m], data.features)
        )
        expected.append(np.sum(data.weights[:, None] * term / s))
    np.testing.assert_allclose(vb.expected_squared_residual(post, data), expected, rtol=1e-10)


def test_gamma_kl_matches_monte_carlo():
    from scipy import stats

    rng = np.random.default_rng(1)
    shape, rate, prior_shape, prior_rate = 3.5, 2.0, 1.2, 0.6
    x = rng.gamma(shape, 1 / rate, size=400_000)
    log_ratio = stats.gamma.logpdf(x, shape, scale=1 / rate) - stats.gamma.logpdf(
        x, prior_shape, scale=1 / prior_rate
    )
    stderr = log_ratio.std() / np.sqrt(x.size)
    assert abs(vb.gamma_kl(shape, rate, prior_shape, prior_rate) - log_ratio.mean()) < 4 * stderr


def test_recovers_which_factors_are_active_in_which_groups():
    """Data from a W with a factor shared by groups 0 and 1, one specific to group 2 and one shared by
    all (60 rollouts of 10 steps, noise as strong as a factor); the fit with K = 6 keeps three factors.

    With the rotation step (the default) every seed converges within 200 sweeps, where without it two
    of these six still carried a split factor after 2000. Two seeds (1 and 3) converge to a local
    optimum that mixes the two shared factors (a piece of 0.12 to 0.14 of the largest scale in the
    wrong group; the same after 2000 sweeps at tol 1e-8), so the check is 4 of 6."""
    groups = [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10, 11]]
    true_patterns = [(1, 1, 0), (0, 0, 1), (1, 1, 1)]
    n, t = 60, 10
    phi = gaussian_time_features(t, np.linspace(0, 11, 4), 2.0)
    s = np.einsum("tp,tp->t", phi, phi)
    recovered = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        w_true = np.zeros((12, 3))
        for k, pattern in enumerate(true_patterns):
            for m, active in enumerate(pattern):
                if active:
                    w_true[groups[m], k] = rng.choice([-1, 1], size=4) * rng.uniform(1.0, 2.0, size=4)
        z = rng.standard_normal((n, t, 3)) * np.sqrt(s)[:, None]
        m_true = rng.standard_normal((12, 4))
        actions = z @ w_true.T + phi @ m_true.T + np.sqrt(s)[:, None] * rng.standard_normal((n, t, 12))
        post = vb.fit_group_factor_analysis(
            actions, phi, np.ones(n), groups, latent_dim=6, a_alpha=1e-3, b_alpha=1e-3, max_sweeps=200
        )
        assert post.converged
        assert np.all(np.diff(post.elbo) >= -1e-9 * np.abs(post.elbo[1:]))
        scale = post.alpha_mean**-0.5  # (G, K): prior std of W's entries in group m, factor k
        active = scale > 0.1 * scale.max()
        recovered += sorted(tuple(int(a) for a in col) for col in active.T if col.any()) == sorted(
            true_patterns
        )
    assert recovered >= 4


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(actions=np.zeros((4, 5))), "actions must have shape"),
        (dict(features=np.ones((6, 3))), "features have 6 steps"),
        (dict(weights=np.ones(3)), "weights must have shape"),
        (dict(weights=-np.ones(4)), "weights must be finite, non-negative"),
        (dict(groups=[[0, 1], [1, 2]]), "action index 1 is in group 0 and in group 1"),
        (dict(groups=[[0, 1]]), "partitions 2 action dimensions, but the actions have 3"),
        (dict(groups=[[0, 1, 2], []]), "group 1 is empty"),
        (dict(groups=[[0, 1], [3]]), "missing \\[2\\], out of range \\[3\\]"),
        (dict(latent_dim=0), "latent_dim must be an integer >= 1"),
        (dict(actions=np.full((4, 5, 3), np.nan)), "actions contain non-finite"),
    ],
)
def test_bad_input_names_the_problem(kwargs, message):
    args = dict(actions=np.zeros((4, 5, 3)), features=np.ones((5, 3)), weights=np.ones(4), groups=[[0, 1, 2]])
    args.update(kwargs)
    latent_dim = args.pop("latent_dim", 2)
    with pytest.raises(ValueError, match=message):
        vb.fit_group_factor_analysis(**args, latent_dim=latent_dim)
