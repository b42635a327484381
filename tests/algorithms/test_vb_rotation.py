"""The rotation step: its bound against finite differences and an independent optimiser, its effect on
the ELBO and the likelihood, the compiled form against the NumPy form, and planted problems where it
prunes surplus factors and separates group-specific ones."""

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize

from groupps.algorithms import vb, vb_kernel

from .test_vb import GROUPINGS, make_problem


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
        vb._expected_wtw(post, data),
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
