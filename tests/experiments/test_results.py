"""Reading any sweep folder as learning curves, and the comparison table of them: finished,
interrupted, studies, several folders, and the errors for what is not a sweep."""

import csv
import json

import numpy as np
import pytest
from scipy import stats as scipy_stats

from groupps.cli import main
from groupps.experiments import stats
from groupps.experiments.locomotion import threshold_line
from groupps.experiments.results import comparison, read_curves, reference_lines, sweep_folders
from groupps.experiments.runner import RunSpec, SweepOptions, run_sweep

from .looking import plot_and_compare, png_size

RUN = ["--iterations", "4", "--seeds", "3", "--rollouts", "10", "--keep", "5", "--workers", "1"]


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """Two finished ``groupps run`` folders on the synergy task: GrouPS with two groupings, CMA-ES."""
    root = tmp_path_factory.mktemp("sweeps")
    assert (
        main(["run", "--task", "synergy", "--grouping", "true", "one", *RUN, "--out", str(root / "a")]) == 0
    )
    assert main(["run", "--task", "synergy", "--algorithm", "cmaes", *RUN, "--out", str(root / "b")]) == 0
    return root


def test_curves_are_the_rows_of_results_csv(sweeps):
    curves = read_curves([sweeps / "a", sweeps / "b"])
    assert [c.label for c in curves] == ["groups (true)", "groups (one)", "cmaes"]
    with open(sweeps / "a" / "results.csv") as handle:
        rows = [r for r in csv.DictReader(handle) if r["grouping"] == "one"]
    by_hand = np.array(
        [[float(r["relative_error"]) for r in rows if r["iteration"] == str(i)] for i in range(5)]
    )
    np.testing.assert_array_equal(curves[1].values, by_hand)
    assert curves[1].seeds == (0, 1, 2) and curves[1].runs == 3 and curves[1].last == 4
    np.testing.assert_array_equal(curves[1].x("rollouts"), [0, 10, 20, 30, 40])
    exploration = read_curves([sweeps / "b"], "exploration_rms")[0]
    assert np.isnan(exploration.values[0]).all() and (exploration.values[1:] > 0).all()  # none at 0


def test_the_comparison_is_welch_holm_and_the_effect_sizes_against_the_first_method(sweeps):
    curves = read_curves([sweeps / "a", sweeps / "b"])
    rows = comparison(curves)
    assert [r["reference"] for r in rows] == ["groups (true)"] * 3
    finals = [c.values[4] for c in curves]
    p = [scipy_stats.ttest_ind(f, finals[0], equal_var=False).pvalue for f in finals[1:]]
    assert np.isnan(rows[0]["welch_p"]) and np.isnan(rows[0]["holm_p"])
    np.testing.assert_allclose([r["welch_p"] for r in rows[1:]], p)
    np.testing.assert_allclose([r["holm_p"] for r in rows[1:]], np.minimum(1, np.maximum.accumulate(
        [2 * min(p), max(p)]))[np.argsort(np.argsort(p))])  # fmt: skip
    assert rows[2]["cohens_d"] == pytest.approx(stats.cohens_d(finals[2], finals[0]))
    assert rows[2]["superiority"] == pytest.approx(stats.superiority(finals[2], finals[0]))
    assert rows[2]["mean"] == pytest.approx(finals[2].mean()) and rows[2]["median"] == np.median(finals[2])
    by_hand = np.mean([np.trapezoid(curves[2].values[:, s], dx=1.0) / 4 for s in range(3)])
    assert rows[2]["curve_mean"] == pytest.approx(by_hand)
    again = comparison(curves, at=2, reference="cmaes")
    assert [r["reference"] for r in again] == ["cmaes"] * 3 and again[0]["iteration"] == 2
    assert again[0]["rollouts"] == 20 and np.isnan(again[2]["welch_p"])


def test_effect_sizes_count_a_higher_return_as_better(sweeps):
    """The synergy task's return falls as its error rises, so both metrics agree on who is better."""
    by_error = comparison(read_curves([sweeps / "a", sweeps / "b"]))
    by_return = comparison(read_curves([sweeps / "a", sweeps / "b"], "policy_return"))
    for error_row, return_row in zip(by_error[1:], by_return[1:], strict=True):
        assert np.sign(error_row["cohens_d"]) == np.sign(return_row["cohens_d"]) != 0
        assert error_row["superiority"] == return_row["superiority"]


