"""The paper's named experiments: a tiny reproduce fig4 writes every file, bad seeds and unknown names are
errors that write nothing, and the grouping experiments compare against the original partition."""

import pytest

from groupps.cli import main
from groupps.experiments.reproduce import EXPERIMENTS
from groupps.experiments.store import read_csv

from .looking import plot_and_compare


def test_reproduce_fig4_at_a_tiny_size_writes_every_file(tmp_path, capsys):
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
    compared = plot_and_compare(out, tmp_path, capsys, ["bimanual"])
    assert [r["method"] for r in compared][:2] == ["groups (four)", "groups (arms)"]  # the reference first


@pytest.mark.parametrize("name", ["fig4", "scaling", "valley"])
def test_zero_seeds_is_an_error_not_the_default(tmp_path, capsys, name):
    assert main(["reproduce", name, "--seeds", "0", "--out", str(tmp_path / "x")]) == 2
    assert "seeds must be an integer >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("name", ["fig6", "valley"])
def test_zero_iterations_is_an_error_not_the_default(tmp_path, capsys, name):
    assert main(["reproduce", name, "--iterations", "0", "--out", str(tmp_path / "x")]) == 2
    assert "iterations must be an integer >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_unknown_experiment_writes_nothing(tmp_path, capsys):
    assert main(["reproduce", "fig9", "--out", str(tmp_path / "x")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "unknown experiment 'fig9' (did you mean 'fig6' or 'fig5' or 'fig4'?); known: fig4" in err
    assert not (tmp_path / "x").exists()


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
