"""The cost's curvature over the joints from mirrored pairs: against a quadratic written out in the
full D p space, by Monte Carlo, on the two landscapes it must tell apart, and in GrouPS's
exploration (``flat_share``)."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms.groups import GrouPSConfig, profile
from groupps.algorithms.pair_curvature import (
    FLAT_RATIO_CAP,
    MINIMUM_PAIRS,
    PATH_GATE,
    PairCurvature,
    curvature_estimate,
    path_concentration,
    path_gate,
)
from groupps.algorithms.progress_path import EVIDENCE_RATE, FULL_SHARE_RATIO, NO_SHARE_RATIO
from groupps.tasks.synergy import subspace_angles_deg

from . import problems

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


def test_many_pairs_estimate_the_curvature():
    """By Monte Carlo: the sums 2 f(M) + tr(2 A S) give 2 A, its isotropic part (the regression's
    slope) included."""
    a = (lambda m: m @ m.T)(RNG.standard_normal((D, D)))
    steps = draw_steps(200_000)
    estimate = curvature_estimate(pair_sums(steps, a), steps, METRIC, COVARIANCE)
    assert estimate is not None
    error = np.linalg.norm(estimate.hessian - 2 * a) / np.linalg.norm(2 * a)
    assert error < 0.05


def valley(condition=30.0):
    """A valley over a random 2-dimensional span: ``P + condition (I - P)``, and the span."""
    span = np.linalg.qr(RNG.standard_normal((D, 2)))[0]
    return span @ span.T + condition * (np.eye(D) - span @ span.T), span


def largest_angle(span, vectors):
    return np.degrees(np.arccos(np.linalg.svd(span.T @ np.linalg.qr(vectors)[0], compute_uv=False).min()))


def test_the_flat_directions_of_a_valley_are_found_and_widened():
    """A valley 30 times steeper off a 2-dimensional span, 40 pairs an iteration: summed over 50
    iterations the two lowest eigenvectors are within 10 degrees of the
    span, and the flat moment puts most of its trace there."""
    a, span = valley()
    curvature = PairCurvature.empty(D)
    assert curvature.flat_moment() is None
    for _ in range(50):
        steps = draw_steps(40)
        curvature.observe(pair_sums(steps, a), steps, METRIC, COVARIANCE)
    assert largest_angle(span, np.linalg.eigh(curvature.total)[1][:, :2]) < 10
    moment = curvature.flat_moment()
    assert np.trace(moment) == pytest.approx(1.0)
    assert np.linalg.eigvalsh(moment).min() > -1e-12
    assert np.trace(span.T @ moment @ span) > 0.9


def test_the_flat_moment_weighs_each_direction_by_its_flatness():
    """Eigenvalues 1, 2, 4, 4, 4 (mean 3): gains 2, 0.5 and none; with -1 in place of 1 (only
    noise curves a convex cost negatively), the capped ratio."""
    basis = np.linalg.qr(RNG.standard_normal((D, D)))[0]
    moment = with_total(basis @ np.diag([1.0, 2, 4, 4, 4]) @ basis.T).flat_moment()
    np.testing.assert_allclose(basis.T @ moment @ basis, np.diag([0.8, 0.2, 0, 0, 0]), atol=1e-12)
    eigenvalues = np.array([-1.0, 2, 5, 5, 4])
    gains = np.array([FLAT_RATIO_CAP - 1, 0.5, 0, 0, 0])
    moment = with_total(basis @ np.diag(eigenvalues) @ basis.T).flat_moment()
    np.testing.assert_allclose(basis.T @ moment @ basis, np.diag(gains / gains.sum()), atol=1e-12)
    assert with_total(3 * np.eye(D)).flat_moment() is None  # nothing flatter than average
    assert with_total(-np.eye(D)).flat_moment() is None


def with_total(total):
    curvature = PairCurvature.empty(D)
    curvature.total = total
    return curvature


def test_the_share_is_earned_where_the_next_pairs_confirm_the_flat_directions():
    """A flat moment along a 2-dimensional span, then 40 iterations of pairs: on the valley along
    that span it keeps the whole share; on a bowl (A = 3 I, no estimate to add) it loses what the
    curvature ratio of 1 gives, as the path does."""
    a, _ = valley()
    kept, lost = with_total(a), with_total(a)
    for _ in range(40):
        steps = draw_steps(15)
        kept.observe(pair_sums(steps, a), steps, METRIC, COVARIANCE)
        lost.observe(pair_sums(steps, 3 * np.eye(D)), steps, METRIC, COVARIANCE)
    assert kept.evidence.share(0.3) == pytest.approx(0.3)
    e = 1 - (1 - EVIDENCE_RATE) ** 40
    assert lost.evidence.curvature_ratio == pytest.approx(1.0)
    assert lost.evidence.share(0.3) == pytest.approx(
        0.3 * (1 - e) + 0.3 * e * (NO_SHARE_RATIO - 1) / (NO_SHARE_RATIO - FULL_SHARE_RATIO)
    )
    np.testing.assert_array_equal(lost.total, a)


def test_a_bowl_that_curves_alike_everywhere_leaves_nothing_to_read():
    """A = 3 I: every sum is explained by an intercept and tr S, so there is no estimate."""
    steps = draw_steps(40)
    assert curvature_estimate(pair_sums(steps, 3 * np.eye(D)), steps, METRIC, COVARIANCE) is None


def test_too_few_pairs_give_no_estimate():
    steps = draw_steps(MINIMUM_PAIRS - 1)
    sums = pair_sums(steps, np.diag(np.arange(1.0, D + 1)))
    assert curvature_estimate(sums, steps, METRIC, COVARIANCE) is None


def test_shapes_that_do_not_match_the_steps_are_named():
    steps = draw_steps(8)
    with pytest.raises(ValueError, match=r"covariance must have shapes .* \(5, 5\)"):
        curvature_estimate(pair_sums(steps, np.eye(D)), steps, METRIC, np.eye(D + 1))


def run_on_valley(iterations, flat_share=0.3):
    """The flat share alone, read by the moment estimate, on the ``es`` profile (no evolution path
    and no gate)."""
    return problems.run_on_valley("es", iterations, flat_share=flat_share, flat_estimate="moment")


def test_on_the_valley_the_pairs_find_the_synergies_and_the_flat_moment_enters_the_memory():
    """valley-36 at the ``es`` profile with a flat share of 0.3: after 40 iterations the pairs' two
    flattest directions are within 45 degrees of span(W*) (a random pair of directions in 36
    dimensions is near 90); the
    memory holds three times as much of its spread there as without the flat share (which holds
    what an isotropic spread would, 2 / 36), and W has turned towards the valley."""
    task, opt = run_on_valley(40)
    flattest = np.linalg.eigh(opt._curvature.total)[1][:, :2]
    assert subspace_angles_deg(task.synergies, flattest).max() < 45
    _, without = run_on_valley(40, flat_share=0.0)
    assert without._curvature is None

    def along_synergies(memory):
        span = np.linalg.qr(task.synergies)[0]
        return np.trace(span.T @ memory.moment @ span) / np.trace(memory.moment)

    assert along_synergies(opt._memory) > 3 * along_synergies(without._memory)
    assert (
        subspace_angles_deg(task.synergies, opt.w).max()
        < 45
        < 80
        < subspace_angles_deg(task.synergies, without.w).max()
    )


def test_the_curvature_resumes_exactly_and_a_damaged_one_is_refused(tmp_path):
    stopped, resumed, straight = problems.resumed_beside_straight(run_on_valley, tmp_path / "opt.ckpt")
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    np.testing.assert_array_equal(resumed._curvature.total, straight._curvature.total)
    np.testing.assert_array_equal(resumed._curvature.evidence.normal, straight._curvature.evidence.normal)
    assert resumed._curvature.evidence.evidence == straight._curvature.evidence.evidence > 0
    damages = (({"total": np.zeros((3, 3))}, "total"), ({"evidence": 1.0}, "evidence"))
    problems.refuses_damage(run_on_valley, stopped.state(), "pair_curvature", damages)


@pytest.mark.parametrize(("flat_share", "path_weight"), [(-0.1, 0.0), (1.0, 0.0), (0.5, 0.5), ("0.3", 0.0)])
def test_a_flat_share_outside_what_the_memory_can_give_is_refused(flat_share, path_weight):
    with pytest.raises(ValueError, match="flat_share must be in"):
        GrouPSConfig(flat_share=flat_share, path_weight=path_weight)


def test_the_paths_concentration_in_the_flat_directions_worked_by_hand():
    """D tr(F Pi) / tr(Pi) with D = 4: a path along F's one direction gives D, a path spread alike
    over the joints 1, a path half in F's direction 2, a path outside it 0; the gate is linear
    between its two ends."""
    flat = np.diag([1.0, 0.0, 0.0, 0.0])
    assert path_concentration(flat, np.diag([3.0, 0.0, 0.0, 0.0])) == pytest.approx(4.0)
    assert path_concentration(flat, 2.0 * np.eye(4)) == pytest.approx(1.0)
    assert path_concentration(flat, np.diag([1.0, 1.0, 0.0, 0.0])) == pytest.approx(2.0)
    assert path_concentration(flat, np.diag([0.0, 1.0, 1.0, 0.0])) == 0.0
    low, high = PATH_GATE
    gates = [path_gate(q) for q in (0.0, low, (low + high) / 2, high, 10.0)]
    assert gates == pytest.approx([0, 0, 0.5, 1, 1])


def test_the_concentration_equals_the_path_projected_on_each_flat_direction():
    """Against the sum over F's eigenvectors of the path's columns projected on them, in the
    features' metric: sum_i g_i |v_i^T P L|^2 (L L^T = C), at random F and P."""
    vectors = np.linalg.qr(RNG.standard_normal((D, D)))[0]
    gains = RNG.uniform(0, 1, D)
    flat = (vectors * (gains / gains.sum())) @ vectors.T
    path = RNG.standard_normal((D, P))
    projected = vectors.T @ path @ np.linalg.cholesky(METRIC)  # (D, p): v_i^T P L
    along = np.sum(gains / gains.sum() * np.sum(projected**2, axis=1))
    total = np.sum((path @ np.linalg.cholesky(METRIC)) ** 2)
    assert path_concentration(flat, path @ METRIC @ path.T) == pytest.approx(D * along / total)


