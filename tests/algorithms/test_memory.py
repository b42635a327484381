"""The memory of the exploration keeps sums over the remembered steps instead of the steps: a fit
to the sums is the fit to the steps themselves, and the forgetting of the sums is the forgetting of
every step's weight."""

import numpy as np
import pytest

from groupps.algorithms import vb
from groupps.algorithms.memory import StepMemory
from groupps.algorithms.pepper import em_step
from groupps.features import gaussian_time_features
from groupps.grouping import as_grouping
from groupps.state import StateReader, pack, unpack

GROUPS = [[0, 1, 2], [3, 4], [5, 6]]
D, P = 7, 5
PHI = gaussian_time_features(12, np.linspace(-1, 13, P), 2.5)  # (T = 12, p = 5)


def steps(seed, n=9):
    """Centred controllers (n, D, p) with correlated rows, and their weights (n,)."""
    rng = np.random.default_rng(seed)
    mixing = rng.standard_normal((D, 2))
    k = mixing @ rng.standard_normal((n, 2, P)) + 0.3 * rng.standard_normal((n, D, P))
    return k, rng.uniform(0.1, 2.0, n)


def priors(m_prior_variance):
    hyper = {"a_alpha": 1.5, "b_alpha": 0.7, "a_tau": 2.0, "b_tau": 3.0}
    return vb.Priors(np.zeros((D, P)), sigma2=m_prior_variance, **hyper)


def vb_fit(data, prior):
    start = np.random.default_rng(5).standard_normal((D, 3))
    post = vb.initial_posterior(data, prior.m_prior, start, np.full(3, 0.8), np.ones((3, 3)), prior)
    return vb.fit_posterior(post, data, prior, max_sweeps=30, tol=None, rotation=True)


def test_the_fit_to_the_sums_is_the_fit_to_the_steps_with_m_pinned():
    """The independent computation: the VB fit on the steps themselves, M held at 0 by a prior
    variance of 1e-14 (the features are kept, so M is only pinned, not absent)."""
    k, weights = steps(0)
    on_steps = vb.GFAData.from_controllers(k, PHI, weights, GROUPS)
    on_sums = vb.GFAData.from_moment(
        on_steps.step_moment(), on_steps.weighted_steps, on_steps.log_2pi_s, GROUPS, P
    )
    assert on_sums.actions.shape == (1, D, D)  # D virtual steps, whatever the number of rollouts
    pinned, absent = vb_fit(on_steps, priors(1e-14)), vb_fit(on_sums, priors(3.0))
    np.testing.assert_array_equal(absent.m_mean, 0.0)
    for name in ("w_mean", "tau_mean", "alpha_mean"):
        np.testing.assert_allclose(getattr(absent, name), getattr(pinned, name), rtol=1e-6, atol=1e-9)
    assert vb.elbo(absent, on_sums, priors(3.0)) == pytest.approx(
        vb.elbo(pinned, on_steps, priors(1e-14)), rel=1e-6
    )


