"""Exploration that learns: rank weights and cumulative step-size adaptation, on cases with known
answers, and the paper's and the classic (until 0.3.0 the default) profiles unchanged."""

import numpy as np
import pytest

from groupps import BimanualReaching, GrouPS
from groupps.algorithms import pepper
from groupps.algorithms.groups import profile
from groupps.algorithms.pepper import PePPEr
from groupps.algorithms.step_size import CumulativeStepSize, effective_sample_size, whiten
from groupps.features import gaussian_time_features
from groupps.weighting import best_rollouts, rank_weights

from .problems import run_step_size

PHI = gaussian_time_features(15, np.linspace(0, 16, 5), 3.0)  # (T=15, p=5)


def test_rank_weights_are_cmas_and_invariant_to_a_monotone_transform():
    w = rank_weights(15)
    raw = np.log(15.5) - np.log(np.arange(1, 16))
    np.testing.assert_allclose(w, raw / raw.mean())
    assert np.all(np.diff(w) < 0) and w[-1] > 0
    returns = np.random.default_rng(0).uniform(0.1, 2.0, 30)
    for transformed in (np.exp(5 * returns), returns**3 + 1e-9, np.log1p(returns)):
        index, weights = best_rollouts(returns, 15, "kept", "rank")
        other_index, other_weights = best_rollouts(transformed, 15, "kept", "rank")
        np.testing.assert_array_equal(index, other_index)
        np.testing.assert_array_equal(weights, other_weights)
    assert not np.allclose(best_rollouts(returns, 15, "kept")[1], best_rollouts(returns**3, 15, "kept")[1])
    assert effective_sample_size(w) == pytest.approx(w.sum() ** 2 / np.sum(w**2))


def test_whitening_makes_samples_of_the_search_covariance_standard_normal():
    rng = np.random.default_rng(1)
    w, noise = rng.standard_normal((4, 2)), rng.uniform(0.1, 1.0, 4)
    samples = w @ rng.standard_normal((2, 20000)) + np.sqrt(noise)[:, None] * rng.standard_normal((4, 20000))
    np.testing.assert_allclose(np.cov(whiten(samples, w, noise)), np.eye(4), atol=0.05)


def test_csa_keeps_sigma_under_random_selection():
    """Shifts drawn as under random selection, N(0, I / mu_eff): sigma's log drifts by little."""
    rng = np.random.default_rng(2)
    logs = []
    for _ in range(20):
        csa = CumulativeStepSize(55)
        for _ in range(100):
            csa.update(rng.standard_normal(55) / np.sqrt(8.0), mu_eff=8.0)
        logs.append(np.log(csa.sigma))
    assert abs(np.mean(logs)) < 0.25


def test_csa_changes_sigma_by_at_most_a_factor_e_per_update():
    """A shift far outside the search distribution (controllers told that it did not draw) would
    overflow exp; pycma clips the change of log sigma at 1, and so does this."""
    csa = CumulativeStepSize(5)
    assert csa.update(np.full(5, 1e6), mu_eff=8.0) == pytest.approx(np.e, rel=1e-12)
    assert csa.update(np.full(5, 1e100), mu_eff=8.0) == pytest.approx(np.e**2, rel=1e-12)


def _run(returns_of, iterations=25, step_size="csa", **kwargs):
    """The classic profile with CSA (or ``step_size``, and ``kwargs``), so that step-size control
    acts alone."""
    return run_step_size(returns_of, iterations, "classic", step_size, **kwargs)


def test_csa_grows_sigma_on_a_linear_slope_and_shrinks_it_at_an_optimum():
    slope = np.random.default_rng(3).standard_normal((3, 5))
    _, growing = _run(lambda k: np.exp(np.einsum("dp,hdp->h", slope, k) / 10))
    assert growing[-1] > 3.0 and np.all(np.diff(growing[5:]) > 0)
    _, shrinking = _run(lambda k: np.exp(-np.sum(k**2, axis=(1, 2))))  # the optimum is the start, M = 0
    assert shrinking[-1] < 0.5


def test_sigma_scales_what_ask_draws_and_the_fit_sees_unit_scale():
    slope = np.random.default_rng(3).standard_normal((3, 5))
    opt, sigmas = _run(lambda k: np.exp(np.einsum("dp,hdp->h", slope, k) / 10), iterations=10)
    k = np.stack([opt.ask() for _ in range(200)]).reshape(-1, 3, 5)
    spread = (opt.w**2).sum(axis=1) + 1.0 / opt.tau[opt.grouping.group_of]  # per row at unit scale
    np.testing.assert_allclose(k.var(axis=0).mean(axis=1), sigmas[-1] ** 2 * spread, rtol=0.1)


@pytest.mark.parametrize("step_size", ["csa", "tpa"])
def test_step_size_checkpoint_resumes_exactly(tmp_path, step_size):
    slope = np.random.default_rng(3).standard_normal((3, 5))

    def returns_of(k):
        return np.exp(np.einsum("dp,hdp->h", slope, k) / 10)

    straight, _ = _run(returns_of, iterations=8, step_size=step_size, weights="rank")
    opt, _ = _run(returns_of, iterations=4, step_size=step_size, weights="rank")
    opt.save(tmp_path / "opt.ckpt")
    resumed = GrouPS.load(tmp_path / "opt.ckpt")
    for _ in range(4):
        k = resumed.ask()
        resumed.tell(k, returns_of(k))
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    assert resumed.sigma == straight.sigma