def test_a_concentration_of_moments_that_do_not_fit_is_refused():
    with pytest.raises(ValueError, match="square of one size"):
        path_concentration(np.eye(3) / 3, np.eye(4))
    with pytest.raises(ValueError, match="positive trace"):
        path_concentration(np.eye(3) / 3, np.zeros((3, 3)))


def blind_to_half_the_joints(flat_gate, iterations, seed=0):
    """GrouPS (the ``moment`` profile) on a cost that ignores joints 4 to 7 of 8: a null space as flat as a
    valley's floor, along which the search does not move. Returns the optimiser and, per
    iteration, the path's concentration in the flat directions (None before there are any) and
    the mean after the update."""
    target = np.random.default_rng(3).standard_normal((4, problems.PHI.shape[1]))
    config = profile("moment").replace(flat_gate=flat_gate, initial_variance=0.1)
    opt = GrouPS(problems.PHI, [[0, 1, 2, 3], [4, 5, 6, 7]], config, seed=seed)
    metric = problems.PHI.T @ problems.PHI
    concentrations, means = [], []
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, np.exp(-np.sum((k[:, :4] - target) ** 2, axis=(1, 2)) / 4))
        flat = opt._curvature.flat_moment()
        path = opt._path.vector @ metric @ opt._path.vector.T
        concentrations.append(None if flat is None else path_concentration(flat, path))
        means.append(opt.mean)
    return opt, concentrations, means