def test_an_interrupted_sweep_is_read_up_to_the_iteration_every_seed_reached(tmp_path, capsys):
    specs = [
        RunSpec(
            task="synergy", algorithm="groups", grouping="true", seed=s, iterations=6, rollouts=10, keep=5
        )
        for s in range(3)
    ]
    calls = []

    class Stop(Exception):
        pass

    def progress(n):
        calls.append(n)
        if len(calls) == 10:  # seed 1 at iteration 4 (saved at 2 and 4), seed 2 not started
            raise Stop

    with pytest.raises(Stop):
        run_sweep(specs, tmp_path, SweepOptions(checkpoint_every=2, progress=progress))
    (curves,) = read_curves([tmp_path])
    assert curves.seeds == (0, 1) and curves.runs == 3 and curves.last == 4
    assert comparison([curves])[0]["iteration"] == 4
    with pytest.raises(
        ValueError, match=r"--at 6: on synergy not every seed reached it \(groups \(true\) 4\)"
    ):
        comparison([curves], at=6)
    rows = plot_and_compare(tmp_path, tmp_path, capsys, ["synergy"])
    assert rows[0]["seeds"] == 2 and rows[0]["runs"] == 3


def test_a_study_folder_stands_for_its_tasks_and_a_method_in_two_folders_is_told_apart(sweeps, tmp_path):
    assert main(["run", "--task", "synergy-30", *RUN, "--out", str(tmp_path / "study" / "synergy-30")]) == 0
    assert sweep_folders(tmp_path / "study") == [tmp_path / "study" / "synergy-30"]
    curves = read_curves([sweeps / "a", tmp_path / "study"])
    assert [c.task for c in curves] == ["synergy", "synergy", "synergy-30"]
    twice = read_curves([sweeps / "a", sweeps / "a"])
    assert [c.label for c in twice][::2] == ["a: groups (true)", "a: groups (true)"]


def test_the_start_is_drawn_where_every_method_starts_alike_and_the_threshold_where_one_is_known(sweeps):
    assert reference_lines(read_curves([sweeps / "a", sweeps / "b"])) == {"synergy": [("start", 1.0)]}
    assert reference_lines(read_curves([sweeps / "a"], "exploration_rms")) == {"synergy": []}  # none at 0
    assert threshold_line("gym-state:Hopper-v5", "negative_return") == -3120
    assert threshold_line("gym:Swimmer-v5", "policy_return") == 325
    assert threshold_line("gym:Swimmer-v5", "exploration_rms") is None
    assert threshold_line("gym:Pendulum-v1", "policy_return") is None


def error(capsys):
    """What the command printed to standard error, its lines joined."""
    return " ".join(capsys.readouterr().err.split())


def test_what_is_not_a_sweep_is_refused_by_name(tmp_path, sweeps, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "is not a sweep folder: neither it nor a folder in it has a runs/ folder" in error(capsys)
    assert main(["compare", str(tmp_path / "missing")]) == 2
    assert "missing is not a folder" in error(capsys)
    assert main(["compare", str(sweeps / "a"), "--metric", "relative_eror"]) == 2
    assert "unknown metric 'relative_eror'" in error(capsys)
    assert main(["compare", str(sweeps / "a"), "--reference", "pepper"]) == 2
    assert "unknown reference 'pepper' on synergy" in error(capsys)
    assert main(["plot", str(sweeps / "a"), "--out", str(tmp_path / "x.jpg")]) == 2
    assert "a figure is written as .png, .pdf, .svg, not 'x.jpg'" in error(capsys)
    assert main(["plot", str(sweeps / "b"), "--metric", "policy_return", "--log-y"]) == 0
    (tmp_path / "empty" / "runs").mkdir(parents=True)
    assert main(["compare", str(tmp_path / "empty")]) == 2
    assert "has results yet" in error(capsys)


def test_plot_writes_each_format_and_every_band(sweeps, tmp_path, capsys):
    for band in ("bootstrap", "iqr", "std"):
        out = tmp_path / f"{band}.png"
        assert (
            main(
                [
                    "plot",
                    str(sweeps / "a"),
                    str(sweeps / "b"),
                    "--band",
                    band,
                    "--x",
                    "rollouts",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        assert png_size(out) == (1200, 675)
    assert main(["plot", str(sweeps / "a"), "--out", str(tmp_path / "c.pdf")]) == 0
    assert (tmp_path / "c.pdf").read_bytes()[:5] == b"%PDF-" and (tmp_path / "c.pdf").stat().st_size > 5000
    assert main(["plot", str(sweeps / "a")]) == 0
    assert f"wrote {sweeps / 'a' / 'learning_curves.png'}" in error(capsys)


def test_compare_prints_a_table_and_json_with_null_for_the_references_tests(sweeps, capsys):
    assert main(["compare", str(sweeps / "a"), str(sweeps / "b")]) == 0
    out = capsys.readouterr().out
    assert "Holm-Bonferroni" in out and "groups (one)" in out and "± " in out
    assert main(["compare", str(sweeps / "a"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["welch_p"] is None and isinstance(rows[1]["welch_p"], float)


def test_run_draws_its_learning_curves_unless_asked_not_to(sweeps, tmp_path):
    assert png_size(sweeps / "a" / "learning_curves.png") == (1200, 675)
    out = tmp_path / "quiet"
    assert main(["run", "--task", "synergy", *RUN[:2], "--seeds", "1", "--no-plot", "--out", str(out)]) == 0
    assert (out / "results.csv").exists() and not (out / "learning_curves.png").exists()
