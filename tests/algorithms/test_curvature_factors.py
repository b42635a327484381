"""The cost's curvature as a constant less a few factors, fitted to mirrored pairs' sums: the loss
against the quadratic written out over the D p entries, its gradient against finite differences,
the recovery of planted factors, the flat moment, the window, and in GrouPS's exploration
(``flat_estimate="factors"``)."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms.curvature_factors import (
    WINDOW,
    FactorCurvature,
    curvature_factor_loss,
    fit_curvature_factors,
)
from groupps.algorithms.groups import GrouPSConfig
from groupps.algorithms.groups import profile as groups_profile
from groupps.algorithms.latent_search import FLAT_MOMENT
from groupps.tasks import make_task
from groupps.tasks.synergy import subspace_angles_deg

from . import problems

D, P, R = 12, 3, 2
RNG = np.random.default_rng(11)
METRIC = (lambda a: a @ a.T + np.eye(P))(RNG.standard_normal((P, P)))  # C, (p, p)
FACTORS = RNG.standard_normal((D, R)) * 0.4  # U*, (D, r)
CONSTANT = 1.5  # a


def planted_sums(steps, intercepts, u=FACTORS, a=CONSTANT):
    """f(M_t + y) + f(M_t - y) for f(M_t + Y) = f_t + g_t . Y + vec(Y)^T (A (x) C) vec(Y) / 2, with
    A = a I - U U^T written out over the D p entries, and a gradient that must cancel."""
    hessian = np.kron(a * np.eye(D) - u @ u.T, METRIC)
    flat = steps.reshape(steps.shape[0], -1)
    gradient = RNG.standard_normal(flat.shape)
    quadratic = np.einsum("ji,ik,jk->j", flat, hessian, flat) / 2
    f = intercepts / 2
    linear = np.sum(gradient * flat, axis=1)
    return (f + linear + quadratic) + (f - linear + quadratic)


def planted_pairs(iterations, pairs=15):
    """(n, D, p) steps in the metric (``y L``), their sums and their iterations' labels."""
    steps = RNG.standard_normal((iterations * pairs, D, P))
    labels = np.repeat(np.arange(iterations), pairs)
    intercepts = RNG.uniform(1.0, 3.0, iterations)[labels]
    sums = planted_sums(steps, intercepts)
    return steps @ np.linalg.cholesky(METRIC), sums, labels


@pytest.mark.parametrize("form", ["rows", "gram"])
def test_the_planted_factors_explain_the_sums_exactly_and_none_explain_less(form):
    steps, sums, labels = planted_pairs(10)
    loss = curvature_factor_loss(steps, sums, labels, form=form)
    value, gradient, constant = loss(FACTORS)
    assert value < 1e-20
    np.testing.assert_allclose(gradient, 0.0, atol=1e-9)
    assert constant == pytest.approx(CONSTANT, rel=1e-12)
    assert loss(np.zeros((D, R)))[0] == pytest.approx(1.0)
    assert loss(0.5 * FACTORS)[0] > 0.01


@pytest.mark.parametrize("form", ["rows", "gram"])
def test_the_gradient_matches_finite_differences(form):
    steps, sums, labels = planted_pairs(6)
    loss = curvature_factor_loss(steps, sums, labels, form=form)
    u = RNG.standard_normal((D, R)) * 0.3
    _, gradient, _ = loss(u)
    h = 1e-6
    numeric = np.zeros_like(u)
    for index in np.ndindex(u.shape):
        step = np.zeros_like(u)
        step[index] = h
        numeric[index] = (loss(u + step)[0] - loss(u - step)[0]) / (2 * h)
    np.testing.assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-9)


