"""``reproduce locomotion``: the methods per body, episodes to a threshold, bad names, and a tiny run
that writes every file."""

import json

import pytest

from groupps.cli import main
from groupps.experiments import locomotion
from groupps.experiments.locomotion import (
    ARS_TABLE_1,
    Benchmark,
    RunOutcome,
    episodes_to_threshold,
    experiments,
    methods,
    run_outcome,
)
from groupps.experiments.store import read_csv

from .looking import plot_and_compare


def test_episodes_to_threshold_is_the_first_crossing_of_the_mean_policy():
    returns = [-5.0, 10.0, 40.0, 20.0, 60.0]
    rows = [{"negative_return": repr(-g), "rollouts": str(30 * i)} for i, g in enumerate(returns)]
    assert episodes_to_threshold(rows, 30.0) == 60
    assert episodes_to_threshold(rows, 40.0) == 60
    assert episodes_to_threshold(rows, 50.0) == 120
    assert episodes_to_threshold(rows, -10.0) == 0
    assert episodes_to_threshold(rows, 61.0) is None


def test_a_runs_outcome_is_its_last_return_its_best_after_an_update_and_its_first_crossing():
    returns = [70.0, 10.0, 40.0, 20.0]  # the start is best, but it is no update's
    rows = [{"negative_return": repr(-g), "rollouts": str(30 * i)} for i, g in enumerate(returns)]
    assert run_outcome(rows, 30.0) == RunOutcome(20.0, 40.0, 0)
    assert run_outcome(rows, 80.0) == RunOutcome(20.0, 40.0, None)


def test_bodies_with_limbs_get_their_limb_grouping_first_and_every_body_one_group():
    cheetah = [key for key, _ in methods("HalfCheetah-v5")]
    assert cheetah[:2] == [("groups", "legs"), ("groups", "one")]
    assert ("cmaes", "none") in cheetah and ("power", "none") in cheetah
    assert methods("Hopper-v5")[0][0] == ("groups", "one")
    (_, ant), (_, hopper) = experiments(("Ant-v5", "Hopper-v5"))
    assert ant.reference == ("groups", "legs") and hopper.reference == ("groups", "one")
    assert ant.task == "gym-state:Ant-v5" and ant.seeds == 5


def test_an_unknown_environment_is_refused_with_the_close_match():
    with pytest.raises(
        ValueError, match=r"unknown locomotion environment 'Hoper-v5' \(did you mean 'Hopper-v5'"
    ):
        experiments(("Hoper-v5",))


def test_zero_iterations_is_an_error_not_each_environments_budget(tmp_path, capsys):
    argv = ["reproduce", "locomotion", "--environments", "Hopper-v5", "--iterations", "0"]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert "iterations must be an integer >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert locomotion.budget("Hopper-v5") == 66  # 1980 episodes: at least ARS V2-t's 1973


def test_environments_is_refused_for_other_experiments(capsys):
    assert main(["reproduce", "fig4", "--environments", "Hopper-v5", "--out", "unused"]) == 2
    assert "--environments applies to reproduce locomotion only" in capsys.readouterr().err


