"""The path's share by curvature: the mirrored pairs' regression against a quadratic written in
the full D p space, the share's rule, and the two landscapes it must tell apart."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms.progress_path import (
    EVIDENCE_RATE,
    FULL_SHARE_RATIO,
    NO_SHARE_RATIO,
    CurvatureEvidence,
    pair_regression,
)
from groupps.state import StateReader

from . import problems

D, P = 5, 3
RNG = np.random.default_rng(3)
METRIC = (lambda a: a @ a.T + np.eye(P))(RNG.standard_normal((P, P)))  # C, (p, p)
JOINTS = np.linalg.qr(RNG.standard_normal((D, 2)))[0]  # the path's joints, (D, 2)


def quadratic_pair_sums(steps, h_path, h_rest):
    """f(y) + f(-y) for f(Y) = 4 + g . Y + vec(Y)^T (A (x) C) vec(Y) with A = h_path U U^T + h_rest
    (I - U U^T): the Hessian written out over the D p entries, and a gradient that must cancel."""
    a = h_path * JOINTS @ JOINTS.T + h_rest * (np.eye(D) - JOINTS @ JOINTS.T)
    hessian = np.kron(a, METRIC)
    gradient = RNG.standard_normal(D * P)

    def f(y):
        v = y.reshape(-1)
        return 4.0 + gradient @ v + v @ hessian @ v

    return np.array([f(y) + f(-y) for y in steps])


@pytest.mark.parametrize(("h_path", "h_rest"), [(1.0, 30.0), (2.0, 2.0), (5.0, 0.5)])
def test_the_pairs_give_the_two_curvatures_of_a_quadratic(h_path, h_rest):
    steps = RNG.standard_normal((12, D, P))
    path_moment = 7.0 * JOINTS @ JOINTS.T  # any multiple: the projector is its top eigenvalue's
    sums = quadratic_pair_sums(steps, h_path, h_rest)
    normal, moment, pairs = pair_regression(sums, steps, METRIC, path_moment)
    assert pairs == 12
    # f(y) + f(-y) = 2 f(0) + 2 y^T H y: the slopes are twice the curvatures, at the sums' scale
    slopes = np.linalg.solve(normal, moment)
    np.testing.assert_allclose(slopes[0] / slopes[1], h_path / h_rest, rtol=1e-9)


def test_the_regression_needs_pairs_and_a_path():
    steps = RNG.standard_normal((3, D, P))
    assert pair_regression(np.arange(3.0), steps, METRIC, np.eye(D)) is None  # fewer than 4 pairs
    steps = RNG.standard_normal((6, D, P))
    assert pair_regression(np.arange(6.0), steps, METRIC, np.zeros((D, D))) is None
    assert pair_regression(np.ones(6), steps, METRIC, np.eye(D)) is None  # equal sums


def evidence_for(h_path, h_rest, iterations):
    evidence = CurvatureEvidence(rate=0.1)
    for _ in range(iterations):
        steps = RNG.standard_normal((15, D, P))
        sums = quadratic_pair_sums(steps, h_path, h_rest)
        evidence.observe(pair_regression(sums, steps, METRIC, JOINTS @ JOINTS.T))
    return evidence


def test_the_share_follows_the_curvature_once_the_evidence_builds_up():
    assert CurvatureEvidence(rate=0.1).share(0.2) == 0.2  # no evidence: all of it
    valley, bowl = evidence_for(1.0, 30.0, 40), evidence_for(3.0, 3.0, 40)
    assert valley.curvature_ratio == pytest.approx(1 / 30)
    assert bowl.curvature_ratio == pytest.approx(1.0)
    e = 1 - (1 - EVIDENCE_RATE) ** 40
    assert valley.evidence == pytest.approx(e)
    assert valley.share(0.2) == pytest.approx(0.2)
    assert bowl.share(0.2) == pytest.approx(
        0.2 * (1 - e) + 0.2 * e * (NO_SHARE_RATIO - 1) / (NO_SHARE_RATIO - FULL_SHARE_RATIO)
    )
    steeper = evidence_for(3.0, 2.0, 40)
    assert steeper.share(0.2) == pytest.approx(0.2 * (1 - e))


def test_a_share_earned_only_is_the_evidence_times_what_the_curvatures_earn():
    assert CurvatureEvidence(rate=0.1).share(0.2, earned_only=True) == 0.0  # no evidence: none
    valley, bowl, steeper = evidence_for(1.0, 30.0, 3), evidence_for(3.0, 3.0, 3), evidence_for(3.0, 2.0, 3)
    e = 1 - (1 - EVIDENCE_RATE) ** 3
    assert valley.share(0.2, earned_only=True) == pytest.approx(0.2 * e)
    assert bowl.share(0.2, earned_only=True) == pytest.approx(
        0.2 * e * (NO_SHARE_RATIO - 1) / (NO_SHARE_RATIO - FULL_SHARE_RATIO)
    )
    assert steeper.share(0.2, earned_only=True) == 0.0


def test_the_t_of_the_curvature_elsewhere_is_that_of_the_pooled_least_squares():
    """Three iterations of noisy pairs, forgotten at rate 0.2: `rest_t` against the weighted least
    squares written out row by row (each iteration's sums and regressors centred and divided by
    the sums' spread, weights (1 - c)^age, the residuals' sum of squares over the weighted pairs
    less one per iteration and two)."""
    evidence, rows, sums, weights, freedom = CurvatureEvidence(rate=0.2), [], [], [], 0.0
    for age in (2, 1, 0):
        steps = RNG.standard_normal((9, D, P))
        pair_sums = quadratic_pair_sums(steps, 1.0, 3.0) + 40.0 * RNG.standard_normal(9)
        evidence.observe(pair_regression(pair_sums, steps, METRIC, JOINTS @ JOINTS.T))
        total = np.einsum("jdp,pq,jdq->j", steps, METRIC, steps)
        along = np.einsum("jdp,pq,jeq,de->j", steps, METRIC, steps, JOINTS @ JOINTS.T)
        design = np.column_stack([along, total - along])
        centred = pair_sums - pair_sums.mean()
        size = np.sqrt(np.mean(centred**2))
        rows.append((design - design.mean(axis=0)) / size)
        sums.append(centred / size)
        weights.append(np.full(9, 0.8**age))
        freedom += 0.8**age * 8
    x, y, w = np.concatenate(rows), np.concatenate(sums), np.concatenate(weights)
    h = np.linalg.lstsq(x * np.sqrt(w)[:, None], y * np.sqrt(w), rcond=None)[0]
    variance = np.sum(w * (y - x @ h) ** 2) / (freedom - 2)
    expected = h[1] / np.sqrt(variance * np.linalg.inv(x.T @ (w[:, None] * x))[1, 1])
    assert evidence.rest_t == pytest.approx(expected, rel=1e-9)
    assert CurvatureEvidence(rate=0.2).rest_t is None


def test_a_ratio_of_noises_earns_nothing_from_a_t_threshold_on():
    """Pair sums that are noise alone: the curvature elsewhere is not told from zero (|t| of order
    one), so from ``min_t = 2`` no ratio counts, however it falls; on a valley t is large."""
    noise_ts = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        evidence = CurvatureEvidence(rate=0.1)
        for _ in range(10):
            steps = rng.standard_normal((15, D, P))
            evidence.observe(pair_regression(rng.standard_normal(15), steps, METRIC, JOINTS @ JOINTS.T))
        noise_ts.append(evidence.rest_t)
        if evidence.rest_t < 2.0:
            e = evidence.evidence
            assert evidence.share(0.2, min_t=2.0) == pytest.approx(0.2 * (1 - e))
            assert evidence.share(0.2, earned_only=True, min_t=2.0) == 0.0
    assert max(abs(t) for t in noise_ts) < 4.0
    assert sum(t < 2.0 for t in noise_ts) >= 18
    valley = evidence_for(1.0, 30.0, 10)
    assert valley.rest_t == np.inf  # an exact quadratic: no residuals
    assert valley.share(0.2, min_t=2.0) == valley.share(0.2) == pytest.approx(0.2)


def test_from_a_t_threshold_on_random_returns_no_longer_shape_the_exploration_on_seed_7():
    """Returns that ignore the controllers (D = 60, 40 updates): on seed 7 the curvature over the
    path's joints comes out negative in the noise, a ratio below 0.9 that earns the path its whole
    share, and the exploration's largest eigenvalue ends 131 times its median (the memory alone:
    28.5); counted from t = 2, 20.7 (10 seeds: at most 62.5, against 131)."""
    assert problems.anisotropy_under_random_selection("GrouPS", 7) > 100.0
    assert problems.anisotropy_under_random_selection("GrouPS", 7, evidence_t=2.0) < 30.0


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf"), "2"])
def test_an_evidence_t_that_is_not_a_finite_number_at_least_0_is_refused(value):
    with pytest.raises(ValueError, match="evidence_t"):
        GrouPS(np.ones((4, 2)), [[0, 1]], evidence_t=value)


def run_on_valley(condition, iterations=30):
    return problems.run_on_valley("progress", iterations, condition, path_share="curvature")


def test_on_a_valley_the_path_earns_its_share_and_on_a_bowl_it_does_not():
    (_, valley), (_, bowl) = run_on_valley(30.0), run_on_valley(1.0)
    assert valley._path.curvature.curvature_ratio < 0.5 < 0.9 < bowl._path.curvature.curvature_ratio
    assert valley._path.curvature.share(0.2) > 1.5 * bowl._path.curvature.share(0.2)


def test_the_curvature_evidence_resumes_exactly_and_is_refused_when_damaged(tmp_path):
    task, stopped = run_on_valley(30.0, iterations=5)
    _, straight = run_on_valley(30.0, iterations=5)
    stopped.save(tmp_path / "opt.ckpt")
    resumed = GrouPS.load(tmp_path / "opt.ckpt")
    assert resumed._path.curvature.evidence == stopped._path.curvature.evidence > 0
    for opt in (resumed, straight):
        for _ in range(3):
            k = opt.ask()
            opt.tell(k, task.returns(k))
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    np.testing.assert_array_equal(resumed._path.curvature.normal, straight._path.curvature.normal)
    state = stopped.state()
    state["progress_curvature"]["evidence"] = 1.5
    with pytest.raises(ValueError, match="evidence must be in"):
        run_on_valley(30.0, iterations=0)[1].restore_state(StateReader(state, "state"))


def test_rollouts_that_are_not_the_asked_pairs_leave_the_evidence_as_it_is():
    task, opt = run_on_valley(30.0, iterations=3)
    evidence, normal = opt._path.curvature.evidence, opt._path.curvature.normal.copy()
    k = opt.ask()
    order = np.random.default_rng(0).permutation(k.shape[0])  # the mirrors no longer where ask put them
    opt.tell(k[order], task.returns(k[order]))
    assert opt._path.curvature.evidence == evidence
    np.testing.assert_array_equal(opt._path.curvature.normal, normal)
