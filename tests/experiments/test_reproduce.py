import numpy as np
import pytest

from groupps.cli import main
from groupps.experiments.figures import learning_curves
from groupps.experiments.reproduce import EXPERIMENTS
from groupps.experiments.store import read_csv
from groupps.experiments.summary import summarise, welch_p


def test_reproduce_fig4_at_a_tiny_size_writes_every_file(tmp_path):
    out = tmp_path / "fig4"
    assert (
        main(["reproduce", "fig4", "--seeds", "2", "--iterations", "2", "--workers", "2", "--out", str(out)])
        == 0
    )
    for name in ("results.csv", "summary.csv", "fig4.png", "fig4.pdf"):
        assert (out / name).stat().st_size > 0, name
    rows = read_csv(out / "results.csv")
    methods = {(r["algorithm"], r["grouping"]) for r in rows}
    assert methods == {key for key, _ in EXPERIMENTS["fig4"].methods}
    assert len(rows) == 9 * 2 * 3  # methods x seeds x (iterations + 1)
    summary = read_csv(out / "summary.csv")
    assert list(summary[0]) == [
        "method", "profile", "algorithm", "grouping", "seeds", "rollouts",
        "summed_distance_mean@2", "summed_distance_std@2", "reference", "welch_p@2",
    ]  # fmt: skip
    assert [s["method"] for s in summary][:3] == [
        "GrouPS, 4 groups",
        "GrouPS, 2 groups (arms)",
        "GrouPS, 1 group",
    ]
    assert summary[0]["welch_p@2"] == "" and 0 <= float(summary[1]["welch_p@2"]) <= 1
    assert all(s["rollouts"] == "60" for s in summary)
    assert (out / "fig4.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "fig4.pdf").read_bytes()[:5] == b"%PDF-"


@pytest.mark.parametrize("name", ["fig4", "scaling"])
def test_zero_seeds_is_an_error_not_the_default(tmp_path, capsys, name):
    assert main(["reproduce", name, "--seeds", "0", "--out", str(tmp_path / "x")]) == 2
    assert "seeds must be an integer >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_unknown_experiment_writes_nothing(tmp_path, capsys):
    assert main(["reproduce", "fig9", "--out", str(tmp_path / "x")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "unknown experiment 'fig9' (did you mean 'fig6' or 'fig5' or 'fig4'?); known: fig4" in err
    assert not (tmp_path / "x").exists()


def rows_for(values_by_method):
    return [
        {
            "algorithm": a,
            "grouping": g,
            "seed": s,
            "iteration": it,
            "rollouts": 30 * it,
            "m": v + 10 * (2 - it),
        }
        for (a, g), values in values_by_method.items()
        for s, v in enumerate(values)
        for it in (0, 1, 2)
    ]


def test_summary_against_a_hand_computed_welch_test():
    a, b = [1.0, 2.0, 4.0], [3.0, 5.0, 6.0, 9.0]
    summary = summarise(
        rows_for({("x", "g"): a, ("y", "none"): b}), "m", checkpoints=(1,), reference=("x", "g")
    )
    assert summary[0]["m_mean@1"] == pytest.approx(np.mean(a) + 10)
    assert summary[1]["m_std@2"] == pytest.approx(np.std(b))
    assert summary[1]["rollouts"] == 60
    # Welch: t = (mean_a - mean_b) / sqrt(va/na + vb/nb), Welch-Satterthwaite degrees of freedom
    va, vb = np.var(a, ddof=1) / 3, np.var(b, ddof=1) / 4
    t = (np.mean(a) - np.mean(b)) / np.sqrt(va + vb)
    dof = (va + vb) ** 2 / (va**2 / 2 + vb**2 / 3)
    from scipy import stats

    assert summary[1]["welch_p@2"] == pytest.approx(2 * stats.t.sf(abs(t), dof))
    assert summary[0]["welch_p@2"] == ""
    assert np.isnan(welch_p(np.array([1.0]), np.array([1.0, 2.0])))
    with pytest.raises(ValueError, match="reference"):
        summarise(rows_for({("x", "g"): a}), "m", reference=("z", "g"))


def test_learning_curves_draw_one_line_and_band_per_method():
    rows = rows_for({("x", "g"): [1.0, 2.0], ("y", "none"): [3.0, 5.0]})
    fig = learning_curves(
        rows, "m", [(("x", "g"), "X"), (("y", "none"), "Y")], title="T", ylabel="m", rollouts_per_iteration=30
    )
    (ax,) = fig.axes
    assert [line.get_label() for line in ax.get_lines()] == ["X (2 seeds)", "Y (2 seeds)"]
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), [24.0, 14.0, 4.0])
    assert len(ax.collections) == 2  # the std bands
    assert ax.get_xlabel() == "iteration (30 rollouts each)" and ax.get_title() == "T"
    with pytest.raises(ValueError, match="no results for z"):
        learning_curves(rows, "m", [(("z", "g"), "Z")], title="T", ylabel="m", rollouts_per_iteration=30)


@pytest.mark.parametrize(
    ("name", "groupings"),
    [("fig5", ["four", "swap1", "swap2", "swap3"]), ("fig6", ["four", "swap4", "swap5"])],
)
def test_grouping_experiments_compare_against_the_original_partition(tmp_path, name, groupings):
    out = tmp_path / name
    assert (
        main(["reproduce", name, "--seeds", "2", "--iterations", "1", "--workers", "1", "--out", str(out)])
        == 0
    )
    summary = read_csv(out / "summary.csv")
    assert [s["grouping"] for s in summary] == groupings
    assert all(s["reference"] == "groups-four" for s in summary)
    assert (out / f"{name}.png").exists() and (out / f"{name}.pdf").exists()


def test_scaling_at_a_tiny_size_writes_every_file(tmp_path):
    from groupps.experiments.scaling import scaling

    rows = scaling(tmp_path, seeds=2, iterations=1, families=("synergy",))
    assert [r["task"] for r in rows][::7] == ["synergy", "synergy-30", "synergy-60", "synergy-120"]
    summary = read_csv(tmp_path / "summary.csv")
    assert list(summary[0])[:4] == ["family", "task", "action_dim", "method"]
    matching = [s for s in summary if s["grouping"] == "true"]
    assert all(0 <= float(s["angle_deg"]) <= 90 and s["activity_match"] in ("0.0", "1.0") for s in matching)
    assert all(
        s["angle_deg"] == "" for s in summary if s["algorithm"] in ("power", "cmaes", "sepcma", "vkdcma")
    )
    for name in ("scaling.png", "scaling.pdf", "synergy-60/results.csv", "synergy-60/synergy-60.png"):
        assert (tmp_path / name).stat().st_size > 0
