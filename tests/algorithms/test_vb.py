"""The VB updates against independent computations: coordinate-wise optimality of every update,
Monte Carlo estimates of the expectations, and recovery of a planted group-sparse model.

The rotation step: its bound against finite differences and an independent optimiser, its effect on
the ELBO and the likelihood, the compiled form against the NumPy form, and planted problems where it
prunes surplus factors and separates group-specific ones.

The log-linear ARD of the paper's Eq. 11: its objective and update against hand-built cases, the
penalised bound over its sweeps, the rotation with alpha held fixed, and a planted low-rank problem."""

import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from groupps.algorithms import vb, vb_kernel, vb_model
from groupps.features import gaussian_time_features

from .vb_problems import GROUPINGS, make_problem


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


def _before_rotation(grouping, seed=0, shared_features=True, k=3):
    """A posterior right after q(z)'s update, where the rotation step runs."""
    data, priors, post = make_problem(GROUPINGS[grouping], seed=seed, shared_features=shared_features, k=k)
    for update in (vb.update_m, vb.update_w, vb.update_z):
        post = update(post, data, priors)
    return data, priors, post


def _random_rotation(k, seed):
    return np.eye(k) + 0.3 * np.random.default_rng(seed).standard_normal((k, k))


def _bound_case(grouping, seed):
    """A posterior before rotation, the arguments of its rotation bound and a random R."""
    data, priors, post = _before_rotation(grouping)
    return data, priors, post, _bound_arguments(post, data, priors), _random_rotation(post.latent_dim, seed)


