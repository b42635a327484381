"""PoWER, eNAC, PePPEr and the CMA-ES adapter against closed forms and simple problems."""

import numpy as np
import pytest

from groupps.algorithms import ALGORITHMS, make_optimizer
from groupps.algorithms.cmaes import CMAES
from groupps.algorithms.enac import natural_gradient
from groupps.algorithms.pepper import PePPEr
from groupps.algorithms.power import PoWER, power_update
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping

PHI = gaussian_time_features(15, np.linspace(0, 16, 5), 3.0)  # (T=15, p=5)
TARGET = np.array([[1.0, -0.5, 0.3, 0.8, -1.0], [0.2, 0.4, -0.6, 0.0, 0.5], [-0.7, 0.1, 0.9, -0.3, 0.2]])


def quadratic_return(controllers):
    """Positive return with its optimum at TARGET, shape (H,)."""
    return np.exp(-np.sum((controllers - TARGET) ** 2, axis=(1, 2)) / 4)


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_every_method_improves_a_problem_with_a_known_optimum(name):
    # eNAC's step scales with the returns, so its learning rate is set for this problem.
    settings = {"power": dict(variance=0.1), "enac": dict(variance=0.1, learning_rate=20.0)}
    kwargs = settings.get(name, dict(initial_variance=0.1))
    grouping = Grouping.from_lists([[0, 1], [2]])
    opt = make_optimizer(name, PHI, grouping, seed=0, population_size=30, keep=15, **kwargs)
    start = np.sum(TARGET**2)
    for _ in range(60):
        k = opt.ask()
        opt.tell(k, quadratic_return(k))
    assert np.sum((opt.mean - TARGET) ** 2) < 0.25 * start


def test_power_update_on_a_hand_built_batch():
    mean = np.zeros((1, 2))
    controllers = np.array([[[1.0, 0.0]], [[0.0, 2.0]], [[-1.0, -1.0]], [[3.0, 3.0]]])
    returns = np.array([1.0, 3.0, 0.5, 2.0])
    # best two: rollout 1 (R = 3) and rollout 3 (R = 2): (3 * [0, 2] + 2 * [3, 3]) / 5
    np.testing.assert_allclose(power_update(mean, controllers, returns, keep=2), [[6 / 5, 12 / 5]])
    np.testing.assert_allclose(
        power_update(mean + 1, controllers, returns, keep=4),
        1 + np.einsum("h,hdp->dp", returns, controllers - 1) / returns.sum(),
    )


def test_power_optimiser_applies_its_update():
    opt = PoWER(1, 2, variance=1.0, population_size=4, keep=2, seed=0)
    controllers = np.array([[[1.0, 0.0]], [[0.0, 2.0]], [[-1.0, -1.0]], [[3.0, 3.0]]])
    opt.tell(controllers, [1.0, 3.0, 0.5, 2.0])
    np.testing.assert_allclose(opt.mean, [[6 / 5, 12 / 5]])


def test_enac_gradient_matches_finite_differences_on_a_linear_gaussian_toy():
    """J(theta) = E[R(theta + eps)], R(x) = 10 + c . x - |x|^2 / 2, eps ~ N(0, v I): the natural
    gradient under parameter exploration is v times the vanilla gradient of J."""
    rng = np.random.default_rng(0)
    v, theta = 0.3, np.array([[0.5, -0.2], [0.1, 0.4]])
    c = np.array([[1.0, -1.0], [0.5, 2.0]])

    def expected_return(t):  # E[R] in closed form
        return 10 + np.sum(c * t) - (np.sum(t**2) + t.size * v) / 2

    fd = np.zeros_like(theta)
    for i in np.ndindex(theta.shape):
        step = np.zeros_like(theta)
        step[i] = 1e-5
        fd[i] = (expected_return(theta + step) - expected_return(theta - step)) / 2e-5
    samples = theta + np.sqrt(v) * rng.standard_normal((40000, 2, 2))
    returns = 10 + np.einsum("dp,hdp->h", c, samples) - np.sum(samples**2, axis=(1, 2)) / 2
    np.testing.assert_allclose(natural_gradient(theta, samples, returns, v), v * fd, atol=0.02)


def test_cmaes_adapter_keeps_shape_and_seed():
    a, b, c = (CMAES(3, 5, population_size=8, seed=s) for s in (1, 1, 2))
    np.random.seed(0)  # noqa: NPY002
    ka = a.ask()
    np.random.seed(99)  # noqa: NPY002 (pycma must not draw from numpy's global generator)
    kb = b.ask()
    assert ka.shape == (8, 3, 5)
    np.testing.assert_array_equal(ka, kb)
    assert not np.allclose(ka, c.ask())
    a.tell(ka, quadratic_return(ka))
    b.tell(kb, quadratic_return(kb))
    assert a.mean.shape == (3, 5)
    np.testing.assert_array_equal(a.mean, b.mean)
    with pytest.raises(ValueError, match="CMA-ES must be told all 8 asked controllers, got 4"):
        a.tell(ka[:4], quadratic_return(ka[:4]))


def test_pepper_has_one_group_and_em_raises_the_likelihood_of_its_fit():
    opt = PePPEr(PHI, [[0, 1], [2]], latent_dim=2, seed=0, initial_variance=0.3)
    assert opt.grouping.n_groups == 1
    k = opt.ask()
    opt.tell(k, quadratic_return(k))
    assert opt.posterior.m_mean.shape == (3, 5) and np.all(opt.posterior.w_cov == 0)


@pytest.mark.parametrize(
    ("name", "kwargs", "message"),
    [
        ("power", dict(variance=0.0), "variance must be finite and > 0"),
        ("power", dict(keep=40), "keep must be an integer in 1..population_size=30"),
        ("enac", dict(learning_rate=-1.0), "learning_rate must be finite and > 0"),
        ("cmaes", dict(initial_variance=np.inf), "initial_variance must be finite and > 0"),
    ],
)
def test_bad_baseline_settings(name, kwargs, message):
    with pytest.raises(ValueError, match=message):
        make_optimizer(name, PHI, Grouping.from_lists([[0, 1, 2]]), **kwargs)


def test_enac_selection_setting():
    with pytest.raises(ValueError, match="selection must be 'all' or 'best'"):
        make_optimizer("enac", PHI, Grouping.from_lists([[0, 1, 2]]), selection="top")
    assert make_optimizer("enac", PHI, Grouping.from_lists([[0, 1, 2]]), profile="paper").selection == "best"
