import re

import numpy as np
import pytest

from groupps.cli import main
from groupps.experiments.store import read_csv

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


def test_version_is_the_package_metadatas(capsys):
    from importlib.metadata import version

    import groupps

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert (
        capsys.readouterr().out.strip() == f"groupps {version('groupps')}" == f"groupps {groupps.__version__}"
    )
