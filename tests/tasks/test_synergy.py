"""The synergy task: its optimum where the documentation says, positive returns that ignore the
idle dimensions and peak at the optimum, mean-preserving seeded noise, and subspace angles on a
planted case."""

import numpy as np
import pytest

from groupps.tasks import SynergyTask
from groupps.tasks.synergy import default_patterns, subspace_angles_deg


def test_synergy_optimum_is_where_the_documentation_says():
    task = SynergyTask()
    assert task.action_dim == 16 and task.patterns == default_patterns(4, 2) == ((0, 1), (1, 2))
    assert task.evaluate(task.optimum) == {"relative_error": 0.0, "return": 1.0}
    assert task.evaluate(np.zeros_like(task.optimum))["return"] == pytest.approx(np.exp(-3.0))
    # K* = W* C*: the relevant rows lie in span(W*), with W*'s columns non-zero only in their groups
    relevant = task.optimum[:12]
    residual = relevant - task.synergies @ np.linalg.lstsq(task.synergies, relevant, rcond=None)[0]
    np.testing.assert_allclose(residual, 0, atol=1e-12)
    for k, pattern in enumerate(task.patterns):
        active = [m for m in range(4) if np.any(task.synergies[3 * m : 3 * m + 3, k] != 0)]
        assert tuple(active) == pattern
    np.testing.assert_allclose(np.sqrt(np.mean((task.features @ relevant.T) ** 2)), 1.0)


def test_synergy_returns_are_positive_ignore_idle_dimensions_and_peak_at_the_optimum():
    task = SynergyTask()
    rng = np.random.default_rng(2)
    k = task.optimum + rng.standard_normal((50, 16, 11))
    returns = task.returns(k)
    assert np.all(returns > 0) and np.all(returns < 1)
    moved = k.copy()
    moved[:, 12:] += 5.0  # idle rows
    np.testing.assert_array_equal(task.returns(moved), returns)


def test_synergy_noise_is_mean_preserving_and_seeded():
    noisy = SynergyTask(noise=0.3, seed=5)
    k = np.broadcast_to(noisy.optimum * 0.5, (20000, 16, 11))
    clean = SynergyTask().returns(k[:1])[0]
    assert noisy.returns(k).mean() == pytest.approx(clean, rel=0.01)
    np.testing.assert_array_equal(
        SynergyTask(noise=0.3, seed=5).returns(k[:5]), SynergyTask(noise=0.3, seed=5).returns(k[:5])
    )
    with pytest.raises(ValueError, match="noise must be finite and >= 0"):
        SynergyTask(noise=-1)
    with pytest.raises(ValueError, match="patterns must be non-empty"):
        SynergyTask(patterns=[[0, 7]])


def test_subspace_recovery_on_a_planted_case():
    task = SynergyTask()
    rng = np.random.default_rng(3)
    rotation = np.linalg.qr(rng.standard_normal((2, 2)))[0]  # mixes the factors, keeps the span
    planted = np.hstack([3 * task.synergies @ rotation, 0.01 * rng.standard_normal((12, 4))])
    assert subspace_angles_deg(task.synergies, planted).max() < 1.0
    orthogonal = np.linalg.qr(np.hstack([task.synergies, rng.standard_normal((12, 2))]))[0][:, 2:]
    assert subspace_angles_deg(task.synergies, orthogonal).min() == pytest.approx(90.0)


def test_a_w_of_fewer_columns_than_the_synergies_does_not_span_them():
    task = SynergyTask()
    one_synergy = task.synergies[:, :1]  # exactly inside span(W*), but one direction of two
    angles = subspace_angles_deg(task.synergies, one_synergy)
    assert angles.shape == (2,)
    assert angles.max() == 90.0
    assert angles.min() == pytest.approx(0.0, abs=1e-6)
