"""Any gymnasium environment with a Box action space as a task."""

import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from groupps.algorithms import GrouPS
from groupps.tasks import make_task
from groupps.tasks.gym import GymTask, MujocoWarning, positive_weights

pytestmark = pytest.mark.mujoco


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
    returns, seen, episode = task.rollout(k)
    assert returns.shape == (8,) and np.all(returns > 0)
    np.testing.assert_array_equal(returns, positive_weights(episode))  # made from the episode returns
    assert np.all(episode < 0)  # Pendulum's rewards are negative
    assert seen.shape == (8, 200, 4) and np.all(seen[..., -1] == 1.0)
    assert np.abs(seen[..., :3]).max() <= 1.0 + 1e-12  # cos, sin and velocity scaled by their bounds
    assert np.abs(seen[..., 2]).max() > 0  # the pendulum moved
    opt.tell(k, returns, features=seen)
    assert np.all(np.isfinite(opt.mean))
    with pytest.raises(ValueError, match=r"call rollout\(\), which gives both"):
        task.returns(k)  # returns without the features they go with would be fitted to the wrong ones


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


SWIMMER = "gym-state:Swimmer-v5"


def test_unbounded_observations_are_normalised_and_the_statistics_freeze_within_a_batch():
    task = make_task(SWIMMER, {"horizon": 20})  # Swimmer's episodes do not end before 20 steps
    assert task.statistics is not None and task.horizon == 20
    k = np.random.default_rng(1).standard_normal((4, task.action_dim, task.features.shape[1])) * 0.3
    _, first, _ = task.rollout(k)
    # the first batch acted on the statistics before it (none yet: mean 0, std 1), the raw observations,
    # and the statistics then hold exactly that batch's observations
    observed = first[..., :-1].reshape(-1, task.features.shape[1] - 1)
    assert task.statistics.count == 4 * 20
    np.testing.assert_allclose(task.statistics.mean, observed.mean(axis=0), rtol=1e-12, atol=1e-14)
    _, second, _ = task.rollout(k)  # the next batch acts on the statistics of the first: standardised
    assert np.abs(second[..., :-1].mean()) < 1 and 0.1 < second[..., :-1].std() < 10
    assert make_task("gym-state:Pendulum-v1").statistics is None  # bounded: scaled by the bounds


def test_a_normalised_policy_evaluates_the_same_after_save_and_load(tmp_path):
    from groupps.experiments.runner import RunFolder, RunSpec, run

    spec = RunSpec(
        task=SWIMMER, grouping="one", iterations=2, rollouts=10, keep=5, task_options='{"horizon": 20}'
    )
    result = run(spec)
    assert {"obs_mean", "obs_std", "obs_count", "obs_m2"} <= set(result.policy)
    folder = RunFolder.of(tmp_path, spec)
    folder.save(spec, result.rows, result.columns, result.policy)
    _, policy = folder.load()
    evaluations = []
    for arrays in (result.policy, policy):
        task = make_task(SWIMMER, {"horizon": 20})
        task.load_policy_arrays(arrays)
        task.rng = np.random.default_rng(5)
        evaluations.append(task.evaluate(arrays["M"])["return"])
    assert evaluations[0] == evaluations[1]
    fresh = make_task(SWIMMER, {"horizon": 20})
    fresh.rng = np.random.default_rng(5)
    assert fresh.evaluate(policy["M"])["return"] != evaluations[0]  # the statistics matter


def test_a_run_with_normalised_observations_resumes_exactly(tmp_path):
    from groupps.experiments.runner import RunSpec, run

    spec = RunSpec(
        task=SWIMMER, grouping="one", iterations=4, rollouts=10, keep=5, task_options='{"horizon": 20}'
    )
    straight = run(spec)
    path = tmp_path / "run.ckpt"
    run(spec, checkpoint_path=path, checkpoint_every=2)
    resumed = run(spec, checkpoint_path=path, checkpoint_every=2)
    assert resumed.rows == straight.rows
    np.testing.assert_array_equal(resumed.policy["obs_m2"], straight.policy["obs_m2"])


def test_limb_groupings_and_joint_names_of_mujoco_bodies():
    cheetah = make_task("gym:HalfCheetah-v5", {"horizon": 5})
    assert cheetah.joint_names[:3] == ("bthigh", "bshin", "bfoot")
    assert cheetah.groupings["legs"].groups == ((0, 1, 2), (3, 4, 5))
    ant = make_task("gym:Ant-v5", {"horizon": 5})
    assert [len(g) for g in ant.groupings["legs"].groups] == [2, 2, 2, 2]
    assert sorted(d for g in ant.groupings["legs"].groups for d in g) == list(range(8))


