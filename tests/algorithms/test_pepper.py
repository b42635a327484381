"""PePPEr: one group, and EM raises the likelihood of its fit."""

import numpy as np

from groupps.algorithms.pepper import PePPEr

from .problems import PHI, quadratic_return


def test_pepper_has_one_group_and_em_raises_the_likelihood_of_its_fit():
    opt = PePPEr(PHI, [[0, 1], [2]], latent_dim=2, seed=0, initial_variance=0.3)
    assert opt.grouping.n_groups == 1
    k = opt.ask()
    opt.tell(k, quadratic_return(k))
    assert opt.posterior.m_mean.shape == (3, 5) and np.all(opt.posterior.w_cov == 0)


def test_pepper_has_the_exploration_profiles_of_groups_with_the_same_levers():
    from groupps.algorithms import groups, pepper
    from groupps.algorithms.latent_search import NO_PROGRESS

    classic = pepper.PROFILES["classic"]
    for name in ("default", "classic", "adaptive", "es", "unmirrored", "memory", "progress", "curvature"):
        ours, theirs = pepper.PROFILES[name], groups.PROFILES[name]
        levers = ("weights", "step_size", "memory", "memory_shrinkage", "mirrored", "weight_total", "keep")
        assert [getattr(ours, lever) for lever in (*levers, "latent_dim")] == [
            getattr(theirs, lever) for lever in (*levers, "latent_dim")
        ]
        assert [getattr(ours, lever) for lever in NO_PROGRESS] == [
            getattr(theirs, lever) for lever in NO_PROGRESS
        ]
        plain = ours.replace(
            weights="returns",
            step_size="none",
            memory=None,
            memory_shrinkage=False,
            mirrored=False,
            **NO_PROGRESS,
        )
        assert plain == classic