def test_both_forms_give_the_same_loss_gradient_and_constant_and_no_other_form_is_taken():
    steps, sums, labels = planted_pairs(4)
    u = RNG.standard_normal((D, R))
    rows = curvature_factor_loss(steps, sums, labels, form="rows")(u)
    gram = curvature_factor_loss(steps, sums, labels, form="gram")(u)
    assert gram[0] == pytest.approx(rows[0], rel=1e-10)
    np.testing.assert_allclose(gram[1], rows[1], rtol=1e-9, atol=1e-12)
    assert gram[2] == pytest.approx(rows[2], rel=1e-12)
    with pytest.raises(ValueError, match="form"):
        curvature_factor_loss(steps, sums, labels, form="columns")


def test_the_fit_recovers_planted_factors_once_the_sums_outnumber_them():
    """D r = 24 numbers: 8 iterations of 15 pairs (105 sums beside the intercepts) pin U U^T down
    from a random start, up to U's rotation."""
    steps, sums, labels = planted_pairs(8)
    start = RNG.standard_normal((D, R)) * 0.1
    u, constant, value = fit_curvature_factors(steps, sums, labels, start)
    assert value < 1e-8
    np.testing.assert_allclose(u @ u.T, FACTORS @ FACTORS.T, atol=1e-3)
    assert constant == pytest.approx(CONSTANT, rel=1e-3)


def test_the_flat_moment_lies_along_the_factors_the_flatter_the_wider():
    curvature = FactorCurvature.empty(R, D, P)
    assert curvature.flat_moment() is None
    u = np.zeros((D, R))
    u[0, 0], u[1, 1] = 1.0, 0.5  # curvatures 1.5 - 1 and 1.5 - 0.25 along joints 0 and 1
    curvature.u, curvature.constant = u, CONSTANT
    moment = curvature.flat_moment()
    mean = CONSTANT - 1.25 / D
    gains = np.array([mean / 0.5 - 1, mean / 1.25 - 1])
    np.testing.assert_allclose(np.diag(moment)[:2], gains / gains.sum())
    np.testing.assert_allclose(moment[2:], 0.0, atol=1e-15)
    assert np.trace(moment) == pytest.approx(1.0)


def test_the_window_keeps_the_last_iterations_pairs():
    curvature = FactorCurvature.empty(R, D, P)
    for _ in range(WINDOW + 3):
        steps = RNG.standard_normal((15, D, P))
        curvature.observe(planted_sums(steps, 2.0), steps, METRIC)
    assert curvature.count == WINDOW + 3
    assert curvature.steps.shape == (15 * WINDOW, D, P)
    np.testing.assert_array_equal(np.unique(curvature.iteration), np.arange(4, WINDOW + 4))


def test_the_pairs_are_read_in_the_features_metric_at_any_scale():
    """The sums of steps drawn at any scale and in any metric give the planted factors."""
    curvature = FactorCurvature.empty(R, D, P)
    to_metric = np.linalg.cholesky(METRIC)
    for t in range(12):
        scale = 0.1 * (1 + t)
        steps = RNG.standard_normal((15, D, P)) @ np.linalg.inv(to_metric) * scale
        curvature.observe(planted_sums(steps, 2.0 + t), steps, METRIC)
    assert subspace_angles_deg(FACTORS, curvature.u).max() < 1.0


def run_on_valley(iterations, **settings):
    return problems.run_on_valley("default", iterations, **settings)


def test_on_the_valley_the_factors_find_the_synergies_and_w_follows():
    """valley-36 at the default with the factors: after 25 iterations (375 pairs' sums for the
    6 x 36 numbers of U) span(U) is within a degree of span(W*), where the moment's estimate is
    still near 40 degrees, and W within 20 (with the moment's estimate, 33)."""
    task, opt = run_on_valley(25)
    assert isinstance(opt._curvature, FactorCurvature)
    leading = np.linalg.svd(opt._curvature.u)[0][:, :2]
    assert subspace_angles_deg(task.synergies, leading).max() < 1.0
    assert subspace_angles_deg(task.synergies, opt.w).max() < 20.0


