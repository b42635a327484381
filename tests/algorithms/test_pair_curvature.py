"""The cost's curvature over the joints from mirrored pairs: against a quadratic written out in the
full D p space, by Monte Carlo, and on the two landscapes it must tell apart."""

import numpy as np
import pytest

from groupps.algorithms.pair_curvature import MINIMUM_PAIRS, curvature_estimate

D, P = 5, 3
RNG = np.random.default_rng(7)
METRIC = (lambda a: a @ a.T + np.eye(P))(RNG.standard_normal((P, P)))  # C, (p, p)
COVARIANCE = (lambda a: a @ a.T + 0.5 * np.eye(D))(RNG.standard_normal((D, D)))  # Sigma, (D, D)


def pair_sums(steps, curvature):
    """f(y) + f(-y) for f(Y) = 4 + g . Y + vec(Y)^T (A (x) C) vec(Y): the Hessian written out over
    the D p entries, and a gradient that must cancel."""
    hessian = np.kron(curvature, METRIC)
    gradient = RNG.standard_normal(D * P)
    flat = steps.reshape(steps.shape[0], -1)
    quadratic = np.einsum("ji,ik,jk->j", flat, hessian, flat)
    return (4.0 + flat @ gradient + quadratic) + (4.0 - flat @ gradient + quadratic)


def draw_steps(pairs, covariance=COVARIANCE):
    """(pairs, D, p) steps whose p columns are iid N(0, Sigma)."""
    return np.linalg.cholesky(covariance) @ RNG.standard_normal((pairs, D, P))


def traceless(matrix):
    return matrix - np.trace(matrix) / matrix.shape[0] * np.eye(matrix.shape[0])


def test_many_pairs_estimate_the_curvature_up_to_a_multiple_of_the_identity():
    """By Monte Carlo: E = 2 tr(C^2) (2 A - b I) for the sums 2 f(M) + 2 tr(A S) (module
    docstring); compared on the traceless parts, which b does not touch."""
    a = (lambda m: m @ m.T)(RNG.standard_normal((D, D)))
    steps = draw_steps(200_000)
    estimate = curvature_estimate(pair_sums(steps, a), steps, METRIC, COVARIANCE)
    assert estimate is not None
    expected = traceless(2 * np.trace(METRIC @ METRIC) * 2 * a)
    error = np.linalg.norm(traceless(estimate) - expected) / np.linalg.norm(expected)
    assert error < 0.05


def test_the_flat_directions_of_a_valley_are_the_lowest_eigenvectors():
    """A valley 30 times steeper off a 2-dimensional span: 40 pairs (one iteration of the valley
    tasks' population) already put the two lowest eigenvectors near it, summed over 20
    iterations within 10 degrees."""
    span = np.linalg.qr(RNG.standard_normal((D, 2)))[0]
    projector = span @ span.T
    a = projector + 30 * (np.eye(D) - projector)
    total = np.zeros((D, D))
    for _ in range(20):
        steps = draw_steps(40)
        estimate = curvature_estimate(pair_sums(steps, a), steps, METRIC, COVARIANCE)
        total += estimate / np.linalg.norm(estimate)
    lowest = np.linalg.eigh(total)[1][:, :2]
    cosines = np.linalg.svd(span.T @ lowest, compute_uv=False)
    assert np.degrees(np.arccos(cosines.min())) < 10


def test_a_bowl_that_curves_alike_everywhere_leaves_nothing_to_read():
    """A = 3 I: every sum is explained by an intercept and tr S, so there is no estimate."""
    steps = draw_steps(40)
    assert curvature_estimate(pair_sums(steps, 3 * np.eye(D)), steps, METRIC, COVARIANCE) is None


def test_too_few_pairs_give_no_estimate():
    steps = draw_steps(MINIMUM_PAIRS - 1)
    sums = pair_sums(steps, np.diag(np.arange(1.0, D + 1)))
    assert curvature_estimate(sums, steps, METRIC, COVARIANCE) is None


@pytest.mark.parametrize("factor", [0.01, 3.0])
def test_the_covariance_counts_only_up_to_a_positive_factor(factor):
    steps = draw_steps(40)
    sums = pair_sums(steps, np.diag(np.arange(1.0, D + 1)))
    estimate = curvature_estimate(sums, steps, METRIC, COVARIANCE)
    scaled = curvature_estimate(sums, steps, METRIC, factor * COVARIANCE)
    np.testing.assert_allclose(scaled, estimate / factor**2, rtol=1e-10)


def test_shapes_that_do_not_match_the_steps_are_named():
    steps = draw_steps(8)
    with pytest.raises(ValueError, match=r"covariance must have shapes .* \(5, 5\)"):
        curvature_estimate(pair_sums(steps, np.eye(D)), steps, METRIC, np.eye(D + 1))
