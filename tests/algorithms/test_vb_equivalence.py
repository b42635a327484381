"""The vectorised VB sweep equals the straightforward loop version (vb_reference.py)."""

from dataclasses import asdict, fields

import numpy as np
import pytest

from groupps.algorithms import vb

from .test_vb import GROUPINGS, make_problem
from .vb_reference import sweep as reference_sweep

ARRAYS = [f.name for f in fields(vb.GFAPosterior) if f.name != "elbo"]


@pytest.mark.parametrize("grouping", GROUPINGS)
@pytest.mark.parametrize("shared_features", [True, False])
def test_vectorised_sweeps_equal_the_loop_version(grouping, shared_features):
    data, priors, post = make_problem(GROUPINGS[grouping], seed=4, shared_features=shared_features)
    q = {name: value for name, value in asdict(post).items() if name in ARRAYS}
    prior = {f.name: getattr(priors, f.name) for f in fields(vb.Priors)}
    phi = np.array(data.features)
    groups = [list(g) for g in data.grouping.groups]
    for _ in range(3):
        post = vb.sweep(post, data, priors)
        q = reference_sweep(data.actions, phi, data.weights, groups, prior, q)
        for name in ARRAYS:
            np.testing.assert_allclose(getattr(post, name), q[name], rtol=1e-9, atol=1e-12, err_msg=name)