def _bound_arguments(post, data, priors):
    return (
        vb.latent_gram(post, data),
        data.weighted_steps,
        vb_model._expected_wtw(post, data),
        data.grouping.sizes.astype(np.float64),
        priors.a_alpha,
        priors.b_alpha,
    )


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_rotation_bound_gradient_matches_finite_differences(grouping):
    data, priors, post = _before_rotation(grouping)
    args = _bound_arguments(post, data, priors)
    k = post.latent_dim
    for seed in range(3):
        r = _random_rotation(k, seed)
        _, gradient = vb.rotation_bound(r, *args)
        numeric = np.zeros((k, k))
        for i in range(k):
            for j in range(k):
                step = np.zeros((k, k))
                step[i, j] = 1e-6
                numeric[i, j] = (
                    vb.rotation_bound(r + step, *args)[0] - vb.rotation_bound(r - step, *args)[0]
                ) / 2e-6
        np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-6 * np.abs(gradient).max())


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_rotation_bound_is_the_elbo_with_the_optimal_alpha(grouping):
    """f(R) - f(I) equals the change of the ELBO when W, z are rotated by R and q(alpha) re-updated."""
    data, priors, post, args, r = _bound_case(grouping, 2)
    k = post.latent_dim
    rotated = vb.apply_rotation(post, r)
    elbo_change = vb.elbo(vb.update_alpha(rotated, data, priors), data, priors) - vb.elbo(
        vb.update_alpha(post, data, priors), data, priors
    )
    bound_change = vb.rotation_bound(r, *args)[0] - vb.rotation_bound(np.eye(k), *args)[0]
    np.testing.assert_allclose(elbo_change, bound_change, rtol=1e-8)


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_compiled_rotation_bound_equals_the_numpy_form(grouping):
    _, _, post, args, r = _bound_case(grouping, 3)
    k = post.latent_dim
    value, gradient = vb.rotation_bound(r, *args)
    compiled_gradient = np.empty((k, k))
    compiled_value = vb_kernel._rotation_bound(r, (*args, np.empty((0, 0))), compiled_gradient)
    np.testing.assert_allclose(compiled_value, value, rtol=1e-12)
    np.testing.assert_allclose(compiled_gradient, gradient, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_optimal_rotation_reaches_the_optimum_scipy_finds(grouping):
    """The compiled BFGS against scipy's L-BFGS-B run to convergence, on the same bound."""
    data, priors, post = _before_rotation(grouping, k=4)
    args = _bound_arguments(post, data, priors)
    k = post.latent_dim

    def negative(flat):
        value, gradient = vb.rotation_bound(flat.reshape(k, k), *args)
        return -value, -gradient.ravel()

    reference = -minimize(
        negative, np.eye(k).ravel(), jac=True, method="L-BFGS-B", options={"maxiter": 5000}
    ).fun
    start = vb.rotation_bound(np.eye(k), *args)[0]
    converged = vb.rotation_bound(vb.optimal_rotation(post, data, priors, max_steps=500), *args)[0]
    np.testing.assert_allclose(converged, reference, rtol=1e-8)
    in_sweeps = vb.rotation_bound(vb.optimal_rotation(post, data, priors), *args)[0]  # 50 steps at most
    assert in_sweeps - start > 0.999 * (reference - start)


@pytest.mark.parametrize("grouping", GROUPINGS)
@pytest.mark.parametrize("shared_features", [True, False])
def test_rotation_never_lowers_the_elbo_and_keeps_the_likelihood(grouping, shared_features):
    data, priors, post = _before_rotation(grouping, shared_features=shared_features)
    rotated = vb.rotate(post, data, priors)
    before = vb.elbo(vb.update_alpha(post, data, priors), data, priors)
    after = vb.elbo(vb.update_alpha(rotated, data, priors), data, priors)
    assert after > before
    np.testing.assert_allclose(
        vb.expected_squared_residual(rotated, data), vb.expected_squared_residual(post, data), rtol=1e-9
    )
    np.testing.assert_allclose(rotated.z_mean @ rotated.w_mean.T, post.z_mean @ post.w_mean.T, rtol=1e-9)


@pytest.mark.parametrize("grouping", GROUPINGS)
def test_elbo_never_decreases_over_rotated_sweeps(grouping):
    data, priors, post = make_problem(GROUPINGS[grouping])
    previous = vb.elbo(post, data, priors)
    for _ in range(15):
        post = vb.sweep(post, data, priors, rotation=True)
        current = vb.elbo(post, data, priors)
        assert current >= previous - 1e-9 * abs(previous)
        previous = current


@pytest.mark.parametrize("grouping", GROUPINGS)
@pytest.mark.parametrize("shared_features", [True, False])
def test_compiled_fit_with_rotation_equals_the_numpy_sweeps(grouping, shared_features):
    data, priors, start = make_problem(GROUPINGS[grouping], seed=5, shared_features=shared_features)
    fit = vb.fit_posterior(start, data, priors, max_sweeps=8, tol=None, rotation=True)
    post, history = start, []
    for _ in range(8):
        post = vb.sweep(post, data, priors, rotation=True)
        history.append(vb.elbo(post, data, priors))
    np.testing.assert_allclose(fit.elbo, history, rtol=1e-10)
    for name in ("m_mean", "w_mean", "w_cov", "z_mean", "z_scale", "alpha_rate", "tau_rate"):
        np.testing.assert_allclose(
            getattr(fit, name), getattr(post, name), rtol=1e-9, atol=1e-11, err_msg=name
        )


def planted(seed, *, group_specific, n=4000, d=12, noise=0.1):
    """Actions (n, 1, d) from 3 factors in one group, or (``group_specific``) one factor in each of
    two groups of 6; W has N(0, 1) entries."""
    rng = np.random.default_rng(seed)
    if group_specific:
        w = np.zeros((d, 2))
        w[: d // 2, 0] = rng.standard_normal(d // 2)
        w[d // 2 :, 1] = rng.standard_normal(d // 2)
        groups = [list(range(d // 2)), list(range(d // 2, d))]
    else:
        w = rng.standard_normal((d, 3))
        groups = [list(range(d))]
    actions = rng.standard_normal((n, w.shape[1])) @ w.T + noise * rng.standard_normal((n, d))
    return actions[:, None, :], groups


def _planted_fit(seed, group_specific, latent_dim, rotation):
    actions, groups = planted(seed, group_specific=group_specific)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vb.ConvergenceWarning)  # without rotation it does not converge
        post = vb.fit_group_factor_analysis(
            actions, np.ones((1, 1)), np.ones(len(actions)), groups, latent_dim=latent_dim,
            a_alpha=1e-3, b_alpha=1e-3, max_sweeps=100, rotation=rotation, seed=seed,
        )  # fmt: skip
    scale = post.alpha_mean**-0.5
    return post, scale >= 0.1 * scale.max()


@pytest.mark.parametrize("rotation", [True, False])
def test_surplus_factors_are_pruned_to_the_true_number(rotation):
    """K = 8 for 3 true factors, 100 sweeps at most: with the rotation all 10 seeds keep exactly 3
    factors (the others at about 0.01 of the largest scale) and the noise is right; without it none
    (the control that this test can fail)."""
    pruned = 0
    for seed in range(10):
        post, active = _planted_fit(seed, False, 8, rotation)
        pruned += int(active.sum() == 3)
        np.testing.assert_allclose(post.tau_mean**-0.5, 0.1, rtol=0.03)
    assert pruned == 10 if rotation else pruned == 0


@pytest.mark.parametrize("rotation", [True, False])
def test_group_specific_factors_are_recovered(rotation):
    """Two groups of 6, one factor in each, K = 4: with the rotation every seed finds one factor per
    group and nothing else, and each group's noise; without it none."""
    recovered = 0
    for seed in range(10):
        post, active = _planted_fit(seed, True, 4, rotation)
        patterns = sorted(tuple(int(m) for m in np.flatnonzero(col)) for col in active.T if col.any())
        recovered += int(patterns == [(0,), (1,)])
        np.testing.assert_allclose(post.tau_mean**-0.5, [0.1, 0.1], rtol=0.03)
    assert recovered == 10 if rotation else recovered == 0


def test_convergence_stop_fires_and_a_warning_says_when_it_does_not():
    actions, groups = planted(0, group_specific=True)
    args = (actions, np.ones((1, 1)), np.ones(len(actions)), groups)
    post = vb.fit_group_factor_analysis(*args, latent_dim=4, a_alpha=1e-3, b_alpha=1e-3)
    assert post.converged and post.sweeps < 50
    with pytest.warns(vb.ConvergenceWarning, match="did not converge in max_sweeps=3"):
        post = vb.fit_group_factor_analysis(*args, latent_dim=4, max_sweeps=3)
    assert not post.converged and post.sweeps == 3


def _low_rank_priors(priors, rank=1, strength=0.1):
    return vb.replace(priors, ard_rank=rank, ard_strength=strength)


def test_objective_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    log_alpha, w_sq, sizes = rng.standard_normal((3, 4)), rng.uniform(0.1, 2, (3, 4)), np.array([2.0, 3, 1])
    _, gradient = vb.low_rank_ard_objective(log_alpha, w_sq, sizes)
    numeric = np.zeros_like(log_alpha)
    for index in np.ndindex(log_alpha.shape):
        step = np.zeros_like(log_alpha)
        step[index] = 1e-6
        plus = vb.low_rank_ard_objective(log_alpha + step, w_sq, sizes)[0]
        numeric[index] = (plus - vb.low_rank_ard_objective(log_alpha - step, w_sq, sizes)[0]) / 2e-6
    np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-9)


def test_update_recovers_a_rank_one_log_alpha_from_exact_moments():
    """With E|w_k^(m)|^2 = D_m / alpha*_mk for a rank-one log alpha* plus offsets, the free optimum is
    alpha* itself, so a weak penalty must recover it."""
    data, priors, post = make_problem(GROUPINGS["three"], k=4)
    rng = np.random.default_rng(1)
    true = np.outer(rng.standard_normal(3), rng.standard_normal(4)) + rng.standard_normal(3)[:, None]
    # a posterior whose group sums of E[W]^2 + D_m diag(Sigma^W) are D_m exp(-true): rows of E[W]
    # spread the sum evenly, covariances zero
    w = np.sqrt(np.exp(-true)[data.grouping.group_of])
    post = vb.replace(post, w_mean=w, w_cov=np.zeros_like(post.w_cov))
    fitted = vb.update_alpha(post, data, _low_rank_priors(priors, rank=1, strength=1e-8))
    np.testing.assert_allclose(fitted.ard.log_alpha, true, atol=1e-4)
    np.testing.assert_allclose(fitted.alpha_mean, np.exp(true), rtol=1e-4)


@pytest.mark.parametrize("grouping", GROUPINGS)
@pytest.mark.parametrize("rotation", [False, True])
def test_penalised_bound_never_decreases_over_low_rank_sweeps(grouping, rotation):
    data, priors, post = make_problem(GROUPINGS[grouping], k=4)
    priors = _low_rank_priors(priors, rank=1)
    post = vb.sweep(post, data, priors)  # alpha now from the low-rank model
    previous = vb.elbo(post, data, priors)
    for _ in range(10):
        for update in vb.UPDATES:
            if rotation and update is vb.update_alpha:
                post = vb.rotate(post, data, priors)
                current = vb.elbo(post, data, priors)
                assert current >= previous - 1e-9 * abs(previous), "rotation"
                previous = current
            post = update(post, data, priors)
            current = vb.elbo(post, data, priors)
            assert current >= previous - 1e-9 * abs(previous), update.__name__
            previous = current


def test_rotation_bound_with_fixed_alpha_is_the_elbo_change():
    data, priors, post = make_problem(GROUPINGS["three"], k=3)
    priors = _low_rank_priors(priors, rank=1)
    post = vb.update_z(
        vb.update_w(vb.update_m(vb.sweep(post, data, priors), data, priors), data, priors), data, priors
    )
    args = (
        vb.latent_gram(post, data),
        data.weighted_steps,
        vb_model._expected_wtw(post, data),
        data.grouping.sizes.astype(float),
        priors.a_alpha,
        priors.b_alpha,
        post.alpha_mean,
    )
    r = np.eye(3) + 0.3 * np.random.default_rng(4).standard_normal((3, 3))
    change = vb.elbo(vb.apply_rotation(post, r), data, priors) - vb.elbo(post, data, priors)
    np.testing.assert_allclose(
        change, vb.rotation_bound(r, *args)[0] - vb.rotation_bound(np.eye(3), *args)[0]
    )
    _, gradient = vb.rotation_bound(r, *args)
    numeric = np.zeros((3, 3))
    for index in np.ndindex(3, 3):
        step = np.zeros((3, 3))
        step[index] = 1e-6
        numeric[index] = (
            vb.rotation_bound(r + step, *args)[0] - vb.rotation_bound(r - step, *args)[0]
        ) / 2e-6
    np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-6 * np.abs(gradient).max())


@pytest.mark.parametrize("rank", [1, None])
def test_planted_low_rank_activity_is_recovered(rank):
    """Six groups of two dimensions in two families (groups 0-2 use factors 0 and 1, groups 3-5
    factors 2 and 3): log alpha is block-structured, rank one plus offsets. With the rotation, the
    rank-1 ARD finds exactly that activity in all 5 seeds; the Gamma ARD, which sees each group's two
    dimensions alone, drops a factor from a group in 3 of them (the control)."""
    groups = [[2 * m, 2 * m + 1] for m in range(6)]
    recovered = 0
    for seed in range(5):
        rng = np.random.default_rng(seed)
        w = np.zeros((12, 4))
        w[:6, :2] = rng.standard_normal((6, 2))
        w[6:, 2:] = rng.standard_normal((6, 2))
        actions = rng.standard_normal((2000, 4)) @ w.T + 0.1 * rng.standard_normal((2000, 12))
        with warnings.catch_warnings():
            # pruned factors' offsets keep growing: 2 of the 5 low-rank fits run all 200 sweeps
            warnings.simplefilter("ignore", vb.ConvergenceWarning)
            post = vb.fit_group_factor_analysis(
                actions[:, None], np.ones((1, 1)), np.ones(2000), groups, latent_dim=6,
                a_alpha=1e-3, b_alpha=1e-3, ard_rank=rank, max_sweeps=200, seed=seed,
            )  # fmt: skip
        scale = post.alpha_mean**-0.5
        active = scale >= 0.1 * scale.max()
        patterns = sorted(tuple(int(m) for m in np.flatnonzero(col)) for col in active.T if col.any())
        recovered += patterns == [(0, 1, 2)] * 2 + [(3, 4, 5)] * 2
    assert recovered == 5 if rank else recovered == 2


def test_bad_low_rank_settings_are_refused():
    with pytest.raises(ValueError, match="ard_rank must be None or an integer >= 1"):
        vb.Priors(np.zeros((2, 1)), **vb.PAPER_PRIORS, ard_rank=0)
    with pytest.raises(ValueError, match="ard_strength must be finite and > 0"):
        vb.Priors(np.zeros((2, 1)), **vb.PAPER_PRIORS, ard_rank=1, ard_strength=-1.0)
