"""reproduce scaling at a tiny size writes every file, with the synergy columns where they apply."""

from groupps.experiments.store import read_csv

from .looking import plot_and_compare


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


def test_reproduce_valley_at_a_tiny_size_writes_its_study_with_the_angles(tmp_path, capsys):
    from groupps.cli import main

    out = tmp_path / "valley"
    args = ["reproduce", "valley", "--seeds", "1", "--iterations", "2", "--workers", "1", "--out", str(out)]
    assert main(args) == 0
    assert "wrote summary.csv, valley.png and valley.pdf" in " ".join(capsys.readouterr().err.split())
    summary = read_csv(out / "summary.csv")
    assert [s["task"] for s in summary][::7] == ["valley-36", "valley-72"]
    assert all(0 <= float(s["angle_deg"]) <= 90 for s in summary if s["algorithm"] == "groups")
    for name in ("valley.png", "valley.pdf", "valley-36/valley-36.png"):
        assert (out / name).stat().st_size > 0
    plot_and_compare(out, tmp_path, capsys, ["valley-36", "valley-72"])
