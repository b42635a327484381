"""Mirrored sampling: every mirrored controller is the mirror image of a drawn one about the mean,
for GrouPS, PePPEr and the CMA-ES variants; without it nothing changes (the golden test of
``test_step_size.py``). A checkpoint of a mirrored search resumes exactly (``test_checkpoint.py``)."""

import numpy as np
import pytest

from groupps.algorithms import make_optimizer
from groupps.algorithms.cmaes import CMAES

from .problems import PHI, quadratic_return, shaped

GROUPING = [[0, 1], [2, 3]]


@pytest.mark.parametrize("name", ["groups", "pepper"])
@pytest.mark.parametrize("population", [3, 8, 31])
def test_latent_search_mirrors_the_first_half_about_the_mean(name, population):
    opt = make_optimizer(name, PHI, GROUPING, population_size=population, seed=1, keep=2)
    opt.tell(opt.ask(), np.arange(1.0, population + 1))  # after an update sigma is not 1
    assert opt.sigma != 1.0
    half = (population + 1) // 2
    steps = opt.ask() - opt.mean
    np.testing.assert_allclose(steps[half:], -steps[: population - half], atol=1e-12)
    assert len({tuple(s.ravel()) for s in np.round(steps[:half], 12)}) == half  # the draws differ
    assert opt.config.mirrored  # the default
    unmirrored = make_optimizer(
        name, PHI, GROUPING, profile="unmirrored", population_size=population, seed=1, keep=2
    )
    assert len({tuple(s.ravel()) for s in np.round(unmirrored.ask() - unmirrored.mean, 12)}) == population


@pytest.mark.parametrize(
    ("variant", "population"),
    [(v, h) for v in ("full", "sep", "vkd") for h in (4, 9, 30) if (v, h) != ("vkd", 9)],  # vkd: even only
)
def test_cmaes_mirrors_half_the_population(variant, population):
    opt = CMAES(*shaped(3, 5), population_size=population, seed=2, variant=variant, mirrored=True)
    k = opt.ask()
    opt.tell(k, quadratic_return(k))
    steps = (opt.ask() - opt.mean).reshape(population, -1)
    # pycma does not put the mirror of a draw at a fixed place: count the pairs that sum to zero
    sums = np.linalg.norm(steps[:, None] + steps[None], axis=2) / np.linalg.norm(steps, axis=1).max()
    pairs = int(np.sum(np.triu(sums < 1e-9, 1)))
    assert pairs == population // 2
    assert opt.es.sp.lam_mirr == population // 2


def test_mirrored_cmaes_refuses_mirror_options_given_twice():
    with pytest.raises(ValueError, match="mirrored sets pycma's CMA_mirrors"):
        CMAES(*shaped(3, 5), mirrored=True, options={"CMA_mirrors": 0.2})
    with pytest.raises(ValueError, match="mirrored VkD-CMA-ES needs an even population, got 9"):
        CMAES(*shaped(3, 5), mirrored=True, variant="vkd", population_size=9)
    with pytest.raises(ValueError, match="mirrored must be True or False, got 1"):
        CMAES(*shaped(3, 5), mirrored=1)
    with pytest.raises(ValueError, match="mirrored must be True or False, got 'yes'"):
        make_optimizer("groups", *shaped(3, 5), mirrored="yes")


def test_the_sample_size_of_a_mirrored_shift_counts_a_pair_by_its_weight_difference():
    from groupps.algorithms.step_size import effective_sample_size, mirrored_sample_size

    s, t = np.array([[1.0, -2.0], [0.5, 3.0]]), np.array([[0.3, 0.1], [-1.0, 2.0]])
    steps, weights = np.stack([s, t, -s]), np.array([3.0, 1.0, 2.0])
    # the pair (s, -s) adds (3 - 2) s to the shift, t adds 1 t: (3 + 1 + 2)^2 / (1^2 + 1^2)
    assert mirrored_sample_size(steps, weights) == pytest.approx(36 / 2)
    unmirrored = np.stack([s, t, 2 * s])
    assert mirrored_sample_size(unmirrored, weights) == effective_sample_size(weights)
    # a pair kept with equal weights cancels exactly: the shift is 0, and mu_eff stays finite
    equal = np.array([1.0, 1.0])
    assert mirrored_sample_size(np.stack([s, -s]), equal) == effective_sample_size(equal)


@pytest.mark.parametrize("population", [1, 2, 7, 30])
def test_the_pairs_in_the_order_of_ask_count_as_the_general_search_counts_them(population):
    """ask puts step i + ceil(H/2) opposite step i, which is checked directly; interleaved, the same
    pairs (and the unpaired middle step) go through the general search. A zero step is no mirror.
    (That the default's numbers did not change is the golden test of ``test_step_size.py``.)"""
    from groupps.algorithms.step_size import mirrored_sample_size

    rng = np.random.default_rng(population)
    half, pairs = (population + 1) // 2, population // 2
    drawn = rng.standard_normal((half, 3, 4))
    weights = rng.uniform(0, 2, population) * (rng.random(population) < 0.7)
    weights[0] = 1.0
    in_ask_order = np.concatenate([drawn, -drawn[:pairs]])
    order = [i for pair in zip(range(pairs), range(half, population), strict=True) for i in pair]
    order += list(range(pairs, half))
    interleaved = in_ask_order[order]
    np.testing.assert_array_equal(interleaved[1 : 2 * pairs : 2], -interleaved[: 2 * pairs : 2])
    expected = mirrored_sample_size(interleaved, weights[order])
    assert mirrored_sample_size(in_ask_order, weights) == pytest.approx(expected, rel=1e-12)
    if pairs:
        in_ask_order[0] = in_ask_order[half] = 0.0
        expected = mirrored_sample_size(in_ask_order[order], weights[order])
        assert mirrored_sample_size(in_ask_order, weights) == pytest.approx(expected, rel=1e-12)


def test_equal_returns_with_return_weights_keep_a_mirrored_step_size_finite():
    opt = make_optimizer("groups", PHI, GROUPING, weights="returns", population_size=4, keep=4, seed=0)
    k = opt.ask()
    opt.tell(k, np.ones(4))  # every pair kept with the same weight: the mean does not move
    assert np.isfinite(opt.sigma) and np.all(np.isfinite(opt.step_size.path))


def test_under_random_selection_the_mirrored_step_size_keeps_far_more_of_its_scale():
    """Returns that ignore the controllers, 40 updates: counting the mirrors, sigma ends near 0.8;
    without, CSA takes the pairs' cancelling steps for a converged search and ends near 0.4."""
    from groupps.algorithms.step_size import effective_sample_size
    from groupps.features import gaussian_time_features

    phi = gaussian_time_features(20, np.linspace(0, 19, 5), 3.0)

    def final_log_sigma(counted, seed):
        opt = make_optimizer("groups", phi, [list(range(6)), list(range(6, 12))], seed=seed)
        if not counted:
            opt._shift_sample_size = lambda steps, index, weights: effective_sample_size(weights)
        rng = np.random.default_rng(100 + seed)
        for _ in range(40):
            k = opt.ask()
            opt.tell(k, rng.uniform(1, 2, len(k)))
        return np.log(opt.sigma)

    counted = np.mean([final_log_sigma(True, seed) for seed in range(3)])
    ignored = np.mean([final_log_sigma(False, seed) for seed in range(3)])
    assert counted > ignored + np.log(1.5)
