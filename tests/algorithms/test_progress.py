"""The levers that let the latent space learn the direction of progress: the evolution path and
its share of the memory against a computation by hand, the mean's start against the fit's fixed
point, and the settings refused by name."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms import vb
from groupps.algorithms.groups import profile
from groupps.algorithms.step_size import effective_sample_size
from groupps.grouping import Grouping
from groupps.weighting import best_rollouts

RNG = np.random.default_rng(11)
PHI = np.linalg.qr(RNG.standard_normal((12, 4)))[0] * np.sqrt(12) + 0.1  # (T, p), not orthonormal
SLOPE = RNG.standard_normal((5, 4))
GROUPS = [[0, 1, 2], [3, 4]]


def told(opt, iterations):
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, np.exp(np.einsum("dp,hdp->h", SLOPE, k) / 5))


def test_the_path_and_its_share_of_the_memory_match_a_computation_by_hand():
    # no mirrors and no step-size control: the shift is M_new - M_old and mu_eff that of the weights
    settings = {"mirrored": False, "step_size": "none", "path_weight": 0.3, "path_rate": 0.2}
    settings["memory_centre"] = "previous"  # the steps around the M that drew them, as below
    opt = GrouPS(PHI, GROUPS, profile("progress"), seed=2, latent_dim=2, **settings)
    told(opt, 2)
    path, memory, m_old = opt._path.vector.copy(), opt._memory, opt.mean
    moment_before = memory.moment.copy()
    k = opt.ask()
    r = np.exp(np.einsum("dp,hdp->h", SLOPE, k) / 5)
    opt.tell(k, r)
    index, w = best_rollouts(r, opt.config.keep, opt.config.weight_total, opt.config.weights)
    shift = opt.mean - m_old
    expected_path = 0.8 * path + np.sqrt(0.2 * 1.8 * effective_sample_size(w)) * shift
    np.testing.assert_allclose(opt._path.vector, expected_path, rtol=1e-12, atol=1e-14)
    # the features' metric C = sum_t phi_t phi_t^T / (phi_t . phi_t), each rollout's steps around
    # the M that drew them, and the path in the same metric
    c = np.einsum("tp,tq,t->pq", PHI, PHI, 1 / np.einsum("tp,tp->t", PHI, PHI))
    steps = k[index] - m_old
    step_moment = np.einsum("h,hdp,pq,heq->de", w, steps, c, steps)
    path_moment = w.sum() * expected_path @ c @ expected_path.T
    added = 0.7 * step_moment + 0.3 * path_moment
    np.testing.assert_allclose(memory.moment, 0.7 * moment_before + 0.3 * added, rtol=1e-9)


def test_without_a_path_weight_there_is_no_path_and_the_checkpoint_holds_none():
    opt = GrouPS(PHI, GROUPS, profile("es"), seed=0, latent_dim=2)
    assert opt._path is None and "progress_path" not in opt.state()
    for name in ("progress", "default"):
        assert GrouPS(PHI, GROUPS, profile(name), seed=0).state()["progress_path"].shape == (5, 4)


def _strong_factor_data():
    """Kept controllers spread along one strong direction and shifted along it from M = 0."""
    rng = np.random.default_rng(4)
    direction = np.linalg.qr(rng.standard_normal((5, 1)))[0]
    z = rng.standard_normal((15, 1, 4)) * 3.0 + 2.0  # the shift lies along the factor
    k = direction @ z + 0.05 * rng.standard_normal((15, 5, 4))
    grouping = Grouping.from_lists(GROUPS, "two")
    data = vb.GFAData.from_controllers(k, PHI, np.ones(15), grouping)
    priors = vb.Priors(np.zeros((5, 4)), sigma2=100.0, a_alpha=1e-3, b_alpha=1e-3, a_tau=10.0, b_tau=0.025)
    w = np.hstack([3.0 * direction, 0.1 * rng.standard_normal((5, 1))])
    return data, priors, k.mean(axis=0), w, np.full(2, 400.0), np.ones((2, 2))


def _fit_m(start, sweeps):
    data, priors, _, w, tau, alpha = _strong_factor_data()
    post = vb.initial_posterior(data, start, w, tau, alpha, priors)
    return vb.fit_posterior(post, data, priors, max_sweeps=sweeps, tol=None).m_mean


def test_the_kept_mean_start_reaches_the_same_fixed_point_and_gets_there_sooner():
    _, _, kept_mean, *_ = _strong_factor_data()
    previous = np.zeros((5, 4))
    fixed = _fit_m(kept_mean, 40000)
    np.testing.assert_allclose(_fit_m(previous, 40000), fixed, rtol=0.01, atol=0.01)
    # after the default 20 sweeps, M started at the previous M has moved 1% of the way: the
    # mean-field sweeps hand the shift along the strong factor to the latents and back
    lag_previous = np.linalg.norm(_fit_m(previous, 20) - fixed) / np.linalg.norm(fixed)
    lag_kept = np.linalg.norm(_fit_m(kept_mean, 20) - fixed) / np.linalg.norm(fixed)
    assert lag_previous > 0.9 and lag_kept < 0.01


@pytest.mark.parametrize(
    ("setting", "value", "message"),
    [
        ("mean_start", "middle", "mean_start"),
        ("memory_centre", "new", "memory_centre"),
        ("path_weight", 1.0, "path_weight must be in"),
        ("path_weight", -0.1, "path_weight must be in"),
        ("path_rate", 0.0, "path_rate must be in"),
        ("relative_priors", "yes", "relative_priors must be True or False"),
    ],
)
def test_bad_progress_settings_are_refused_by_name(setting, value, message):
    with pytest.raises(ValueError, match=message):
        profile("progress").replace(**{setting: value})
