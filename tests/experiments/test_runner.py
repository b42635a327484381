"""Interrupted sweeps resume to exactly the results of uninterrupted ones."""

import json
import os
import signal
import subprocess
import sys
import time
from functools import partial

import numpy as np
import pytest

from groupps.algorithms import ALGORITHMS, uses_groups
from groupps.cli import main
from groupps.experiments.runner import NO_GROUPING, RunSpec, run
from groupps.tasks import TASKS, SynergyTask

ARGS = ["--iterations", "60", "--rollouts", "10", "--keep", "5", "--seeds", "3", "--checkpoint-every", "5"]
ARGS += ["--no-plot"]  # the figure is tested in test_results


def command(out):
    return ["run", *ARGS, "--workers", "1", "--out", str(out)]


def test_a_sweep_killed_midway_resumes_to_the_uninterrupted_results(tmp_path):
    reference, killed = tmp_path / "reference", tmp_path / "killed"
    assert main(command(reference)) == 0
    process = subprocess.Popen(
        [sys.executable, "-m", "groupps.cli", *command(killed)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    second = killed / "runs" / "groups-four-seed1"
    deadline = time.monotonic() + 120
    while not (second / "checkpoint.ckpt").exists():
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.002)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    first = killed / "runs" / "groups-four-seed0"
    assert (first / "policy.npz").exists()
    assert not (second / "policy.npz").exists()
    finished_at = (first / "policy.npz").stat().st_mtime_ns
    assert main(command(killed)) == 0
    assert (killed / "results.csv").read_text() == (reference / "results.csv").read_text()
    assert (first / "policy.npz").stat().st_mtime_ns == finished_at  # skipped, not run again
    assert not (second / "checkpoint.ckpt").exists()
    for seed in range(3):
        name = f"runs/groups-four-seed{seed}/metrics.csv"
        assert (killed / name).read_text() == (reference / name).read_text()


def test_a_damaged_checkpoint_is_an_error_not_a_fresh_start(tmp_path, capsys):
    out = tmp_path / "out"
    folder = out / "runs" / "groups-four-seed0"
    folder.mkdir(parents=True)
    (folder / "checkpoint.ckpt").write_bytes(b"PK\x03\x04 truncated")
    assert main(command(out)) == 2
    assert "checkpoint.ckpt is damaged" in " ".join(capsys.readouterr().err.split())
    assert not (folder / "policy.npz").exists()


def test_an_output_folder_of_other_settings_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    tiny = ["run", "--iterations", "2", "--rollouts", "10", "--keep", "5", "--seeds", "1", "--workers", "1"]
    assert main([*tiny, "--out", str(out)]) == 0
    before = (out / "results.csv").read_text()
    assert main([*tiny, "--profile", "paper", "--out", str(out)]) == 2
    assert "holds a run with other settings" in " ".join(capsys.readouterr().err.split())
    assert (out / "results.csv").read_text() == before


def test_sample_reuse_tells_the_union_and_survives_a_checkpoint(tmp_path, monkeypatch):
    from groupps.algorithms.groups import GrouPS
    from groupps.experiments.runner import RunSpec, run

    told = []
    original = GrouPS.tell

    def spy(self, controllers, returns, features=None, episode_returns=None):
        told.append(len(returns))
        return original(self, controllers, returns, features, episode_returns)

    monkeypatch.setattr(GrouPS, "tell", spy)
    spec = RunSpec(iterations=6, rollouts=10, keep=10, reuse=10)
    straight = run(spec)
    assert told == [10, 20, 20, 20, 20, 20]  # the first iteration has nothing to reuse
    # run() keeps its last checkpoint (iteration 3) until the sweep saves the finished run, so a
    # second call resumes from it: it must end exactly where the straight run ended
    path = tmp_path / "run.ckpt"
    run(spec, checkpoint_path=path, checkpoint_every=3)
    told.clear()
    resumed = run(spec, checkpoint_path=path, checkpoint_every=3)
    assert told == [20, 20, 20]
    assert resumed.rows == straight.rows
    no_reuse = run(RunSpec(iterations=6, rollouts=10, keep=10))
    assert no_reuse.rows[-1]["summed_distance"] != straight.rows[-1]["summed_distance"]


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_every_method_resumes_a_run_exactly(tmp_path, monkeypatch, algorithm):
    # a task with noisy returns, so that the task's generator must be restored too
    monkeypatch.setitem(TASKS, "synergy-noisy", partial(SynergyTask, noise=0.3, name="synergy-noisy"))
    grouping = "true" if uses_groups(algorithm) else "none"
    spec = RunSpec("synergy-noisy", algorithm, grouping, iterations=6, rollouts=10, keep=5)
    straight = run(spec)
    path = tmp_path / "run.ckpt"
    run(spec, checkpoint_path=path, checkpoint_every=3)  # leaves its checkpoint of iteration 3
    resumed = run(spec, checkpoint_path=path, checkpoint_every=3)
    assert resumed.rows == straight.rows
    for name, array in straight.policy.items():
        np.testing.assert_array_equal(resumed.policy[name], array)


def test_a_crafted_run_checkpoint_is_refused_by_field(tmp_path):
    from tests.test_checkpoint import rewrite

    spec = RunSpec(iterations=6, rollouts=10, keep=5)
    path = tmp_path / "run.ckpt"
    run(spec, checkpoint_path=path, checkpoint_every=3)
    other = RunSpec(iterations=6, rollouts=10, keep=5, seed=1)
    with pytest.raises(ValueError, match="is a checkpoint of another run"):
        run(other, checkpoint_path=path)

    def bad_row(state):
        state["rows"][2]["iteration"] = 7

    rewrite(path, bad_row, out=tmp_path / "rows.ckpt")
    with pytest.raises(ValueError, match=r"run\.rows\[2\] must be row number i"):
        run(spec, checkpoint_path=tmp_path / "rows.ckpt")

    def bad_previous(state):
        state["previous"]["returns"] = [1.0]

    rewrite(path, bad_previous, out=tmp_path / "previous.ckpt")
    with pytest.raises(ValueError, match=r"run\.previous\.returns must be an array"):
        run(spec, checkpoint_path=tmp_path / "previous.ckpt")


def test_a_run_folder_of_other_optimiser_settings_under_the_same_spec_is_refused(tmp_path, capsys):
    """A profile whose settings change between versions (as the default did after 0.3.0) keeps its
    name: the run folder's settings.json, not its spec, tells the runs apart."""
    out = tmp_path / "out"
    tiny = ["run", "--iterations", "2", "--rollouts", "10", "--keep", "5", "--seeds", "1", "--workers", "1"]
    assert main([*tiny, "--out", str(out)]) == 0
    settings = out / "runs" / "groups-four-seed0" / "settings.json"
    assert '"memory": 0.3' in settings.read_text()  # the optimiser's settings, as the spec built them
    before = (out / "results.csv").read_text()
    assert main([*tiny, "--out", str(out)]) == 0  # the same settings: the finished run is kept
    assert (out / "results.csv").read_text() == before
    written = json.loads(settings.read_text())
    # a setting added since: the folder's run was made without it, as if it were off
    settings.write_text(json.dumps({k: v for k, v in written.items() if k != "mirrored"}))
    assert main([*tiny, "--out", str(out)]) == 2  # the default's mirrors are on now
    assert "(mirrored differ)" in " ".join(capsys.readouterr().err.split())
    assert main([*tiny, "--profile", "groups=unmirrored", "--out", str(out / "off")]) == 0
    off = out / "off" / "runs" / "groups-four-seed0" / "settings.json"
    off.write_text(json.dumps({k: v for k, v in json.loads(off.read_text()).items() if k != "mirrored"}))
    kept = (out / "off" / "results.csv").read_text()
    assert main([*tiny, "--profile", "groups=unmirrored", "--out", str(out / "off")]) == 0
    assert (out / "off" / "results.csv").read_text() == kept  # matched as unmirrored: kept
    settings.write_text(json.dumps(written | {"memory": None}))
    assert main([*tiny, "--out", str(out)]) == 2
    assert "holds a run made with other settings of profile 'default' (memory differ)" in " ".join(
        capsys.readouterr().err.split()
    )
    settings.unlink()  # as a folder of 0.3.0, which did not write the file
    assert main([*tiny, "--out", str(out)]) == 2
    assert "holds a run of an earlier groupps that did not record its settings" in " ".join(
        capsys.readouterr().err.split()
    )
    assert (out / "results.csv").read_text() == before


def test_a_sweep_checked_twice_builds_each_spec_once(monkeypatch):
    """The command line checks a sweep before its progress bar, and run_sweep checks it again."""
    from groupps.experiments.runner import RunSpec, check_sweep

    built = []
    original = RunSpec.build

    def counting_build(self, *args, **kwargs):
        built.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(RunSpec, "build", counting_build)
    specs = [RunSpec(seed=seed, iterations=3, task_options='{"n_links": 6}') for seed in (101, 102)]
    assert check_sweep(specs) == check_sweep(specs)
    assert built == specs
    with pytest.raises(ValueError, match="the same run twice"):
        check_sweep([specs[0], specs[0]])


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_a_run_scales_every_methods_starting_exploration_by_the_tasks_scale(algorithm):
    grouping = "one" if uses_groups(algorithm) else NO_GROUPING
    profile = ALGORITHMS[algorithm].profiles["default"]
    setting = profile.exploration_setting
    assert setting in profile.settings()
    for task_name in ("bimanual", "bimanual-25"):
        task, opt = RunSpec(task=task_name, algorithm=algorithm, grouping=grouping, seed=0).build()
        scaled = profile.scaled_exploration(task.exploration_scale)
        assert getattr(opt.config, setting) == getattr(scaled, setting)
    _, opt = RunSpec(task="bimanual-25", algorithm=algorithm, grouping=grouping, seed=0).build({setting: 0.5})
    assert getattr(opt.config, setting) == 0.5  # a variance given is taken as it is


def test_settings_of_a_run_replace_its_profiles_and_bad_ones_are_refused_by_name():
    _, opt = RunSpec(task="bimanual-25", settings='{"latent_dim": 1, "initial_variance": 0.5}').build()
    assert opt.latent_dim == 1 and opt.config.initial_variance == 0.5  # no exploration scale
    with pytest.raises(ValueError, match=r"unknown setting 'latent_dims' of groups \(did you mean"):
        RunSpec(settings='{"latent_dims": 1}').check()
    with pytest.raises(ValueError, match="'keep' is not given as a setting but as the run's keep"):
        RunSpec(settings='{"keep": 3}').check()
    with pytest.raises(ValueError, match="'options' is not given as a setting but as the run's cma_options"):
        RunSpec(algorithm="cmaes", grouping=NO_GROUPING, settings='{"options": {}}').check()
    with pytest.raises(ValueError, match="latent_dim must be an integer >= 1"):
        RunSpec(settings='{"latent_dim": 0}').build()


def test_a_run_checkpoint_from_before_the_settings_field_resumes(tmp_path):
    from tests.test_checkpoint import rewrite

    spec = RunSpec(iterations=6, rollouts=10, keep=5)
    path = tmp_path / "run.ckpt"
    straight = run(spec, checkpoint_path=path, checkpoint_every=3)

    def drop_settings(state):
        del state["spec"]["settings"]

    rewrite(path, drop_settings, out=tmp_path / "old.ckpt")
    assert run(spec, checkpoint_path=tmp_path / "old.ckpt").rows == straight.rows
