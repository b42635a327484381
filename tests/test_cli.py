"""The command line: runs write their results and policies, bad input is an error that writes
nothing, every task runs every algorithm with its own default grouping, names that are not known
get the close matches, and ``groupps list`` says what exists."""

import importlib.util
import json
import re

import numpy as np
import pytest

from groupps.algorithms import ALGORITHMS, uses_groups
from groupps.cli import main
from groupps.experiments.store import read_csv
from groupps.tasks import TASKS

TINY = ["--iterations", "3", "--rollouts", "10", "--keep", "5", "--seeds", "2"]


COLUMNS = [
    "task", "algorithm", "grouping", "profile", "seed", "iteration", "rollouts",
    "summed_distance", "policy_return", "mean_return", "exploration_rms",
]  # fmt: skip


def test_run_writes_results_and_policies(tmp_path):
    out = tmp_path / "out"
    assert main(["run", *TINY, "--grouping", "four", "arms", "--workers", "1", "--out", str(out)]) == 0
    rows = read_csv(out / "results.csv")
    assert list(rows[0]) == COLUMNS
    assert len(rows) == 2 * 2 * 4  # groupings x seeds x (iterations + 1)
    first = [r for r in rows if r["grouping"] == "arms" and r["seed"] == "1"]
    assert [int(r["iteration"]) for r in first] == [0, 1, 2, 3]
    assert [int(r["rollouts"]) for r in first] == [0, 10, 20, 30]
    assert float(first[0]["summed_distance"]) == pytest.approx(216.996, abs=1e-3)
    assert first[0]["mean_return"] == "" and float(first[1]["mean_return"]) > 0
    assert first[0]["exploration_rms"] == "" and float(first[1]["exploration_rms"]) > 0
    policy = np.load(out / "runs" / "groups-arms-seed1" / "policy.npz")
    assert policy["M"].shape == (12, 11) and policy["W"].shape == (12, 6)
    assert policy["tau"].shape == (2,) and policy["alpha"].shape == (2, 6)
    assert policy["group_of"].tolist() == [0] * 6 + [1] * 6
    assert policy["features"].shape == (25, 11)
    assert policy["joint_names"][0] == "1l"
    assert (out / "runs" / "groups-arms-seed1" / "config.json").exists()
    assert not list(out.rglob("*.tmp"))


def test_methods_without_groups_record_none(tmp_path):
    assert main(["run", *TINY, "--algorithm", "cmaes", "--out", str(tmp_path)]) == 0
    rows = read_csv(tmp_path / "results.csv")
    assert {r["grouping"] for r in rows} == {"none"}
    assert (tmp_path / "runs" / "cmaes-none-seed0" / "policy.npz").exists()


def test_same_seed_same_numbers_whatever_the_workers(tmp_path):
    assert main(["run", *TINY, "--workers", "1", "--out", str(tmp_path / "a")]) == 0
    assert main(["run", *TINY, "--workers", "2", "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "results.csv").read_text() == (tmp_path / "b" / "results.csv").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "nao"], "unknown task 'nao'"),
        (["--grouping", "five"], "unknown grouping 'five'"),
        (["--algorithm", "sgd"], "unknown algorithm 'sgd'"),
        (["--profile", "fast"], "unknown profile 'fast'"),
        (["--keep", "40"], r"keep \(40\) must not exceed rollouts \(30\)"),
        (["--iterations", "0"], "iterations must be an integer >= 1"),
        (["--seeds", "0"], "--seeds must be >= 1"),
        (
            ["--algorithm", "power", "--grouping", "four"],
            "power does not use groups: its grouping must be 'none'",
        ),
        (["--grouping", "none"], "groups needs a grouping; bimanual has: one, arms"),
        (["--algorithm", "cmaes", "--reuse", "5"], "cmaes cannot be told reused samples"),
        (["--reuse", "31"], r"reuse must be an integer in 0..rollouts=30"),
        (["--algorithm", "sepcma", "--cma-option", "CMA_diagnal=True"], "unknown pycma option 'CMA_diagnal'"),
        (["--algorithm", "cmaes", "--cma-option", "CMA_elitist"], "--cma-option takes NAME=VALUE"),
        (
            ["--cma-option", "CMA_elitist=True"],
            "pycma options apply to the CMA-ES family only, not to groups",
        ),
        (["--setting", "latent_dims=1"], "unknown setting 'latent_dims' of groups"),
        (["--setting", "latent_dim=0"], "latent_dim must be an integer >= 1, got 0"),
        (
            ["--setting", "population_size=8"],
            "'population_size' is not given as a setting but as the run's rollouts",
        ),
        (["--setting", "latent_dim"], "--setting takes NAME=VALUE"),
    ],
)
def test_bad_input_is_an_error_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["run", *args, "--out", str(out)]) == 2
    err = " ".join(capsys.readouterr().err.split())  # rich wraps long lines
    assert re.search(message, err), err
    assert not out.exists()


