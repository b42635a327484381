"""A small problem with a known optimum, and a run on the valley, shared by the optimisers' tests."""

import numpy as np
import pytest

from groupps import GrouPS
from groupps.algorithms.groups import profile
from groupps.features import gaussian_time_features
from groupps.state import StateReader
from groupps.tasks.valley import ValleyTask

PHI = gaussian_time_features(15, np.linspace(0, 16, 5), 3.0)  # (T=15, p=5)
TARGET = np.array([[1.0, -0.5, 0.3, 0.8, -1.0], [0.2, 0.4, -0.6, 0.0, 0.5], [-0.7, 0.1, 0.9, -0.3, 0.2]])


def shaped(d, p):
    """Features and a grouping that give controllers of shape (d, p)."""
    return np.ones((1, p)), [list(range(d))]


def quadratic_return(controllers):
    """Positive return with its optimum at TARGET, shape (H,)."""
    return np.exp(-np.sum((controllers - TARGET) ** 2, axis=(1, 2)) / 4)


def run_step_size(returns_of, iterations, profile_name, step_size, **settings):
    """GrouPS (two groups of three rows, K = 2, seed 0, initial variance 0.1) at a profile and step
    size, run for ``iterations``; returns it and sigma before and after every update."""
    opt = GrouPS(PHI, [[0, 1], [2]], profile(profile_name), latent_dim=2, seed=0, initial_variance=0.1,
                 step_size=step_size, **settings)  # fmt: skip
    sigmas = [opt.sigma]
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, returns_of(k))
        sigmas.append(opt.sigma)
    return opt, np.array(sigmas)


def run_on_valley(profile_name, iterations, condition=30.0, **settings):
    """GrouPS on `valley-36` (at ``condition``) with the true groups, seed 1, at a profile with
    ``settings`` replacing its own, run for ``iterations``; returns the task and the optimiser."""
    task = ValleyTask(condition=condition)
    config = profile(profile_name).replace(**settings).scaled_exploration(task.exploration_scale)
    opt = GrouPS(task.features, task.groupings["true"], config, seed=1)
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, task.returns(k))
    return task, opt


def resumed_beside_straight(run_on_valley, path, iterations=5, more=3):
    """A valley run (``run_on_valley(iterations)`` gives the task and the optimiser) saved to
    ``path`` after ``iterations`` and loaded, and the same run straight, both told ``more``
    updates; returns the stopped optimiser, the resumed one and the straight one."""
    task, stopped = run_on_valley(iterations)
    _, straight = run_on_valley(iterations)
    stopped.save(path)
    resumed = GrouPS.load(path)
    for opt in (resumed, straight):
        for _ in range(more):
            k = opt.ask()
            opt.tell(k, task.returns(k))
    return stopped, resumed, straight


def refuses_damage(run_on_valley, state, field, damages):
    """Each of ``damages`` (a dict of replaced entries, and the text the error must name) put
    into ``state[field]`` is refused by a fresh valley optimiser's ``restore_state``."""
    for damage, message in damages:
        damaged = {**state, field: {**state[field], **damage}}
        with pytest.raises(ValueError, match=message):
            run_on_valley(0)[1].restore_state(StateReader(damaged, "state"))


def anisotropy_under_random_selection(method, seed, **settings):
    """Largest over median eigenvalue of ``W W^T + diag(1/tau)`` after 40 updates on returns that
    ignore the controllers, D = 60, 5 time features; ``settings`` change the default's."""
    from groupps.algorithms import optimizer_class

    phi = gaussian_time_features(20, np.linspace(0, 21, 5), 3.0)
    rng = np.random.default_rng(seed)
    opt = optimizer_class(method)(phi, [list(range(30)), list(range(30, 60))], seed=seed, **settings)
    for _ in range(40):
        k = opt.ask()
        opt.tell(k, rng.random(len(k)) + 1)
    values = np.linalg.eigvalsh(opt.w @ opt.w.T + np.diag(1 / opt.tau[opt.grouping.group_of]))
    return values[-1] / np.median(values)


def scaled_quadratic_run(scale, iterations=12, **settings):
    """GrouPS on a quadratic task whose controllers are in units ``scale`` times smaller (the
    optimum and the start variance scaled to match), ``settings`` replacing the default's; the
    means after each update (iterations, 6, 4), in the task's own units."""
    rng = np.random.default_rng(5)
    optimum = rng.standard_normal((6, 4))
    phi = np.linalg.qr(rng.standard_normal((10, 4)))[0] * np.sqrt(10)
    opt = GrouPS(
        phi,
        [[0, 1, 2], [3, 4, 5]],
        latent_dim=2,
        seed=3,
        tol=None,
        initial_variance=0.5 * scale**2,
        **settings,
    )
    means = []
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, np.exp(-np.sum((k / scale - optimum) ** 2, axis=(1, 2)) / 10))
        means.append(opt.mean / scale)
    return np.array(means)