def test_groupings_written_out_and_their_errors():
    from groupps.tasks import grouping_of

    cheetah = make_task("gym:HalfCheetah-v5", {"horizon": 5})
    assert grouping_of(cheetah, "0,1,2;3,4,5").groups == cheetah.groupings["legs"].groups
    assert grouping_of(cheetah, "bthigh,bshin,bfoot;fthigh,fshin,ffoot").groups == ((0, 1, 2), (3, 4, 5))
    with pytest.raises(ValueError, match="action index 1 is in group 0 and in group 1"):
        grouping_of(cheetah, "0,1;1,2,3,4,5")
    with pytest.raises(ValueError, match="partitions 4 action dimensions, but the actions have 6"):
        grouping_of(cheetah, "0,1;2,3")
    with pytest.raises(ValueError, match=r"unknown joint 'bthig' .*did you mean 'bthigh'"):
        grouping_of(cheetah, "bthig,bshin;bfoot")
    with pytest.raises(ValueError, match=r"unknown grouping 'lgs'.*did you mean 'legs'"):
        grouping_of(cheetah, "lgs")


def test_bad_task_options_are_refused_by_name():
    with pytest.raises(ValueError, match=r"unknown option 'horizn' of task 'gym:Pendulum-v1' .*'horizon'"):
        make_task("gym:Pendulum-v1", {"horizn": 10})
    with pytest.raises(ValueError, match="horizon must be an integer >= 1, got 0"):
        make_task("gym:Pendulum-v1", {"horizon": 0})
    with pytest.raises(ValueError, match="unknown option 'seed'"):
        make_task("gym:Pendulum-v1", {"seed": 1})  # the run seeds the task
    with pytest.raises(ValueError, match="cannot make gymnasium environment 'Pendulum-v1'"):
        make_task("gym:Pendulum-v1", {"env_options": {"no_such_argument": 1}})
    with pytest.raises(ValueError, match=r"env_options must be a dict of gymnasium\.make.s keyword"):
        make_task("gym:Pendulum-v1", {"env_options": [1]})
    with pytest.raises(ValueError, match="normalise applies to state features only"):
        make_task("gym:Pendulum-v1", {"normalise": True})
    with pytest.raises(ValueError, match="unknown option 'n_link' of task 'bimanual'"):
        make_task("bimanual", {"n_link": 3})
    assert make_task("bimanual", {"n_links": 3}).action_dim == 6


@pytest.mark.parametrize("name", [SWIMMER, "gym:Pendulum-v1"])
def test_parallel_and_serial_episodes_of_one_seed_are_identical(name):
    serial, parallel = make_task(name, {"horizon": 15}), make_task(name, {"horizon": 15, "workers": 2})
    serial.rng, parallel.rng = np.random.default_rng(4), np.random.default_rng(4)
    k = np.random.default_rng(2).standard_normal((5, serial.action_dim, serial.features.shape[1])) * 0.3
    pools = []
    for _ in range(2):  # the second batch acts on the statistics of the first
        expected, got = serial.episodes(k, learn=True), parallel.episodes(k, learn=True)
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
        pools.append(parallel._workers_pool)
    if serial.statistics is not None:
        np.testing.assert_array_equal(parallel.statistics.m2, serial.statistics.m2)
    pool = pools[0]
    assert pool is not None and pools[1] is pool  # the batches ran in the same processes
    parallel.close()
    assert parallel._workers_pool is None
    with pytest.raises(RuntimeError, match="shutdown"):
        pool.submit(abs, 1)


def test_mujoco_warnings_become_python_warnings_instead_of_terminal_lines(capfd):
    with pytest.warns(MujocoWarning, match="settotalmass"):
        GymTask("HalfCheetah-v5", features="state")
    assert "settotalmass" not in capfd.readouterr().err


def test_a_filter_that_makes_mujoco_warnings_errors_does_not_abort_the_process(capfd):
    with warnings.catch_warnings():
        warnings.simplefilter("error", MujocoWarning)
        GymTask("HalfCheetah-v5", features="state")  # the exception cannot cross MuJoCo's C code
    assert "MujocoWarning: compiler attribute 'settotalmass'" in capfd.readouterr().err