def test_the_factors_resume_exactly_and_damaged_ones_are_refused(tmp_path):
    stopped, resumed, straight = problems.resumed_beside_straight(run_on_valley, tmp_path / "opt.ckpt")
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    np.testing.assert_array_equal(resumed._curvature.u, straight._curvature.u)
    damages = (
        ({"steps": np.zeros((3, 2, 2))}, "steps"),
        ({"iteration": np.full(15 * 5, 99)}, "iteration"),
        ({"u": np.zeros((3, 3))}, "u"),
    )
    problems.refuses_damage(run_on_valley, stopped.state(), "factor_curvature", damages)


def test_an_unknown_flat_estimate_is_refused():
    with pytest.raises(ValueError, match="flat_estimate"):
        GrouPSConfig(flat_estimate="eigen")


def test_the_default_reads_the_factors_and_the_moment_profiles_the_moment_estimate():
    from groupps.algorithms import groups, pepper

    for module in (groups, pepper):
        default = module.PROFILES["default"]
        assert (default.flat_estimate, default.flat_gate, default.flat_evidence) == (
            "factors",
            "path-from-start",
            "earned",
        )
        assert module.PROFILES["moment"] == default.replace(**FLAT_MOMENT)


def idle_share_of_memory(flat_gate, iterations=20):
    """synergy-30 (six idle joints the return ignores, a null space the factors find flat at
    once) with the default's factors and share: the memory's share of spread over the idle joints
    after ``iterations``."""
    task = make_task("synergy-30")
    config = groups_profile("default").replace(flat_gate=flat_gate)
    opt = GrouPS(
        task.features, task.groupings["true"], config.scaled_exploration(task.exploration_scale), seed=0
    )
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, task.returns(k))
    moment = opt._memory.moment
    idle = task.groupings["true"].group_of == task.groupings["true"].n_groups - 1
    return np.trace(moment[np.ix_(idle, idle)]) / np.trace(moment)


def test_the_gate_from_the_start_keeps_the_flat_share_off_a_null_space():
    """Gated only from iteration 1 / path_rate (33), the factors' flat share widens the six idle
    joints within 20 iterations to 71% of the memory's spread (as without a gate); gated from the
    start (the default), to 25%, near their 20% of the joints (with the share kept whole until the
    evidence builds up, 52%)."""
    late, early = idle_share_of_memory("path"), idle_share_of_memory("path-from-start")
    assert late > 0.6
    assert early < 0.4


def test_with_state_features_the_factors_read_the_mean_metric_of_the_rollouts():
    """State features that every rollout shares are the time features: the same three updates."""
    task = make_task("valley-36")
    config = groups_profile("default").scaled_exploration(task.exploration_scale)
    with_states, with_time = (GrouPS(task.features, task.groupings["true"], config, seed=2) for _ in range(2))
    for _ in range(3):
        k = with_states.ask()
        states = np.broadcast_to(task.features, (k.shape[0], *task.features.shape)).copy()
        with_states.tell(k, task.returns(k), features=states)
        k = with_time.ask()
        with_time.tell(k, task.returns(k))
    assert with_time._curvature.u is not None
    np.testing.assert_allclose(with_states._curvature.u, with_time._curvature.u, atol=1e-8)
    np.testing.assert_allclose(with_states.mean, with_time.mean, atol=1e-10)


def test_an_unknown_flat_evidence_is_refused():
    with pytest.raises(ValueError, match="flat_evidence"):
        GrouPSConfig(flat_evidence="assumed")


def test_the_factors_search_is_the_same_in_any_units_of_the_controllers_with_the_share_kept():
    """The fit runs in units of the constant curvature the sums show without U: with controllers
    in units 30 times smaller (the optimum and the start scaled to match) the means are the same
    after every update. The default, whose share is earned, is checked so by `test_groups`."""
    unit = problems.scaled_quadratic_run(1.0, flat_evidence="kept")
    np.testing.assert_allclose(
        problems.scaled_quadratic_run(0.03, flat_evidence="kept"), unit, rtol=1e-6, atol=1e-8
    )
