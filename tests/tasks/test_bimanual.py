"""None"""

import numpy as np
import pytest

from groupps.tasks import BimanualReaching, grouping_of, make_task


@pytest.fixture(scope="module")
def task():
    return BimanualReaching()


def test_zero_pose_holds_both_arms_straight_out(task):
    tips = task.end_effectors(np.zeros(12))
    np.testing.assert_allclose(tips, [[-6, 0], [6, 0]], atol=1e-12)


def test_hand_worked_poses(task):
    q = np.zeros(12)
    q[0] = -np.pi / 2  # left arm: absolute angle pi - pi/2, straight up
    q[6] = np.pi / 2  # right arm straight up
    np.testing.assert_allclose(task.end_effectors(q), [[0, 6], [0, 6]], atol=1e-12)
    q = np.zeros(12)
    q[9] = np.pi  # right arm: three links out along +x, three back: tip at the base
    q[1] = np.pi / 2  # left: first link to (-1, 0), then five links pointing down (pi + pi/2)
    np.testing.assert_allclose(task.end_effectors(q), [[-1, -5], [0, 0]], atol=1e-12)


def test_goals_follow_the_circle(task):
    np.testing.assert_allclose(task.goals[0], [[-4, 0], [4, 0]], atol=1e-12)
    np.testing.assert_allclose(task.goals[-1], [[0, 4], [0, 4]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(task.goals, axis=-1), 4.0)


def test_reward_and_metric_of_the_initial_policy(task):
    angles = np.arange(25) / 24 * np.pi / 2
    per_arm = np.sqrt(36 + 16 - 48 * np.cos(angles))  # |(6, 0) - 4 (cos a, sin a)|, same for both arms
    metrics = task.evaluate(np.zeros((12, 11)))
    assert metrics["summed_distance"] == pytest.approx(2 * per_arm.sum())
    assert metrics["summed_distance"] == pytest.approx(217.0, abs=0.01)
    assert metrics["return"] == pytest.approx(np.exp(-2 * per_arm).sum())


def test_reward_is_25_when_both_tips_are_on_their_goals(task, monkeypatch):
    monkeypatch.setattr(
        task, "end_effectors", lambda actions: np.broadcast_to(task.goals, (*actions.shape[:2], 2, 2))
    )
    assert task.returns(np.zeros((3, 12, 11))) == pytest.approx([25.0] * 3)


def test_features_are_the_papers_normalised_gaussians(task):
    phi = task.features
    assert phi.shape == (25, 11)
    np.testing.assert_allclose(phi.sum(axis=1), 1.0)
    raw = np.exp(-0.5 * ((1 - np.arange(-3, 28, 3)) / 3) ** 2)
    np.testing.assert_allclose(phi[0], raw / raw.sum())


def test_rollout_is_vectorised_over_rollouts(task):
    k = np.random.default_rng(0).standard_normal((5, 12, 11))
    single = [task.returns(k[i : i + 1])[0] for i in range(5)]
    np.testing.assert_allclose(task.returns(k), single)


@pytest.mark.parametrize("name", ["one", "arms", "four", "swap1", "swap2", "swap3", "swap4", "swap5"])
def test_named_groupings_partition_the_twelve_joints(task, name):
    grouping = grouping_of(task, name)
    assert sorted(d for g in grouping.groups for d in g) == list(range(12))


def test_groupings_spelled_as_in_the_task_description(task):
    names = task.joint_names
    spelled = lambda name: [sorted(names[d] for d in g) for g in grouping_of(task, name).groups]  # noqa: E731
    assert grouping_of(task, "four").groups == ((0, 1, 2, 3), (4, 5), (6, 7, 8, 9), (10, 11))
    assert spelled("swap4") == [
        ["1l", "2l", "2r", "4l"],
        ["5l", "5r"],
        ["1r", "3l", "3r", "4r"],
        ["6l", "6r"],
    ]
    assert spelled("swap5") == [
        ["1l", "2r", "4l", "6r"],
        ["3r", "6l"],
        ["1r", "3l", "4r", "5l"],
        ["2l", "5r"],
    ]
    assert len(grouping_of(task, "swap2").groups) == 6


def test_unknown_names_are_errors(task):
    with pytest.raises(ValueError, match=r"unknown grouping .five.*known: one, arms, four"):
        grouping_of(task, "five")
    with pytest.raises(ValueError, match="unknown task 'nao'; known: bimanual"):
        make_task("nao")
    with pytest.raises(ValueError, match=r"controllers must have shape \(H, 12, 11\)"):
        task.returns(np.zeros((2, 12, 10)))


def test_n_link_family_at_six_links_is_the_papers_task():
    family, paper = BimanualReaching(6), make_task("bimanual")
    assert family.name == "bimanual" and family.link_length == 1.0
    controllers = np.random.default_rng(0).standard_normal((7, 12, 11))
    np.testing.assert_array_equal(family.returns(controllers), paper.returns(controllers))
    np.testing.assert_array_equal(family.features, paper.features)
    assert {k: v.groups for k, v in family.groupings.items()} == {
        k: v.groups for k, v in paper.groupings.items()
    }


def test_twelve_links_with_every_other_joint_straight_equal_six_links():
    six, twelve = BimanualReaching(6), make_task("bimanual-12")
    q6 = np.random.default_rng(1).uniform(-1, 1, (5, 12))
    q12 = np.zeros((5, 24))
    q12[:, 0:12:2], q12[:, 12:24:2] = q6[:, :6], q6[:, 6:]  # link pairs of length 0.5 stay collinear
    np.testing.assert_allclose(twelve.end_effectors(q12), six.end_effectors(q6), atol=1e-12)
    assert twelve.evaluate(np.zeros((24, 11)))["summed_distance"] == pytest.approx(217.0, abs=0.01)


@pytest.mark.parametrize("n_links", [2, 12, 25, 50])
def test_joint_noise_at_the_exploration_scale_moves_the_straight_tips_as_on_the_papers_task(n_links):
    """Monte Carlo through the forward kinematics: tip covariance of small independent joint noise
    around the straight arms, at variance v on the paper's task and v * exploration_scale on n links."""
    rng = np.random.default_rng(n_links)

    def tip_variance(task, variance):
        q = rng.standard_normal((40000, task.action_dim)) * np.sqrt(variance)
        return task.end_effectors(q).var(axis=0).sum()

    paper, family = BimanualReaching(), BimanualReaching(n_links)
    assert paper.exploration_scale == 1.0
    expected = tip_variance(paper, 1e-4)
    assert tip_variance(family, 1e-4 * family.exploration_scale) == pytest.approx(expected, rel=0.03)


def test_family_groupings_split_each_arm_into_proximal_and_distal():
    task = make_task("bimanual-25")
    sizes = [len(g) for g in task.groupings["four"].groups]
    assert sizes == [17, 8, 17, 8] and task.action_dim == 50
    assert "swap1" not in task.groupings
    assert make_task("bimanual-9").action_dim == 18
    with pytest.raises(ValueError, match="n_links must be an integer >= 2"):
        BimanualReaching(1)
