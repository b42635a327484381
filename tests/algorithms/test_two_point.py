"""Two-point step-size adaptation: its update against pycma's own, the pair `ask` places, what it
does on a slope and at an optimum, and damaged states (the exact resume: test_step_size.py)."""

import warnings

import numpy as np
import pytest
from cma.sigma_adaptation import CMAAdaptSigmaTPA

from groupps.algorithms.two_point import TwoPointStepSize, find_pair, rank_difference
from groupps.state import StateReader

from .problems import run_step_size


def test_the_rank_difference_worked_by_hand():
    returns = np.array([5.0, 1.0, 3.0, 4.0, 2.0])
    assert rank_difference(returns, plus=0, minus=1) == 1.0  # none beat 5, four beat 1
    assert rank_difference(returns, plus=1, minus=0) == -1.0
    assert rank_difference(returns, plus=2, minus=4) == pytest.approx((3 - 2) / 4)


def test_sigma_follows_pycmas_two_point_adaptation():
    """The same sequence of populations through pycma's CMAAdaptSigmaTPA (which ranks costs, its
    pair first) and through TwoPointStepSize (which ranks returns): the same sigma every step."""
    rng = np.random.default_rng(0)
    n, h = 40, 12
    theirs = CMAAdaptSigmaTPA(dimension=n, popsize=h)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns that it has no options object to read
        theirs.initialize(n, popsize=h)
        ours, sigma = TwoPointStepSize(n, h, (n, 1)), 1.0
        for _ in range(30):
            costs = rng.standard_normal(h) + np.array([-0.3, 0.3] + [0.0] * (h - 2))
            sigma *= theirs.update2(None, costs)
            returns = -costs
            ours.update(rank_difference(returns, plus=0, minus=1), np.ones((n, 1)))
            assert ours.sigma == pytest.approx(sigma, rel=1e-12)
    assert ours.damping == pytest.approx(theirs.sp.damp)


def test_find_pair_finds_the_mirrored_pair_along_the_direction_and_nothing_else():
    rng = np.random.default_rng(1)
    direction = rng.standard_normal((3, 2))
    steps = rng.standard_normal((6, 3, 2))
    steps[4], steps[1] = 0.7 * direction, -0.7 * direction
    assert find_pair(steps, direction) == (4, 1)
    steps[1] = -0.6 * direction  # colinear but not its mirror image
    assert find_pair(steps, direction) is None
    assert find_pair(rng.standard_normal((6, 3, 2)), direction) is None


def _run(returns_of, iterations, mirrored=True):
    return run_step_size(returns_of, iterations, "default", "tpa", mirrored=mirrored)


def _slope(k):
    slope = np.random.default_rng(3).standard_normal((3, 5))
    return np.exp(np.einsum("dp,hdp->h", slope, k) / 10)


@pytest.mark.parametrize("mirrored", [True, False])
def test_ask_places_the_pair_along_the_last_shift_at_a_drawn_mahalanobis_length(mirrored):
    opt, _ = _run(_slope, iterations=1, mirrored=mirrored)
    before = opt.mean.copy()
    opt.tell(k := opt.ask(), _slope(k))
    shift = opt.mean - before
    k = opt.ask()
    mirror = (opt.population_size + 1) // 2 if mirrored else 1
    plus, minus = k[0] - opt.mean, k[mirror] - opt.mean
    np.testing.assert_allclose(plus, -minus, atol=1e-12)
    cosine = np.sum(plus * shift) / np.linalg.norm(plus) / np.linalg.norm(shift)
    assert cosine == pytest.approx(1.0, abs=1e-12)
    covariance = opt.w @ opt.w.T + np.diag(1.0 / opt.tau[opt.grouping.group_of])
    length = np.linalg.norm(np.linalg.cholesky(np.linalg.inv(covariance)).T @ plus) / opt.sigma
    assert 0.3 * np.sqrt(15) < length < 3 * np.sqrt(15)  # |N(0, I_15)|, far from 0 and from 15
    assert find_pair(k - opt.mean, shift) == (0, mirror)


def test_tpa_grows_sigma_on_a_linear_slope_and_shrinks_it_at_an_optimum():
    _, growing = _run(_slope, iterations=25)
    assert growing[-1] > 2.0
    _, shrinking = _run(lambda k: np.exp(-np.sum(k**2, axis=(1, 2))), iterations=25)
    assert shrinking[-1] < 0.5


def test_told_controllers_without_the_pair_leave_sigma_alone():
    opt, _ = _run(_slope, iterations=2)
    sigma = opt.sigma
    k = opt.ask()
    k[0] += 0.01  # no longer the pair
    opt.tell(k, _slope(k))
    assert opt.sigma == sigma


@pytest.mark.parametrize(
    ("field", "value", "problem"),
    [
        ("smoothed", 3.0, "smoothed must be in"),
        ("direction", np.zeros((3, 4)), "direction"),
        ("sigma", -1.0, "sigma"),
    ],
)
def test_a_damaged_tpa_state_is_refused(field, value, problem):
    opt, _ = _run(_slope, iterations=2)
    state = opt.state()
    state["step_size"][field] = value
    with pytest.raises(ValueError, match=problem):
        _run(_slope, iterations=0)[0].restore_state(StateReader(state, "state"))
