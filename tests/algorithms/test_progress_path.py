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
    normal, moment = pair_regression(quadratic_pair_sums(steps, h_path, h_rest), steps, METRIC, path_moment)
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