@pytest.mark.parametrize(
    ("method", "name", "grouping", "expected_sum", "expected_distance"),
    [
        (GrouPS, "classic", "four", -6.188368012221909, 97.91446708167383),
        (GrouPS, "paper", "four", -1.3384656107941995, 188.68229886923208),
        (PePPEr, "classic", "one", -3.793165666889193, 98.65424330523068),
        (PePPEr, "paper", "one", 9.341895036896588, 191.08313153470178),
        (GrouPS, "unmirrored", "four", -6.147172818763747, 83.43266580623632),
        (PePPEr, "unmirrored", "one", -9.349771774743447, 82.05623865035732),
        (GrouPS, "es", "four", 0.2388570761032236, 124.8566667964611),
        (PePPEr, "es", "one", 1.7316127392833147, 112.77525068268548),
        (GrouPS, "moment", "four", 0.37674533604491867, 123.81080396130541),
        (PePPEr, "moment", "one", 0.17385678737343646, 111.13140509293504),
        (GrouPS, "default", "four", 0.37674533604491867, 123.81080396130541),
        (PePPEr, "default", "one", 1.8456340031001863, 109.88960771091723),
    ],
)
def test_the_paper_classic_and_unmirrored_profiles_give_the_numbers_they_gave_before(
    method, name, grouping, expected_sum, expected_distance
):
    """Five updates on the Fig. 4 task, seed 7: the values the code gave before rank weights and step sizes
    existed (GrouPS's computed with the commit before them, cf5e2d6; PePPEr's with 0.3.0, when
    ``classic`` was ``default``), ``unmirrored``'s when it was the default (1a6effd), ``es``'s when
    mirrored sampling joined the default (fc84bc3), ``moment``'s when it was the default with the
    levers of progress (0.5.0) and the default's when the curvature fitted as factors joined it (in
    five updates GrouPS's factors have earned no share yet, so it is ``moment``'s), to the last bit
    on the machine that computed them. Other CPUs change the last bits
    (OpenBLAS picks its kernels by instruction set, numba compiles the VB kernels for the host: 4e-11
    relative after five updates on an AMD EPYC without AVX-512), so they are compared at 1e-9, far below
    what any change of the algorithm moves.
    """
    task = BimanualReaching()
    profiles = {GrouPS: profile, PePPEr: pepper.PROFILES.__getitem__}[method]
    opt = method(task.features, task.groupings[grouping], profiles(name), seed=7)
    for _ in range(5):
        k = opt.ask()
        opt.tell(k, task.returns(k))
    assert float(np.sum(opt.mean)) == pytest.approx(expected_sum, rel=1e-9)
    assert task.evaluate(opt.mean)["summed_distance"] == pytest.approx(expected_distance, rel=1e-9)


def test_bad_exploration_settings():
    with pytest.raises(ValueError, match="weights must be 'returns' or 'rank'"):
        GrouPS(PHI, [[0, 1, 2]], weights="softmax")
    with pytest.raises(ValueError, match="step_size must be 'none' or 'csa' or 'tpa'"):
        GrouPS(PHI, [[0, 1, 2]], step_size="msr")
    with pytest.raises(ValueError, match="the shift must have 4 entries"):
        CumulativeStepSize(4).update(np.zeros(5), mu_eff=2.0)


@pytest.mark.parametrize("step_size", ["csa", "tpa"])
def test_pepper_takes_the_same_levers(step_size):
    slope = np.random.default_rng(3).standard_normal((3, 5))
    opt = PePPEr(
        PHI, [[0, 1, 2]], latent_dim=2, seed=0, initial_variance=0.1, weights="rank", step_size=step_size
    )
    for _ in range(15):
        k = opt.ask()
        opt.tell(k, np.exp(np.einsum("dp,hdp->h", slope, k) / 10))
    assert opt.config.weights == "rank" and opt.sigma > 2.0


def test_the_default_is_classic_with_every_lever_and_relative_priors_and_memory_is_es_unshrunk():
    default, classic, memory, es = profile("default"), profile("classic"), profile("memory"), profile("es")
    levers = {"weights": "rank", "step_size": "csa", "memory": 0.3, "memory_shrinkage": True}
    assert es == classic.replace(**levers, mirrored=True, relative_priors=True)
    assert default == es.replace(
        mean_start="kept",
        path_weight=0.2,
        path_rate=0.03,
        path_share="curvature",
        flat_share=0.3,
        flat_estimate="factors",
        flat_gate="path-from-start",
        flat_evidence="earned",
    )
    assert profile("unmirrored") == es.replace(mirrored=False)
    assert memory == es.replace(memory_shrinkage=False, mirrored=False)
    assert GrouPS(PHI, [[0, 1], [2]], seed=0).config == default  # the keyword defaults are the profile


def test_the_adaptive_profile_is_the_classic_one_with_both_levers():
    adaptive, classic = profile("adaptive"), profile("classic")
    assert adaptive == classic.replace(weights="rank", step_size="csa")
    opt = GrouPS(PHI, [[0, 1], [2]], adaptive, seed=0)
    assert opt.config.weights == "rank" and opt.step_size is not None