@pytest.mark.mujoco
def test_a_two_iteration_locomotion_run_writes_its_files(tmp_path, monkeypatch, capsys):
    pytest.importorskip("gymnasium")
    # a threshold every policy passes, so that the counting path runs: reached before any update
    monkeypatch.setitem(ARS_TABLE_1, "Hopper-v5", Benchmark(episodes=60, threshold=-1e9, ars_episodes=1973))
    argv = ["reproduce", "locomotion", "--environments", "Hopper-v5", "--seeds", "1", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    summary = read_csv(tmp_path / "summary.csv")
    assert [s["method"] for s in summary] == [label for _, label in methods("Hopper-v5")]
    # ARS's 16 rollouts an iteration (N = 8) take 4 iterations to reach the others' 60 episodes
    assert [s["episodes"] for s in summary] == ["64" if "ARS" in s["method"] else "60" for s in summary]
    assert all(s["seeds_reaching"] == "1" for s in summary)
    assert all(
        s["median_episodes_to_threshold"] == "0.0" and s["episodes_to_threshold"] == "0" for s in summary
    )
    for name in ("locomotion.png", "locomotion.pdf", "Hopper-v5/results.csv", "Hopper-v5/Hopper-v5.png"):
        assert (tmp_path / name).stat().st_size > 0
    rows = read_csv(tmp_path / "Hopper-v5" / "results.csv")
    assert {int(r["iteration"]) for r in rows if r["algorithm"] != "ars"} == {0, 1, 2}
    assert max(int(r["iteration"]) for r in rows if r["algorithm"] == "ars") == 4
    plot_and_compare(tmp_path, tmp_path / "Hopper-v5", capsys, ["gym-state:Hopper-v5"])


@pytest.mark.mujoco
def test_the_published_threshold_is_not_reached_by_two_iterations(tmp_path):
    pytest.importorskip("gymnasium")
    rows = locomotion.locomotion(tmp_path, environments=("Hopper-v5",), seeds=1, iterations=1)
    assert all(r["seeds_reaching"] == 0 and r["median_episodes_to_threshold"] == "" for r in rows)
    assert all(r["episodes_to_threshold"] == "-" and r["threshold"] == 3120 for r in rows)


def test_the_docs_quote_ars_hyperparameters_as_the_code_has_them():
    from pathlib import Path

    from groupps.experiments.locomotion import ARS_HYPERPARAMETERS

    page = (Path(__file__).parents[2] / "docs" / "locomotion.md").read_text()
    for env_id, ars in ARS_HYPERPARAMETERS.items():
        row = (
            f"| {env_id} | {ars.step_size:g} | {ars.noise:g} | {ars.directions} | {ars.top} | {ars.shift:g} |"
        )
        assert row in page, row


def test_every_method_gets_the_budget_in_episodes_and_ars_its_papers_population():
    runs = locomotion.sweeps(2, None, "default", ("Swimmer-v5", "HalfCheetah-v5"))
    for env_id, found in runs.items():
        episodes = {r.algorithm: r.rollouts * r.iterations for r in found}
        ars = next(r for r in found if r.algorithm == "ars")
        paper = locomotion.ARS_HYPERPARAMETERS[env_id]
        assert ars.rollouts == 2 * paper.directions and json.loads(ars.settings)["top"] == paper.top
        budget = ARS_TABLE_1[env_id].episodes
        assert budget >= ARS_TABLE_1[env_id].ars_episodes
        # ARS's population need not divide the budget: it gets the fewest iterations reaching it
        assert all(n == budget for a, n in episodes.items() if a != "ars")
        assert budget <= episodes["ars"] < budget + ars.rollouts
    hopper = locomotion.sweeps(1, None, "default", ("Hopper-v5",), episodes=100)["Hopper-v5"]
    # 100 episodes: 4 iterations of 30 (120), and ARS 8 of 16 (128) for the others' 120
    assert {(r.algorithm, r.iterations) for r in hopper} >= {("groups", 4), ("ars", 8)}
    # ARS alone trains on Hopper's rewards less the survival bonus, and on its own policy class
    # (no constant feature), as its paper does
    assert {r.algorithm: r.parsed_task_options() for r in hopper}["ars"] == {"shift": 1.0, "bias": False}
    assert all(r.task_options == "" for r in hopper if r.algorithm != "ars")
    for found in runs.values():  # Swimmer, HalfCheetah
        assert all(r.task_options == "" for r in found if r.algorithm != "ars")
        assert next(r for r in found if r.algorithm == "ars").parsed_task_options() == {"bias": False}


def test_the_budget_is_refused_with_iterations_or_for_another_study(tmp_path, capsys):
    both = ["reproduce", "locomotion", "--budget", "60", "--iterations", "2", "--out", str(tmp_path / "x")]
    assert main(both) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["reproduce", "locomotion", "--budget", "0", "--out", str(tmp_path / "x")]) == 2
    assert "budget must be an integer >= 1, got 0" in capsys.readouterr().err
    assert main(["reproduce", "fig4", "--budget", "60", "--out", str(tmp_path / "x")]) == 2
    assert "--budget applies to reproduce locomotion only" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
