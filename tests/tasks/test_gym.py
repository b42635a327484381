"""Any gymnasium environment with a Box action space as a task."""

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from groupps.algorithms import GrouPS
from groupps.tasks import make_task
from groupps.tasks.gym import GymTask, positive_weights


def test_positive_weights_are_standardised_and_positive():
    g = np.array([-100.0, -50.0, -75.0])
    w = positive_weights(g)
    assert np.all(w > 0) and w.max() == 1.0
    np.testing.assert_allclose(positive_weights(1000 * g), w)  # invariant to the reward's scale


def test_state_features_on_a_classic_control_environment():
    assert isinstance(make_task("gym-state:Pendulum-v1"), GymTask)
    task = GymTask("Pendulum-v1", features="state", seed=0)
    assert task.state_features
    assert task.action_dim == 1 and task.features.shape[1] == 4  # cos, sin, angular velocity, bias
    opt = GrouPS(task.features, task.groupings["one"], latent_dim=1, population_size=8, keep=4, seed=0)
    k = opt.ask()
    returns, seen = task.rollout(k)
    assert returns.shape == (8,) and np.all(returns > 0)
    assert seen.shape == (8, 200, 4) and np.all(seen[..., -1] == 1.0)
    assert np.abs(seen[..., :3]).max() <= 1.0 + 1e-12  # cos, sin and velocity scaled by their bounds
    assert np.abs(seen[..., 2]).max() > 0  # the pendulum moved
    opt.tell(k, returns, features=seen)
    assert np.all(np.isfinite(opt.mean))


def test_time_features_are_open_loop_and_seeded():
    a, b = GymTask("Pendulum-v1", horizon=50, seed=3), GymTask("Pendulum-v1", horizon=50, seed=3)
    k = np.random.default_rng(0).standard_normal((3, 1, 10))
    np.testing.assert_array_equal(a.episodes(k)[0], b.episodes(k)[0])
    assert a.evaluate(k[0])["negative_return"] > 0  # Pendulum's rewards are negative


def test_bad_environments():
    with pytest.raises(ValueError, match="a one-dimensional Box is needed"):
        GymTask("CartPole-v1")
    with pytest.raises(ValueError, match="cannot make gymnasium environment"):
        GymTask("NoSuchEnv-v0")
