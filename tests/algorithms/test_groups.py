import numpy as np
import pytest

from groupps import BimanualReaching, GrouPS
from groupps.algorithms import make_optimizer
from groupps.algorithms.activity import effective_latent_dim
from groupps.algorithms.groups import profile
from groupps.tasks import make_task

from . import problems


@pytest.fixture(scope="module")
def task():
    return BimanualReaching()


def learn(task, iterations, seed=0, grouping="four", **kwargs):
    opt = GrouPS(task.features, task.groupings[grouping], seed=seed, **kwargs)
    for _ in range(iterations):
        k = opt.ask()
        opt.tell(k, task.returns(k))
    return opt


def test_ask_shapes_and_the_exploration_variance(task):
    opt = GrouPS(
        task.features, task.groupings["four"], population_size=4000, keep=15, initial_variance=0.5, seed=1
    )
    k = opt.ask()
    assert k.shape == (4000, 12, 11)
    # E has variance 0.5 per entry; W Z adds sum_k W_dk^2 for row d.
    expected = 0.5 + (opt.w**2).sum(axis=1)
    np.testing.assert_allclose(k.var(axis=0).mean(axis=1), expected, rtol=0.06)


def test_same_seed_same_numbers_and_other_seed_other_numbers(task):
    a, b, c = learn(task, 5, seed=3), learn(task, 5, seed=3), learn(task, 5, seed=4)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.w, b.w)
    assert not np.allclose(a.mean, c.mean)


def test_default_profile_learns_the_bimanual_task(task):
    start = task.evaluate(np.zeros((12, 11)))["summed_distance"]
    finals = [task.evaluate(learn(task, 40, seed=s).mean)["summed_distance"] for s in range(3)]
    assert start > 216
    assert np.mean(finals) < 0.6 * start


def test_paper_profile_reproduces_the_divergence_of_w(task):
    """With resize 1.5 the fit returns most of W and the resize multiplies it: W grows geometrically,
    and the policy does not improve."""
    opt = GrouPS(task.features, task.groupings["four"], profile("paper"), seed=0)
    norms = [np.linalg.norm(opt.w)]
    for _ in range(30):
        k = opt.ask()
        opt.tell(k, task.returns(k))
        norms.append(np.linalg.norm(opt.w))
    growth = (norms[-1] / norms[10]) ** (1 / 20)
    assert 1.2 < growth < 1.5
    assert task.evaluate(opt.mean)["summed_distance"] > 150


def test_posterior_is_kept_and_the_elbo_rises(task):
    opt = learn(task, 3)
    elbo = np.array(opt.posterior.elbo)
    assert np.all(np.diff(elbo) >= -1e-9 * np.abs(elbo[1:]))
    policy = opt.policy()
    assert policy["M"].shape == (12, 11) and policy["W"].shape == (12, 6)
    assert policy["tau"].shape == (4,) and policy["alpha"].shape == (4, 6)


def test_state_dependent_features_are_accepted(task):
    opt = GrouPS(task.features, task.groupings["arms"], seed=0)
    k = opt.ask()
    features = np.broadcast_to(task.features, (30, 25, 11)).copy()
    opt.tell(k, task.returns(k), features=features)
    reference = GrouPS(task.features, task.groupings["arms"], seed=0)
    k2 = reference.ask()
    reference.tell(k2, task.returns(k2))
    np.testing.assert_allclose(opt.mean, reference.mean, atol=1e-10)


@pytest.mark.parametrize("rotation", [False, True])
def test_latent_dimension_grows_only_when_every_factor_is_active(task, rotation):
    opt = GrouPS(
        task.features, task.groupings["four"], latent_dim=1, max_latent_dim=4, rotation=rotation, seed=0
    )
    sizes = [opt.latent_dim]
    for _ in range(15):
        active_before = effective_latent_dim(opt.alpha) if opt.iteration else opt.latent_dim
        k = opt.ask()
        assert k.shape == (30, 12, 11)
        opt.tell(k, task.returns(k))
        grew = opt.latent_dim - sizes[-1]
        assert grew in (0, 1) and opt.latent_dim <= 4
        if grew:  # the update's alpha had every factor active, and the new one starts at the noise's scale
            assert effective_latent_dim(opt.alpha[:, :-1]) == sizes[-1]
            assert opt.w.shape == (12, opt.latent_dim) and opt.alpha.shape == (4, opt.latent_dim)
            np.testing.assert_array_equal(opt.alpha[:, -1], opt.tau)
        sizes.append(opt.latent_dim)
        assert active_before <= sizes[-2]
    assert sizes[-1] > 1
    fixed = learn(task, 5, latent_dim=2)
    assert fixed.w.shape == (12, 2)


