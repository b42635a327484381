"""The latent search shared by GrouPS and PePPEr: its memory of the exploration (W, tau and alpha
fitted to the steps of several iterations, with time or state features), and, with state features,
the controller-space fit that keeps M among the kept controllers where the features are nearly
collinear (the fit to the actions, the 0.2 behaviour, ``state_fit="actions"``, does not)."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms import vb
from groupps.algorithms.groups import profile
from groupps.algorithms.latent_search import NO_PROGRESS
from groupps.features import gaussian_time_features

from . import problems

D, H = 6, 20


PHI = np.ones((1, 1))  # one feature: a controller is a D-vector


TRUE_W = np.array([[1.0, 0.8, 0.6, 0.0, 0.0, 0.0], [0.0, 0.0, 0.3, 0.9, 1.0, 0.7]]).T  # (D, 2)


TRUE_COV = TRUE_W @ TRUE_W.T + 0.05 * np.eye(D)


def covariance_error(memory, seed, iterations=40, state_features=False):
    """Relative Frobenius error of W W^T + diag(1/tau) after telling draws of a fixed Gaussian
    (with ``state_features``, every rollout's features are told: three steps of the one feature)."""
    rng = np.random.default_rng(seed)
    # a weak prior on tau: the pooled steps count as one batch, so the prior weighs as much as ever;
    # the classic profile's weights by return and fixed scale, so that equal returns weigh the same
    opt = GrouPS(
        PHI, [list(range(D))], profile("classic"), latent_dim=2, population_size=H, keep=H, memory=memory,
        seed=seed, a_tau=1e-3, b_tau=1e-3,
    )  # fmt: skip
    chol = np.linalg.cholesky(TRUE_COV)
    for _ in range(iterations):
        k = (rng.standard_normal((H, D)) @ chol.T)[:, :, None]
        features = np.ones((H, 3, 1)) if state_features else None
        opt.tell(k, np.ones(H), features=features)  # equal returns: every draw counts the same
    fitted = opt.w @ opt.w.T + np.diag(1 / opt.tau[opt.grouping.group_of])
    return np.linalg.norm(fitted - TRUE_COV) / np.linalg.norm(TRUE_COV)


@pytest.mark.parametrize("state_features", [False, True])
def test_accumulated_steps_of_a_fixed_gaussian_converge_to_its_covariance(state_features):
    """With memory 0.05 the fit sees about 20 iterations' draws; with 1.0 only the last one's."""
    remembered = np.mean([covariance_error(0.05, seed, state_features=state_features) for seed in range(5)])
    one_batch = np.mean([covariance_error(1.0, seed, state_features=state_features) for seed in range(5)])
    assert remembered < 0.15
    assert remembered < 0.6 * one_batch


@pytest.mark.parametrize("shrink", [False, True])
@pytest.mark.parametrize("method", ["groups", "pepper"])
def test_memory_resumes_exactly_from_a_checkpoint(tmp_path, method, shrink):
    from groupps import BimanualReaching
    from groupps.algorithms.pepper import PePPEr

    task = BimanualReaching()

    def build():
        if method == "pepper":  # the same lever for PePPEr, so that comparisons stay fair
            return PePPEr(
                task.features, task.groupings["one"], weights="rank", step_size="csa", memory=0.3,
                memory_shrinkage=shrink, seed=1,
            )  # fmt: skip
        return GrouPS(
            task.features, task.groupings["four"], profile("memory"), memory_shrinkage=shrink, seed=1
        )

    straight, stopped = build(), build()
    for opt, n in ((straight, 6), (stopped, 3)):
        for _ in range(n):
            k = opt.ask()
            opt.tell(k, task.returns(k))
    assert stopped._memory.weighted_steps > 0
    stopped.save(tmp_path / "opt.ckpt")
    resumed = type(stopped).load(tmp_path / "opt.ckpt")
    for _ in range(3):
        k = resumed.ask()
        resumed.tell(k, task.returns(k))
    np.testing.assert_array_equal(resumed.w, straight.w)
    np.testing.assert_array_equal(resumed.mean, straight.mean)


def test_bad_memory_settings_are_refused():
    with pytest.raises(ValueError, match=r"memory must be None or a rate in \(0, 1\], got 0"):
        GrouPS(PHI, [[0, 1]], memory=0)
    with pytest.raises(ValueError, match="memory_shrinkage must be True or False, got 1"):
        GrouPS(PHI, [[0, 1]], memory=0.3, memory_shrinkage=1)


def test_shrinkage_without_a_memory_changes_nothing():
    """The default shrinks its memory; a user who turns the memory off need not turn that off too."""
    slope = np.random.default_rng(3).standard_normal((2, 4))
    means = []
    for shrink in (True, False):
        opt = GrouPS(gaussian_time_features(10, np.linspace(0, 11, 4), 3.0), [[0, 1]], memory=None,
                     memory_shrinkage=shrink, seed=0)  # fmt: skip
        for _ in range(5):
            k = opt.ask()
            opt.tell(k, np.exp(np.einsum("dp,hdp->h", slope, k)))
        means.append(opt.mean)
    np.testing.assert_array_equal(*means)


@pytest.mark.parametrize(
    ("method", "mirrored", "shrunk_at_most"),
    [("GrouPS", False, 3.0), ("PePPEr", False, 100.0), ("GrouPS", True, 20.0), ("PePPEr", True, 100.0)],
)
def test_under_random_selection_a_shrunk_memory_keeps_the_exploration_near_isotropic(
    method, mirrored, shrunk_at_most
):
    """Returns that ignore the controllers, D = 60, 5 time features: the plain memory's factors feed on
    their own samples and its covariance runs away from isotropic (largest eigenvalue over the
    median 68 to 111 for GrouPS, 250 to 340 for PePPEr); the shrunk memory's does not (1.0 to 1.2,
    and 21 to 50 for PePPEr, whose EM has no ARD). Mirrored, the shrinkage is weaker (9.7 to 14 for
    GrouPS, 43 to 64 for PePPEr): the effective sample count takes a pair of mirrors for two
    samples of the second moment, where they are nearly one."""
    for seed in range(2):
        levers = {**NO_PROGRESS, "mirrored": mirrored}
        plain = problems.anisotropy_under_random_selection(method, seed, memory_shrinkage=False, **levers)
        shrunk = problems.anisotropy_under_random_selection(method, seed, **levers)
        assert plain > 50 and shrunk < shrunk_at_most and shrunk < 0.3 * plain, (plain, shrunk)


@pytest.mark.parametrize(("method", "at_most"), [("GrouPS", 10.0), ("PePPEr", 100.0)])
def test_under_random_selection_the_defaults_levers_of_progress_keep_the_exploration_near_isotropic(
    method, at_most
):
    """The default adds the evolution path and the flat directions to the memory, each with the
    share the mirrored pairs' curvature earns it. Returns that carry no information earn them
    little: on seeds 0 and 1 the largest eigenvalue over the median stays at 7.3 to 9.1 for GrouPS
    and 32 to 40 for PePPEr (the moment estimate 4.6 to 7.8 and 25 to 31), below the 9.7 to 14 and
    43 to 64 of the memory's levers alone. Not on every seed: over 10 seeds the median is 20.7
    (moment 11.9, the memory alone 26.5) and seed 7 reaches 131
    (benchmarks/uninformative_returns.py). Without the pairs to measure it, the path's share is
    never earned away (``unmirrored`` keeps the levers off for that reason): the same runs
    unmirrored reach 107 to 151 and 161 to 318."""
    for seed in range(2):
        assert problems.anisotropy_under_random_selection(method, seed) < at_most


def test_a_checkpoint_of_0_3_with_the_remembered_steps_resumes_with_their_sums():
    """groupps 0.3.0 stored the steps (N, D, p) and their weights (N,); the memory is then their
    second moment in the metric C = sum_t phi_t phi_t^T / |phi_t|^2 of the time features."""
    from groupps import BimanualReaching
    from groupps.state import StateReader

    task = BimanualReaching()
    opt = GrouPS(task.features, task.groupings["four"], profile("memory"), seed=1)
    state = opt.state()
    del state["memory"]
    rng = np.random.default_rng(0)
    steps, weights = rng.standard_normal((20, *opt.shape)), rng.uniform(0.1, 1.0, 20)
    state["memory_steps"], state["memory_weights"] = steps, weights
    opt.restore_state(StateReader(state, "state"))
    phi = task.features
    metric = np.einsum("tp,tq,t->pq", phi, phi, 1 / np.einsum("tp,tp->t", phi, phi))
    expected = np.einsum("n,ndp,pq,neq->de", weights, steps, metric, steps)
    np.testing.assert_allclose(opt._memory.moment, expected, rtol=1e-10)
    assert opt._memory.weighted_steps == pytest.approx(phi.shape[0] * weights.sum())
    assert opt._memory.rate == 0.3
    no_memory = GrouPS(task.features, task.groupings["four"], profile("adaptive"), seed=1)
    with pytest.raises(ValueError, match=r"memory_weights must be empty: this optimiser has no memory"):
        no_memory.restore_state(StateReader(state, "state"))
    state["memory_steps"], state["memory_weights"] = np.zeros((0, *opt.shape)), np.zeros(0)
    no_memory.restore_state(StateReader(state, "state"))  # an 0.3 checkpoint without memory
    assert no_memory._memory is None


ROLLOUTS, STEPS, DIMS = 20, 50, 3


K_STAR = np.random.default_rng(0).standard_normal((DIMS, 3))


def planted(seed):
    """Features [x_t, c_h, 1]: c_h is constant within a rollout and nearly the same in all (like a
    goal position), so it is collinear with the bias; controllers K* + N(0, 0.3^2)."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((ROLLOUTS, STEPS, 1))
    c = np.broadcast_to(0.5 + 0.01 * rng.standard_normal((ROLLOUTS, 1, 1)), (ROLLOUTS, STEPS, 1))
    phi = np.concatenate([x, c, np.ones((ROLLOUTS, STEPS, 1))], axis=2)
    return K_STAR + 0.3 * rng.standard_normal((ROLLOUTS, DIMS, 3)), phi


def fitted_mean(state_fit, seed):
    k, phi = planted(seed)
    opt = GrouPS(
        np.ones((STEPS, 3)),
        [[0, 1, 2]],
        profile("classic"),  # weights by return, so that the equal returns weigh the same
        latent_dim=2,
        population_size=ROLLOUTS,
        keep=ROLLOUTS,
        state_fit=state_fit,
        seed=seed,
    )
    opt.tell(k, np.ones(ROLLOUTS), features=phi)
    return opt.mean, k, phi


def identifiable_error(m, phi):
    """|(M - K*)|^2 in the metric of the mean feature Gram, relative to |K*|^2 in it."""
    s = np.einsum("htp,htp->ht", phi, phi)
    gram = np.einsum("htp,htq->pq", phi / s[..., None], phi) / ROLLOUTS
    return np.trace((m - K_STAR) @ gram @ (m - K_STAR).T) / np.trace(K_STAR @ gram @ K_STAR.T)


@pytest.mark.parametrize("seed", range(5))
def test_controller_space_fit_stays_among_the_kept_controllers(seed):
    m, k, phi = fitted_mean("controllers", seed)
    kept_mean = k.mean(axis=0)
    assert np.linalg.norm(m - kept_mean) < 0.05 * np.linalg.norm(kept_mean)
    assert np.linalg.norm(m) <= np.linalg.norm(k, axis=(1, 2)).max()
    assert identifiable_error(m, phi) <= identifiable_error(kept_mean, phi) + 0.01


@pytest.mark.parametrize("seed", range(5))
def test_fit_to_the_actions_leaves_them_on_collinear_features(seed):
    """The control: the regression on the actions puts M far outside the kept controllers."""
    m, k, _ = fitted_mean("actions", seed)
    assert np.linalg.norm(m) > 2 * np.linalg.norm(k, axis=(1, 2)).max()


def test_per_rollout_features_that_are_all_the_same_give_the_shared_fit():
    k, phi = planted(0)
    weights = np.random.default_rng(1).uniform(0.5, 1.0, ROLLOUTS)
    shared = vb.GFAData.from_controllers(k, phi[0], weights, [[0, 1, 2]])
    per_rollout = vb.GFAData.from_controllers(k, np.broadcast_to(phi[0], phi.shape), weights, [[0, 1, 2]])
    np.testing.assert_allclose(per_rollout.feature_gram, shared.feature_gram, rtol=1e-12)
    # the virtual steps may differ by signs and rotations; the statistics of the fit may not
    for statistic in ("ntd,nte->nde", "ntd,ntp->ndp"):
        operand = "actions" if statistic.endswith("nde") else "features"
        np.testing.assert_allclose(
            np.einsum(statistic, per_rollout.actions, getattr(per_rollout, operand)),
            np.einsum(statistic, shared.actions, getattr(shared, operand)),
            rtol=1e-9,
            atol=1e-9,
        )
    assert per_rollout.log_2pi_s == pytest.approx(shared.log_2pi_s, rel=1e-12)


def test_unknown_state_fit_is_refused():
    with pytest.raises(ValueError, match="state_fit must be 'controllers' or 'actions'"):
        GrouPS(np.ones((STEPS, 3)), [[0, 1, 2]], state_fit="states")


@pytest.mark.parametrize("per_rollout", [False, True])
def test_other_controllers_on_the_same_virtual_steps_are_the_data_from_controllers_builds(per_rollout):
    """The memory's steps reuse the update's virtual steps: bit for bit what from_controllers gives."""
    k, phi = planted(0)
    features = phi if per_rollout else phi[0]
    weights = np.random.default_rng(1).uniform(0.5, 1.0, ROLLOUTS)
    data = vb.GFAData.from_controllers(k, features, weights, [[0, 1], [2]])
    steps = k - k.mean(axis=0)
    reused, built = (
        data.with_controllers(steps),
        vb.GFAData.from_controllers(steps, features, weights, [[0, 1], [2]]),
    )
    for name in ("actions", "flat_actions", "features", "step_weight", "feature_gram", "virtual_steps"):
        np.testing.assert_array_equal(getattr(reused, name), getattr(built, name))
    assert (reused.weighted_steps, reused.log_2pi_s) == (built.weighted_steps, built.log_2pi_s)
    with pytest.raises(ValueError, match=r"controllers must have shape \(20, 3, 3\)"):
        data.with_controllers(steps[:, :2])
    on_actions = vb.GFAData.build(np.einsum("hdp,htp->htd", k, phi), phi, weights, [[0, 1], [2]])
    with pytest.raises(ValueError, match=r"only data built by GFAData\.from_controllers"):
        on_actions.with_controllers(steps)


def test_the_exploration_covariance_is_that_of_the_asked_steps():
    """By Monte Carlo over many asks at unit scale (no step-size control): the columns of K - M
    have the covariance ``W W^T + diag(1 / tau)`` the property gives."""
    config = profile("default").replace(step_size="none", mirrored=False, population_size=4000)
    opt = GrouPS(np.ones((1, 3)), [[0, 1], [2, 3, 4, 5]], config, seed=4)
    opt.w = np.random.default_rng(1).standard_normal((D, opt.latent_dim))
    opt.tau = np.array([2.0, 0.5])
    columns = np.concatenate(list((opt.ask() - opt.mean).transpose(0, 2, 1)))  # (H p, D)
    sampled = columns.T @ columns / columns.shape[0]
    expected = opt.exploration_covariance
    np.testing.assert_allclose(sampled, expected, atol=0.06 * np.abs(expected).max())
    np.testing.assert_allclose(np.diag(expected) - np.sum(opt.w**2, axis=1), [0.5, 0.5, 2, 2, 2, 2])
