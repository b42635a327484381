"""On the valley, the search's noise-free mean must not run away from its start: with the priors in
the paper's absolute units, the default's noise variance jumped towards 1 from a start of 0.0009
and its mean's error rose to 4 times its start by the 30th update (``docs/valley.md``)."""

import numpy as np
import pytest

from groupps.algorithms import make_optimizer
from groupps.algorithms.groups import profile as groups_profile
from groupps.tasks import make_task

BUILT_ON_THE_DEFAULT = ("default", "es", "unmirrored", "memory", "progress", "curvature", "moment")


def mean_errors(profile, condition, seed, updates=30):
    task = make_task("valley-36", {"condition": condition})
    opt = make_optimizer(
        "groups", task.features, task.groupings["true"], profile=profile, seed=seed,
        exploration_scale=task.exploration_scale,
    )  # fmt: skip
    errors = [task.evaluate(opt.mean)["relative_error"]]
    for _ in range(updates):
        k = opt.ask()
        opt.tell(k, task.returns(k))
        errors.append(task.evaluate(opt.mean)["relative_error"])
    return np.array(errors)


@pytest.mark.parametrize("profile", BUILT_ON_THE_DEFAULT)
@pytest.mark.parametrize("condition", [30.0, 100.0])
def test_the_mean_never_runs_away_from_its_start_on_the_valley(profile, condition):
    worst = max(float(np.max(e[1:] / e[0])) for e in (mean_errors(profile, condition, s) for s in range(10)))
    assert worst <= 1.5, (
        f"{profile} at condition {condition}: the mean's error reached {worst:.2f} x its start"
    )


def test_the_default_is_the_setting_the_valley_study_measured():
    """``docs/valley.md`` measured the default as ``curvature`` with these five settings."""
    assert groups_profile("default") == groups_profile("curvature").replace(
        path_rate=0.03,
        flat_share=0.3,
        flat_estimate="factors",
        flat_gate="path-from-start",
        flat_evidence="earned",
    )