def test_the_exploration_column_is_the_spread_the_method_samples_with(tmp_path):
    # PoWER samples every controller entry with its static variance (0.35 in the default profile)
    assert main(["run", *TINY, "--algorithm", "power", "--out", str(tmp_path)]) == 0
    rows = read_csv(tmp_path / "results.csv")
    spreads = [float(r["exploration_rms"]) for r in rows if r["iteration"] != "0"]
    assert len(spreads) == 2 * 3
    np.testing.assert_allclose(spreads, np.sqrt(0.35), rtol=0.06)  # 10 x 12 x 11 samples each


def test_pycma_options_reach_the_strategy_and_the_run_config(tmp_path):
    args = ["run", *TINY, "--algorithm", "vkdcma", "--cma-option", "CMA_elitist=True", "--workers", "1"]
    assert main([*args, "--cma-option", "tolfun=1e-12", "--out", str(tmp_path)]) == 0
    config = (tmp_path / "runs" / "vkdcma-none-seed0" / "config.json").read_text()
    assert '"cma_options": "{\\"CMA_elitist\\": true, \\"tolfun\\": 1e-12}"' in config
    from groupps.experiments.runner import RunSpec

    _, opt = RunSpec(algorithm="vkdcma", grouping="none", cma_options='{"CMA_elitist": true}').build()
    assert opt.es.opts["CMA_elitist"] is True and type(opt.es.sm).__name__ == "GaussVkDSampler"


def test_settings_reach_the_optimiser_and_the_run_config(tmp_path):
    args = ["run", *TINY, "--profile", "memory", "--setting", "latent_dim=1", "--setting", "memory=0.5"]
    assert main([*args, "--workers", "1", "--out", str(tmp_path)]) == 0
    config = (tmp_path / "runs" / "groups-four-seed0" / "config.json").read_text()
    assert '"settings": "{\\"latent_dim\\": 1, \\"memory\\": 0.5}"' in config
    from groupps.experiments.runner import RunSpec

    _, opt = RunSpec(profile="memory", settings='{"latent_dim": 1, "memory": 0.5}').build()
    assert (opt.latent_dim, opt.config.memory, opt.config.step_size) == (1, 0.5, "csa")


@pytest.mark.parametrize("text", ["False", "false"])
def test_a_boolean_setting_is_read_in_python_or_json_spelling(tmp_path, text):
    args = ["run", *TINY, "--setting", f"mirrored={text}", "--setting", "step_size=csa"]
    assert main([*args, "--workers", "1", "--out", str(tmp_path)]) == 0
    config = json.loads((tmp_path / "runs" / "groups-four-seed0" / "config.json").read_text())
    assert json.loads(config["settings"]) == {"mirrored": False, "step_size": "csa"}


def test_version_is_the_package_metadatas(capsys):
    from importlib.metadata import version

    import groupps

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert (
        capsys.readouterr().out.strip() == f"groupps {version('groupps')}" == f"groupps {groupps.__version__}"
    )


NEEDS_MUJOCO = {"humanoid", "humanoid-small-feet"}


HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None


@pytest.mark.parametrize("task", sorted(TASKS))
@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_every_task_runs_every_algorithm_without_a_grouping(tmp_path, task, algorithm):
    if task in NEEDS_MUJOCO and not HAS_MUJOCO:
        pytest.skip("needs the mujoco extra")
    tiny = ["--iterations", "1", "--seeds", "1", "--rollouts", "10", "--keep", "5", "--workers", "1"]
    tiny.append("--no-plot")  # the figure is tested once, in test_results
    assert main(["run", "--task", task, "--algorithm", algorithm, *tiny, "--out", str(tmp_path)]) == 0
    rows = read_csv(tmp_path / "results.csv")
    expected = TASKS[task]().default_grouping if uses_groups(algorithm) else "none"
    assert {r["grouping"] for r in rows} == {expected} and len(rows) == 2