def test_the_path_gate_closes_on_a_null_space_and_stays_open_on_the_valley():
    """The premise of ``flat_gate="path"``: the pairs find the ignored joints flattest (nine
    tenths of the flat moment), but the path hardly lies along them (median concentration over
    iterations 34 to 80 below the gate's lower end), while on `valley-36` it lies along the flat
    directions (above the upper end from the 15th iteration to the 60th)."""
    opt, concentrations, _ = blind_to_half_the_joints("path", 80)
    assert np.trace(opt._curvature.flat_moment()[4:, 4:]) > 0.9
    assert np.median(concentrations[33:]) < PATH_GATE[0]
    task, valley = problems.run_on_valley("moment", 0)
    metric = task.features.T @ task.features
    for iteration in range(60):
        k = valley.ask()
        valley.tell(k, task.returns(k))
        if iteration >= 14:
            path = valley._path.vector @ metric @ valley._path.vector.T
            assert path_concentration(valley._curvature.flat_moment(), path) > PATH_GATE[1]


def test_the_gate_acts_only_after_the_paths_memory():
    """Up to iteration 1 / path_rate (33 at the default's 0.03) the gated search is the
    ungated one; after it, where the path is not along the flat directions, they part."""
    *_, gated = blind_to_half_the_joints("path", 40)
    *_, ungated = blind_to_half_the_joints("none", 40)
    np.testing.assert_array_equal(gated[32], ungated[32])  # after the 33rd update
    assert not np.array_equal(gated[39], ungated[39])


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"flat_gate": "path", "path_weight": 0.0}, "needs the evolution path"),
        ({"flat_gate": "path", "flat_share": 0.0}, "needs the evolution path"),
        ({"flat_gate": "paths", "path_weight": 0.2, "flat_share": 0.1}, "flat_gate"),
    ],
)
def test_a_gate_without_its_path_or_an_unknown_gate_is_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        GrouPSConfig(**settings)
