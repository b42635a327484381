import numpy as np
import pytest

from groupps.cli import main
from groupps.experiments.animation import pose_strip, poses
from groupps.experiments.store import read_csv
from groupps.experiments.synergies import (
    activity_table,
    classify,
    effective_latent_dim,
    factor_activity,
    group_coupling,
    group_members,
    shared_fraction,
    synergy_figure,
)
from groupps.tasks import BimanualReaching

# scale = alpha^-1/2: factor 1 strong in groups 1 and 2, factor 2 only in group 3, factor 3 nowhere,
# factor 4 at 0.2 of the largest scale in group 1 only.
ALPHA = np.array([[1.0, 1e4, 1e4, 25.0], [1.0, 1e4, 1e4, 1e4], [1e4, 4.0, 1e4, 1e4]])


def test_activity_classification_on_a_hand_built_alpha():
    active = factor_activity(ALPHA, threshold=0.1)
    assert active.tolist() == [
        [True, False, False, True],
        [True, False, False, False],
        [False, True, False, False],
    ]
    assert classify(active) == ["shared", "specific", "off", "specific"]
    assert effective_latent_dim(ALPHA, 0.1) == 3
    assert effective_latent_dim(ALPHA, 0.3) == 2  # factor 4's 0.2 falls below the threshold
    with pytest.raises(ValueError, match="threshold must be in"):
        factor_activity(ALPHA, 0.0)
    with pytest.raises(ValueError, match="finite positive"):
        factor_activity(-ALPHA)


def test_group_coupling_worked_by_hand():
    """Groups {0, 1} and {2}; factor 1 in both groups, factor 2 in group 0 only, factor 3 off."""
    w = np.array([[1.0, 2.0, 0.0], [1.0, 0.0, 0.01], [3.0, 0.0, 0.0]])
    alpha = np.array([[0.5, 0.25, 1e6], [1 / 9, 1e6, 1e6]])  # scales: [1.41, 2, 0.001], [3, 0.001, 0.001]
    # group 0: variance 2 from factor 1, 4 from factor 2, 1e-4 from factor 3 (off)
    total = 6.0001
    np.testing.assert_allclose(
        group_coupling(w, [0, 0, 1], alpha), [[6 / total, 2 / total], [1.0, 1.0]], rtol=1e-12
    )
    np.testing.assert_allclose(shared_fraction(w, [0, 0, 1], alpha), [2 / total, 1.0], rtol=1e-12)
    with pytest.raises(ValueError, match="must agree"):
        group_coupling(w[:, :2], [0, 0, 1], alpha)


def test_activity_table_rows():
    names = ["a", "b", "c", "d", "e"]
    group_of = [0, 0, 1, 2, 2]
    assert group_members(group_of, names) == {"g1": "a b", "g2": "c", "g3": "d e"}
    rows = activity_table(ALPHA, group_of, names, threshold=0.1)
    assert [r["kind"] for r in rows] == ["shared", "specific", "off", "specific"]
    assert [r["kind"] for r in activity_table(ALPHA, group_of, names)] == ["shared", "specific", "off", "off"]
    assert rows[0]["active_in"] == "g1 g2" and rows[2]["active_in"] == ""
    assert rows[1]["scale g3"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="alpha has 3 groups but group_of names 2"):
        activity_table(ALPHA, [0, 0, 1, 1, 1], names)


def test_synergy_figure_orders_rows_by_group_and_draws_boundaries():
    w = np.arange(10.0).reshape(5, 2)
    fig = synergy_figure(w, [1, 0, 1, 0, 2], ["a", "b", "c", "d", "e"], title="W")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["b", "d", "a", "c", "e"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2"]
    np.testing.assert_array_equal(ax.images[0].get_array(), np.abs(w[[1, 3, 0, 2, 4]]))
    boundaries = sorted(line.get_ydata()[0] for line in ax.get_lines())
    assert boundaries == [1.5, 3.5]
    assert ax.get_xlabel() == "factor" and fig.axes[1].get_ylabel() == "|W|"


def test_pose_strip_draws_the_policy():
    task = BimanualReaching()
    points = poses(task, np.zeros((12, 11)))
    assert points.shape == (25, 2, 7, 2)
    np.testing.assert_allclose(points[:, 0, -1], np.broadcast_to([-6.0, 0.0], (25, 2)), atol=1e-12)
    fig = pose_strip(task, np.zeros((12, 11)), n_panels=3)
    assert [ax.get_title() for ax in fig.axes] == ["t = 1", "t = 13", "t = 25"]
    right_arm = fig.axes[0].get_lines()[5]
    np.testing.assert_allclose(right_arm.get_xydata()[-1], [6.0, 0.0], atol=1e-12)


def test_inspect_and_animate_a_tiny_run(tmp_path, capsys):
    out = tmp_path / "out"
    tiny = ["--iterations", "2", "--rollouts", "10", "--keep", "5", "--seeds", "1", "--workers", "1"]
    assert main(["run", *tiny, "--out", str(out)]) == 0
    run = out / "runs" / "groups-four-seed0"
    assert main(["inspect", str(run), "--threshold", "0.2"]) == 0
    err = " ".join(capsys.readouterr().err.split())
    assert "effective latent dimension:" in err and "g2 = 5l 6l" in err
    rows = read_csv(run / "factor_activity.csv")
    assert len(rows) == 6 and list(rows[0])[:3] == ["factor", "kind", "active_in"]
    coupling = read_csv(run / "coupling.csv")
    assert [r["group"] for r in coupling] == ["g1", "g2", "g3", "g4"] and "any other group" in coupling[0]
    assert (run / "synergies.png").stat().st_size > 0 and (run / "synergies.pdf").stat().st_size > 0
    assert main(["animate", str(run)]) == 0
    from PIL import Image

    with Image.open(run / "motion.gif") as gif:
        assert gif.n_frames == 25
    assert (run / "poses.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["inspect", str(tmp_path / "missing")]) == 2
    assert "config.json is missing" in capsys.readouterr().err


def test_inspect_a_pepper_run_draws_w_only(tmp_path, capsys):
    tiny = ["--iterations", "1", "--rollouts", "10", "--keep", "5", "--seeds", "1", "--workers", "1"]
    assert main(["run", *tiny, "--algorithm", "pepper", "--out", str(tmp_path)]) == 0
    run = tmp_path / "runs" / "pepper-none-seed0"
    assert main(["inspect", str(run)]) == 0
    assert "no ARD precisions" in capsys.readouterr().err
    assert (run / "synergies.png").exists() and not (run / "factor_activity.csv").exists()