def test_list_json_names_every_registry_entry(capsys):
    assert main(["list", "tasks", "--json"]) == 0
    tasks = json.loads(capsys.readouterr().out)
    assert [t["name"] for t in tasks["tasks"]] == list(TASKS)
    assert set(tasks["forms"]) == {"bimanual-<n>", "gym:<env id>", "gym-state:<env id>"}
    bimanual = tasks["tasks"][0]
    assert (bimanual["action_dim"], bimanual["features"], bimanual["steps"]) == (12, 11, 25)
    assert bimanual["default_grouping"] == "four"
    assert bimanual["groupings"]["four"] == [
        ["1l", "2l", "3l", "4l"],
        ["5l", "6l"],
        ["1r", "2r", "3r", "4r"],
        ["5r", "6r"],
    ]
    assert main(["list", "algorithms", "--json"]) == 0
    algorithms = json.loads(capsys.readouterr().out)
    assert [a["name"] for a in algorithms] == list(ALGORITHMS)
    assert all("default" in a["profiles"] for a in algorithms)
    # the GrouPS paper's methods have its settings; ARS came later, its paper's are per environment
    assert all("paper" in a["profiles"] for a in algorithms if a["name"] != "ars")
    groups = algorithms[0]
    assert groups["uses_groups"] and groups["profiles"]["rotation"]["rotation"] is True


def test_list_prints_tables(capsys):
    assert main(["list", "tasks"]) == 0
    out = capsys.readouterr().out
    assert "four*" in out and "gym-state:<env id>" in out
    assert main(["list", "algorithms"]) == 0
    assert "vkdcma" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "bimanul"], "unknown task 'bimanul' (did you mean 'bimanual'"),
        (["--algorithm", "cmaes2"], "unknown algorithm 'cmaes2' (did you mean 'cmaes'"),
        (["--grouping", "fuor"], "unknown grouping 'fuor' for task 'bimanual' (did you mean 'four'?)"),
        (["--profile", "defualt"], "unknown profile 'defualt' (did you mean 'default'?)"),
    ],
)
def test_misspelt_names_get_the_close_matches(tmp_path, capsys, args, message):
    assert main(["run", *args, "--out", str(tmp_path / "out")]) == 2
    assert message in " ".join(capsys.readouterr().err.split())


@pytest.mark.mujoco
def test_a_gym_task_is_named_as_it_was_typed(tmp_path, capsys):
    pytest.importorskip("gymnasium")
    args = ["run", "--task", "gym-state:Pendulum-v1", "--grouping", "four", "--out", str(tmp_path / "out")]
    assert main(args) == 2
    assert "unknown grouping 'four' for task 'gym-state:Pendulum-v1'" in " ".join(
        capsys.readouterr().err.split()
    )


def test_help_shows_the_task_forms_and_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "gym-state:<env id>" in text and "(default: 30)" in text and "(default: bimanual)" in text


def test_the_profile_help_is_built_from_the_registrys_declared_names_which_are_the_profiles():
    from groupps.algorithms import ALGORITHMS
    from groupps.commands import profile_help

    assert all(entry.profile_names == tuple(entry.profiles) for entry in ALGORITHMS.values())
    text = profile_help()
    assert (
        "paper for all but ars (also: groups classic, rotation, adaptive, es, unmirrored, memory, "
        "progress, curvature and moment;" in text
    )
    assert (
        "pepper classic, adaptive, es, unmirrored, memory, progress, curvature and moment; "
        "cmaes, sepcma and vkdcma mirrored; ars all)" in text
    )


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


def test_lost_workers_and_failed_runs_exit_1_as_unfinished_not_2_as_bad_input(monkeypatch, capsys):
    import groupps.cli
    from groupps.experiments.backends import LostWorkers

    def loses(args, console):
        raise LostWorkers(["groups-four-seed3"], 3)

    monkeypatch.setitem(groupps.cli.COMMANDS, "run", loses)
    assert main(["run", "--out", "unused"]) == 1
    assert "groups-four-seed3; the other runs finished" in capsys.readouterr().err
