"""The valley task: its optimum in a group-sparse span, a cost exactly `condition` times steeper
across the valley than along it (checked against the Kronecker form of its Hessian), the exploration
scale's rule checked by Monte Carlo, and bad options refused."""

import numpy as np
import pytest

from groupps.tasks import ValleyTask, make_task
from groupps.tasks.synergy import SynergyTask
from groupps.tasks.valley import SYNERGY_START_EXCESS, cosine_features


def test_cosine_features_are_orthonormal_up_to_the_number_of_steps():
    phi = cosine_features(25, 11)
    np.testing.assert_allclose(phi.T @ phi, 25 * np.eye(11), atol=1e-12)
    with pytest.raises(ValueError, match="at most n_steps"):
        cosine_features(5, 6)


def test_valley_optimum_lies_in_the_group_sparse_span_of_the_synergies():
    task = ValleyTask()
    assert task.action_dim == 36 and task.groupings["true"].n_groups == 5
    assert task.evaluate(task.optimum) == {"relative_error": 0.0, "return": 1.0}
    assert task.evaluate(np.zeros_like(task.optimum))["relative_error"] == pytest.approx(1.0)
    residual = task.optimum - task.synergies @ np.linalg.lstsq(task.synergies, task.optimum, rcond=None)[0]
    np.testing.assert_allclose(residual, 0, atol=1e-12)
    for k, pattern in enumerate(task.patterns):
        active = [m for m in range(5) if np.any(task.synergies[8 * m : 8 * m + 8, k] != 0)]
        assert tuple(active) == pattern  # the extra group (index 4) holds no synergy
    np.testing.assert_allclose(np.sqrt(np.mean((task.features @ task.optimum.T) ** 2)), 1.0)


@pytest.mark.parametrize("basis", ["orthonormal", "gaussian"])
def test_valley_cost_is_the_kronecker_quadratic_form(basis):
    task = ValleyTask(condition=30.0, basis=basis)
    rng = np.random.default_rng(0)
    k = task.optimum + rng.standard_normal((3, 36, 11))
    basis = np.linalg.qr(task.synergies)[0]
    metric = basis @ basis.T + 30.0 * (np.eye(36) - basis @ basis.T)
    hessian = np.kron(metric, task.features.T @ task.features)  # vec in row-major (d, p) order
    delta = (k - task.optimum).reshape(3, -1)
    norm = task.optimum.ravel() @ hessian @ task.optimum.ravel()
    expected = np.einsum("hi,ij,hj->h", delta, hessian, delta) / norm
    np.testing.assert_allclose(task.relative_error(k), expected, rtol=1e-10)


def test_valley_is_condition_times_steeper_across_than_along():
    task = ValleyTask(condition=100.0)
    rng = np.random.default_rng(1)
    along = task.synergies @ rng.standard_normal((2, 11))
    across = rng.standard_normal((36, 11))
    across -= task.synergies @ np.linalg.lstsq(task.synergies, across, rcond=None)[0]
    along, across = along / np.linalg.norm(along), across / np.linalg.norm(across)
    e_along = task.relative_error((task.optimum + along)[None])[0]
    e_across = task.relative_error((task.optimum + across)[None])[0]
    assert e_across / e_along == pytest.approx(100.0, rel=1e-9)


@pytest.mark.parametrize("name", ["valley-36", "valley-72"])
def test_exploration_scale_makes_a_first_rollout_as_much_worse_as_on_the_synergy_task(name):
    task = make_task(name)
    rng = np.random.default_rng(2)
    k = rng.standard_normal((4000, *task.optimum.shape)) * np.sqrt(task.exploration_scale)
    excess = task.relative_error(k).mean() - 1.0
    assert excess == pytest.approx(SYNERGY_START_EXCESS, rel=0.03)
    synergy = SynergyTask()
    synergy_excess = synergy.relative_error(rng.standard_normal((4000, 16, 11))).mean() - 1.0
    assert synergy_excess == pytest.approx(SYNERGY_START_EXCESS, rel=0.03)


def test_valley_family_sizes_and_bad_options():
    assert [make_task(f"valley-{d}").action_dim for d in (36, 72, 144)] == [36, 72, 144]
    assert make_task("valley-72").groupings["true"].groups[-1] == tuple(range(64, 72))
    with pytest.raises(ValueError, match="condition"):
        ValleyTask(condition=0.0)
    with pytest.raises(ValueError, match="basis"):
        ValleyTask(basis="fourier")
    # the knobs are task options of the registered names
    assert make_task("valley-36", {"basis": "gaussian", "condition": 100}).condition == 100.0
    with pytest.raises(ValueError, match="noise"):
        ValleyTask(noise=-0.1)