def test_em_on_the_sums_is_em_on_the_steps():
    k, weights = steps(1)
    on_steps = vb.GFAData.from_controllers(k, PHI, weights, [list(range(D))])
    on_sums = vb.GFAData.from_moment(
        on_steps.step_moment(), on_steps.weighted_steps, on_steps.log_2pi_s, [list(range(D))], P
    )
    fits = []
    for data in (on_steps, on_sums):
        post = vb.initial_posterior(
            data, np.zeros((D, P)), np.eye(D, 2), np.ones(1), np.ones((1, 2)), priors(3.0)
        )
        for _ in range(10):
            post = em_step(post, data, fit_mean=False)
        fits.append(post)
    np.testing.assert_allclose(fits[1].w_mean, fits[0].w_mean, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(fits[1].tau_mean, fits[0].tau_mean, rtol=1e-8)


def test_forgetting_the_sums_forgets_every_steps_weight():
    """Three iterations at rate c: the memory is the steps pooled with weights c (1 - c)^age."""
    rate, batches = 0.3, [steps(seed) for seed in range(3)]
    memory = StepMemory.empty(rate, D)
    for k, weights in batches:
        memory.remember(vb.GFAData.from_controllers(k, PHI, weights, GROUPS))
    ages = [2, 1, 0]
    pooled_k = np.concatenate([k for k, _ in batches])
    decays = [rate * (1 - rate) ** age for age in ages]
    pooled_w = np.concatenate([w * decay for (_, w), decay in zip(batches, decays, strict=True)])
    s = np.einsum("tp,tq,t->pq", PHI, PHI, 1 / np.einsum("tp,tp->t", PHI, PHI))  # C = sum phi phi^T / s
    np.testing.assert_allclose(memory.moment, np.einsum("n,ndp,pq,neq->de", pooled_w, pooled_k, s, pooled_k))
    assert memory.weighted_steps == pytest.approx(PHI.shape[0] * pooled_w.sum())
    rescaled = memory.as_data(10.0, as_grouping(GROUPS), P)
    assert rescaled.weighted_steps == 10.0
    np.testing.assert_allclose(rescaled.step_moment(), memory.moment * 10.0 / memory.weighted_steps)


def test_stand_ins_replace_their_shares_of_the_steps_moment():
    """With the path's and the flat directions' moments at shares 0.2 and 0.1, an iteration adds
    0.7 times the steps' moment and 0.2 and 0.1 times theirs, and the steps' count as it is."""
    k, weights = steps(4)
    data = vb.GFAData.from_controllers(k, PHI, weights, GROUPS)
    rng = np.random.default_rng(8)
    path, flat = ((lambda a: a @ a.T)(rng.standard_normal((D, D))) for _ in range(2))
    memory, plain = StepMemory.empty(0.3, D), StepMemory.empty(0.3, D)
    memory.remember(data, [(path, 0.2), (flat, 0.1)])
    plain.remember(data)
    np.testing.assert_allclose(memory.moment, 0.3 * (0.7 * data.step_moment() + 0.2 * path + 0.1 * flat))
    assert memory.weighted_steps == plain.weighted_steps


def round_trip(memory):
    data, arrays = pack(memory.state())
    return StateReader(unpack(data, arrays), "memory")


def test_the_memory_round_trips_and_crafted_sums_are_refused():
    memory = StepMemory.empty(0.3, D)
    k, weights = steps(2)
    memory.remember(vb.GFAData.from_controllers(k, PHI, weights, GROUPS))
    again = StepMemory.read(round_trip(memory), 0.3, D)
    np.testing.assert_array_equal(again.moment, memory.moment)
    assert (again.weighted_steps, again.log_2pi_s) == (memory.weighted_steps, memory.log_2pi_s)
    crafted = StepMemory(0.3, memory.moment.copy(), memory.weighted_steps)
    crafted.moment[0, 1] += 1.0
    with pytest.raises(ValueError, match=r"memory\.moment must be symmetric positive semi-definite"):
        StepMemory.read(round_trip(crafted), 0.3, D)
    crafted = StepMemory(0.3, -np.eye(D), 1.0)
    with pytest.raises(ValueError, match=r"memory\.moment must be symmetric positive semi-definite"):
        StepMemory.read(round_trip(crafted), 0.3, D)
    crafted = StepMemory(0.3, memory.moment, 0.0)
    with pytest.raises(ValueError, match=r"memory.weighted_steps must be > 0 \(or 0 with a zero moment\)"):
        StepMemory.read(round_trip(crafted), 0.3, D)


def test_bad_sums_are_refused():
    with pytest.raises(ValueError, match=r"moment must be a finite symmetric \(7, 7\) matrix"):
        vb.GFAData.from_moment(np.ones((6, 6)), 1.0, 0.0, GROUPS, P)
    with pytest.raises(ValueError, match="weighted_steps must be finite and > 0"):
        vb.GFAData.from_moment(np.eye(D), 0.0, 0.0, GROUPS, P)


def test_the_oas_weight_of_small_cases_worked_by_hand():
    from groupps.algorithms.memory import oas_weight

    # S = diag(2, 0): mu = 1, a = mean(S^2) = 1, so (a + mu^2) / ((n + 1)(a - mu^2 / 2)) = 4 / (n + 1)
    assert oas_weight(np.diag([2.0, 0.0]), 1) == 1.0
    assert oas_weight(np.diag([2.0, 0.0]), 9) == pytest.approx(0.4)
    assert oas_weight(3.0 * np.eye(4), 50) == 1.0  # already mu I
    # scale-free, also where the squared entries overflow (steps near the largest controller told)
    assert oas_weight(1e200 * np.diag([2.0, 0.0]), 9) == pytest.approx(0.4)


def test_shrinking_helps_where_the_samples_are_few_and_vanishes_where_they_are_many():
    """Draws of N(0, diag(v_g)) with two groups: with 30 samples in 60 dimensions the shrunk moment
    is much nearer the truth than the sample moment; with 20000 samples in 6 it is left alone."""
    rng = np.random.default_rng(0)
    for d, n, better in ((60, 30, True), (6, 20000, False)):
        grouping = as_grouping([list(range(d // 2)), list(range(d // 2, d))])
        truth = np.repeat([0.5, 2.0], d // 2)
        x = rng.standard_normal((n, d)) * np.sqrt(truth)
        memory = StepMemory(1.0, x.T @ x, float(n), 0.0, float(n), float(n))  # n rollouts of weight 1
        assert memory.effective_samples(1) == pytest.approx(n)
        raw = np.linalg.norm(memory.moment / n - np.diag(truth))
        shrunk = np.linalg.norm(memory.shrunk_moment(grouping, 1) / n - np.diag(truth))
        if better:
            assert shrunk < 0.5 * raw
        else:
            assert shrunk == pytest.approx(raw, rel=0.05)


def test_the_effective_samples_of_equal_iterations_are_mu_eff_p_times_2_minus_c_over_c():
    from groupps.weighting import rank_weights

    rate, weights = 0.3, rank_weights(15)
    memory = StepMemory.empty(rate, D)
    k = np.random.default_rng(1).standard_normal((15, D, P))
    for _ in range(80):
        memory.remember(vb.GFAData.from_controllers(k, PHI, weights, as_grouping(GROUPS)))
    mu_eff = weights.sum() ** 2 / np.sum(weights**2)
    assert memory.effective_samples(P) == pytest.approx(mu_eff * P * (2 - rate) / rate, rel=1e-6)


def test_the_counts_round_trip_are_absent_in_older_memories_and_crafted_ones_are_refused():
    memory = StepMemory.empty(0.3, D)
    k, weights = steps(5)
    memory.remember(vb.GFAData.from_controllers(k, PHI, weights, GROUPS))
    again = StepMemory.read(round_trip(memory), 0.3, D)
    assert (again.rollout_weights, again.rollout_weight_squares) == (
        memory.rollout_weights,
        memory.rollout_weight_squares,
    )
    older = round_trip(memory)
    del older.tree["rollout_weights"], older.tree["rollout_weight_squares"]
    assert StepMemory.read(older, 0.3, D).rollout_weights == 0.0
    crafted = StepMemory(0.3, memory.moment, memory.weighted_steps, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match=r"memory\.rollout_weights must both be >= 0, and > 0 together"):
        StepMemory.read(round_trip(crafted), 0.3, D)


def test_a_moment_is_symmetric_to_rounding_at_its_own_scale():
    # summed from steps of 1e12: its diagonal is 1e24, and rounding leaves the transposed
    # off-diagonal entries 2% apart at 1e-6, far below the matrix's precision
    moment = np.array([[1.31742314e24, 1.82732692e-06], [1.78726949e-06, 3.20599640e24]])
    data = vb.GFAData.from_moment(moment, 3.6, 0.0, [[0], [1]], 3)
    assert np.all(np.isfinite(data.step_moment()))
    asymmetric = np.array([[1.0e24, 1.0e14], [0.0, 1.0e24]])  # apart by 1e-10 of the scale
    with pytest.raises(ValueError, match=r"moment must be a finite symmetric \(2, 2\) matrix"):
        vb.GFAData.from_moment(asymmetric, 3.6, 0.0, [[0], [1]], 3)