def test_low_rank_ard_learns_the_bimanual_task(task):
    start = task.evaluate(np.zeros((12, 11)))["summed_distance"]
    opt = learn(task, 25, ard_rank=1, rotation=True)
    assert opt.posterior.ard is not None and opt.posterior.ard.u.shape == (4, 1)
    assert task.evaluate(opt.mean)["summed_distance"] < 0.6 * start


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(latent_dim=0), "latent_dim must be an integer >= 1"),
        (dict(keep=31), r"keep must be an integer in 1..population_size=30"),
        (dict(initial_variance=-1.0), "initial_variance must be finite and > 0"),
        (dict(a_tau=0.0), "a_tau must be finite and > 0"),
        (dict(weight_total="all"), "weight_total must be 'one' or 'kept'"),
        (dict(groups=[[0, 1, 2], [2, 3]]), "action index 2 is in group 0 and in group 1"),
        (dict(latent_dim=3, max_latent_dim=2), "max_latent_dim must be an integer >= 3"),
        (dict(ard_rank=0), "ard_rank must be None or an integer >= 1"),
    ],
)
def test_bad_hyperparameters(task, kwargs, message):
    groups = kwargs.pop("groups", task.groupings["four"])
    with pytest.raises(ValueError, match=message):
        GrouPS(task.features, groups, **kwargs)


def test_bad_tell(task):
    opt = GrouPS(task.features, task.groupings["four"], seed=0)
    k = opt.ask()
    r = task.returns(k)
    with pytest.raises(ValueError, match=r"controllers must have shape \(H, 12, 11\)"):
        opt.tell(k[:, :, :5], r)
    with pytest.raises(ValueError, match="returns must be > 0"):
        opt.tell(k, r - r.max())
    with pytest.raises(ValueError, match="returns must be finite"):
        opt.tell(k, np.where(np.arange(30) == 3, np.nan, r))
    with pytest.raises(ValueError, match="tell needs at least keep=15 rollouts, got 10"):
        opt.tell(k[:10], r[:10])
    assert opt.iteration == 0


def test_registry(task):
    opt = make_optimizer("groups", task.features, task.groupings["one"], profile="paper", seed=0)
    assert opt.config.resize == 1.5 and opt.config.weight_total == "one"
    with pytest.raises(
        ValueError, match="unknown algorithm 'sgd'; known: groups, pepper, power, enac, cmaes"
    ):
        make_optimizer("sgd", task.features, task.groupings["one"])
    with pytest.raises(
        ValueError, match=r"unknown profile 'clasic' \(did you mean 'classic'\?\); known: paper, default"
    ):
        make_optimizer("groups", task.features, task.groupings["one"], profile="clasic")
    with pytest.raises(ValueError, match="unknown profile 'speedy'; known: paper, default"):
        make_optimizer("groups", task.features, task.groupings["one"], profile="speedy")


def test_relative_priors_make_the_search_the_same_in_any_units_of_the_controllers():
    unit = problems.scaled_quadratic_run(1.0, relative_priors=True)
    np.testing.assert_allclose(
        problems.scaled_quadratic_run(0.03, relative_priors=True), unit, rtol=1e-6, atol=1e-8
    )
    # the paper's priors, in the bimanual task's units, pull a small task's noise towards variance 1
    assert not np.allclose(
        problems.scaled_quadratic_run(0.03, relative_priors=False),
        problems.scaled_quadratic_run(1.0, relative_priors=False),
    )


def test_relative_priors_keep_the_noise_at_the_start_scale_on_a_small_task():
    task = make_task("valley-36")
    grouping = task.groupings["true"]
    for relative, bound in ((True, 2.0), (False, None)):
        opt = GrouPS(
            task.features, grouping, seed=0, relative_priors=relative,
            initial_variance=task.exploration_scale,
        )  # fmt: skip
        k = opt.ask()
        opt.tell(k, task.returns(k))
        growth = (1 / opt.tau).max() / task.exploration_scale
        if bound is None:
            assert growth > 5.0  # the absolute Gamma(10, 10) prior: 1/tau jumps towards 1
        else:
            assert growth < bound