def test_the_normalised_observations_are_ars_v2s_statistics_of_every_state_acted_on():
    """ARS V2 (Mania et al. 2018, Algorithm 1) acts on diag(Sigma_j)^(-1/2) (x - mu_j), with mu_j and
    Sigma_j the mean and covariance of every state met in training so far, frozen within an
    iteration: the task's statistics are those of the states its policies acted on, computed here
    from a record of every observation the environment gave."""
    task = make_task(SWIMMER, {"horizon": 30})  # Swimmer's episodes do not end before 30 steps
    given = []
    step, reset = task.env.step, task.env.reset

    def recording_reset(**kwargs):
        observation, info = reset(**kwargs)
        given.append(np.asarray(observation, dtype=np.float64))
        return observation, info

    def recording_step(action):
        out = step(action)
        given.append(np.asarray(out[0], dtype=np.float64))
        return out

    task.env.reset, task.env.step = recording_reset, recording_step
    rng = np.random.default_rng(0)
    n = task.statistics.dimension
    batches = []
    for _ in range(2):
        k = 0.3 * rng.standard_normal((4, task.action_dim, task.features.shape[1]))
        before = len(given)
        _, features, _ = task.rollout(k)
        # 31 observations an episode, the last not acted on
        batches.append(np.array(given[before:]).reshape(4, 31, n)[:, :30].reshape(-1, n))
        acted_on = np.concatenate(batches)
        np.testing.assert_allclose(task.statistics.mean, acted_on.mean(axis=0), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(task.statistics.std, acted_on.std(axis=0), rtol=1e-8)
    # the second batch acted on the first batch's statistics, as ARS's iteration j + 1 on mu_j
    first_state = np.array(given[4 * 31])
    expected = (first_state - batches[0].mean(axis=0)) / batches[0].std(axis=0)
    np.testing.assert_allclose(features[0, 0, :-1], expected, rtol=1e-8)


def test_state_features_without_the_bias_are_the_normalised_observation_alone():
    with_bias, without = make_task(SWIMMER, {"horizon": 5}), make_task(SWIMMER, {"horizon": 5, "bias": False})
    assert without.features.shape[1] == with_bias.features.shape[1] - 1
    with_bias.rng, without.rng = np.random.default_rng(1), np.random.default_rng(1)
    k = np.random.default_rng(0).standard_normal((2, without.action_dim, without.features.shape[1])) * 0.1
    zero_bias = np.concatenate([k, np.zeros((2, without.action_dim, 1))], axis=2)
    returns, seen = with_bias.episodes(zero_bias)
    returns_without, seen_without = without.episodes(k)
    np.testing.assert_array_equal(returns_without, returns)  # a zero bias weight: the same episodes
    np.testing.assert_array_equal(seen_without, seen[..., :-1])
    assert np.all(seen[..., -1] == 1.0)
    with pytest.raises(ValueError, match="bias applies to state features only"):
        make_task("gym:Pendulum-v1", {"bias": False})


def test_the_shift_comes_off_every_step_of_a_training_episode_and_not_off_an_evaluation():
    plain, shifted = (make_task("gym-state:Pendulum-v1", {"horizon": 50, "shift": s}) for s in (0.0, 2.0))
    plain.rng, shifted.rng = np.random.default_rng(4), np.random.default_rng(4)
    k = np.random.default_rng(0).standard_normal((3, 1, 4))
    expected = plain.rollout(k).episode_returns - 2.0 * 50  # 50 steps, 2 off each
    np.testing.assert_allclose(shifted.rollout(k).episode_returns, expected)
    assert shifted.evaluate(k[0]) == plain.evaluate(k[0])  # the evaluations are the environment's own


def test_the_shift_counts_the_steps_an_episode_took_before_it_ended():
    plain, shifted = (make_task("gym-state:Hopper-v5", {"horizon": 200, "shift": s}) for s in (0.0, 1.0))
    plain.rng, shifted.rng = np.random.default_rng(5), np.random.default_rng(5)
    k = np.random.default_rng(1).standard_normal((6, plain.action_dim, plain.features.shape[1]))
    steps = plain.rollout(k).episode_returns - shifted.rollout(k).episode_returns
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.all((steps >= 1) & (steps <= 200)) and np.any(steps < 200)  # random controllers fall
    with pytest.raises(ValueError, match="shift must be a finite number, got 'one'"):
        make_task("gym:Pendulum-v1", {"shift": "one"})
