"""Stopping well: a signal, a deadline or a failed write ends a sweep with every file whole, and the
same command continues it to the numbers of an uninterrupted sweep. The signal tests send real
signals to a real ``groupps`` process at random moments."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from groupps import checkpoint
from groupps.cli import COMMANDS, main
from groupps.experiments import stopping
from groupps.experiments.backends import LostWorkers, ProcessBackend
from groupps.experiments.runner import FailedRuns, RunSpec, SweepOptions, _RunState, run, run_sweep

SPEC = RunSpec(task="synergy-30", grouping="true", iterations=12, rollouts=10, keep=5)
SWEEP = ["run", "--task", "synergy-30", "--iterations", "20", "--seeds", "2"]
SWEEP += ["--rollouts", "10", "--keep", "5", "--no-plot"]  # the figure is tested in test_results


def test_a_stop_request_saves_the_run_at_its_iteration_and_it_continues_exactly(tmp_path):
    straight = run(SPEC)
    path = tmp_path / "run.ckpt"
    calls = []

    def ask_to_stop_after_five():
        calls.append(1)
        if len(calls) == 5:
            stopping._received.append(signal.SIGINT)

    try:
        with pytest.raises(stopping.Interrupted) as stopped:
            run(SPEC, ask_to_stop_after_five, path, checkpoint_every=100)
    finally:
        stopping._received.clear()
    assert stopped.value.exit_status == 130
    assert path.is_file()  # saved at the stop, though no checkpoint was due
    resumed = run(SPEC, checkpoint_path=path, checkpoint_every=100)
    assert resumed.rows == straight.rows


def test_an_iteration_past_its_deadline_is_run_again_from_the_checkpoint(tmp_path, monkeypatch):
    step = _RunState.step
    hung = []

    def hangs_once_at_iteration_7(self, iteration):
        if iteration == 7 and not hung:
            hung.append(iteration)
            time.sleep(5)
        step(self, iteration)

    straight = run_sweep([SPEC], tmp_path / "straight")
    monkeypatch.setattr(_RunState, "step", hangs_once_at_iteration_7)
    rows = run_sweep([SPEC], tmp_path / "hung", SweepOptions(iteration_timeout=0.5, checkpoint_every=5))
    assert hung == [7] and rows == straight


def test_a_run_that_always_hangs_is_given_up_by_name_and_the_others_finish(tmp_path, monkeypatch):
    step = _RunState.step

    def seed_1_hangs(self, iteration):
        if self.spec.seed == 1 and iteration == 3:
            time.sleep(5)
        step(self, iteration)

    monkeypatch.setattr(_RunState, "step", seed_1_hangs)
    specs = [SPEC, RunSpec(**{**SPEC.__dict__, "seed": 1})]
    message = r"groups-true-seed1: iteration 3 of groups-true-seed1 took more than 0.3 s"
    with pytest.raises(FailedRuns, match=message):
        run_sweep(specs, tmp_path, SweepOptions(iteration_timeout=0.3))
    assert (tmp_path / "runs" / "groups-true-seed0" / "policy.npz").is_file()
    assert not (tmp_path / "runs" / "groups-true-seed1" / "policy.npz").exists()


def test_a_worker_hung_outside_python_is_ended_and_its_run_named(tmp_path, monkeypatch):
    monkeypatch.setattr(stopping, "HARD_STOP_MARGIN", 0.5)  # the forked workers inherit it
    step = _RunState.step

    def hangs_in_c(self, iteration):
        if self.spec.seed == 1 and iteration == 2:
            signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])  # no Python handler runs, as in C
            time.sleep(30)
        step(self, iteration)

    monkeypatch.setattr(_RunState, "step", hangs_in_c)
    specs = [SPEC, RunSpec(**{**SPEC.__dict__, "seed": 1})]
    with pytest.raises(LostWorkers, match="groups-true-seed1"):
        run_sweep(specs, tmp_path, SweepOptions(backend=ProcessBackend(2), iteration_timeout=0.3))
    assert (tmp_path / "runs" / "groups-true-seed0" / "policy.npz").is_file()
    assert "Timeout" in (tmp_path / "runs" / "groups-true-seed1" / "hang.log").read_text()  # where it hung


def test_the_command_line_says_which_runs_failed_and_exits_with_1(tmp_path, monkeypatch, capsys):
    step = _RunState.step

    def hangs(self, iteration):
        if iteration == 2:
            time.sleep(5)
        step(self, iteration)

    monkeypatch.setattr(_RunState, "step", hangs)
    args = [*SWEEP, "--seeds", "1", "--workers", "1", "--iteration-timeout", "0.3", "--out", str(tmp_path)]
    assert main(args) == 1
    err = " ".join(capsys.readouterr().err.split())
    assert "1 run(s) failed" in err and "took more than 0.3 s" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("code", "cause"), [(errno.ENOSPC, "No space left on device"), (errno.EACCES, "Permission denied")]
)
def test_a_failed_write_names_the_path_and_keeps_the_finished_runs(
    tmp_path, monkeypatch, capsys, code, cause
):
    out = tmp_path / "sweep"
    assert main([*SWEEP, "--seeds", "1", "--workers", "1", "--out", str(out)]) == 0
    finished = {p: p.read_bytes() for p in (out / "runs").rglob("*") if p.is_file()}
    replace = os.replace

    def refuses_results(src, dst):
        if Path(dst).name == "results.csv":
            raise OSError(code, os.strerror(code))
        replace(src, dst)

    monkeypatch.setattr("groupps.files.os.replace", refuses_results)
    assert main([*SWEEP, "--seeds", "2", "--workers", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "".join(f"{out / 'results.csv'}: {cause}".split()) in "".join(err.split())
    assert "Traceback" not in err
    assert all(p.read_bytes() == data for p, data in finished.items())  # the finished run is intact
    assert not list(out.rglob("*.tmp"))  # no temporary file left behind


def test_ctrl_c_in_a_command_that_is_not_a_sweep_prints_one_line(monkeypatch, capsys):
    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setitem(COMMANDS, "list", interrupted)
    assert main(["list", "tasks"]) == 130
    assert capsys.readouterr().err.strip() == "groupps: interrupted"


TRIES = [(i, "serial" if i < 5 else "process") for i in range(8)]
"""8 tries: 5 on the serial backend, 3 on the process backend; SIGINT and SIGTERM in turn, and every
fifth try a second signal soon after the first."""


def one_try(folder: Path, attempt: int, backend: str, uninterrupted: bytes) -> tuple[str | None, bool]:
    """One sweep sent a signal at a random moment once its runs are about to start, and its
    continuation: what went wrong (or None), and whether the signal stopped the sweep before it
    finished."""
    rng = np.random.default_rng(attempt)
    number = signal.SIGINT if attempt % 2 else signal.SIGTERM
    twice = attempt % 5 == 4
    workers = "1" if backend == "serial" else "2"
    command = [sys.executable, "-m", "groupps", *SWEEP, "--iterations", "40", "--workers", workers]
    command += ["--backend", backend, "--checkpoint-every", "7", "--out", str(folder)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not (folder / "runs").exists() and time.monotonic() < deadline:
        time.sleep(0.02)  # the sweep's folders are written once it is checked, before any run starts
    time.sleep(rng.uniform(0.0, 1.0))
    child.send_signal(number)
    if twice:
        time.sleep(rng.uniform(0.0, 0.3))
        child.send_signal(number)
    _, err = child.communicate(timeout=120)
    text = err.decode()
    where = f"try {attempt} ({backend}, {signal.Signals(number).name}{' twice' if twice else ''})"
    stopped = child.returncode == 128 + number
    if "Traceback" in text:
        return f"{where}: a traceback\n{text}", stopped
    # -number: the signal came after the sweep had finished and its handlers were gone
    if child.returncode not in (0, 128 + number, -number):
        return f"{where}: exit status {child.returncode}\n{text}", stopped
    if stopped and "run the same command to continue" not in text:
        return f"{where}: no line saying how to continue\n{text}", stopped
    again = subprocess.run(command, capture_output=True, timeout=120)
    if again.returncode != 0:
        return f"{where}: the continuation failed\n{again.stderr.decode()}", stopped
    if (folder / "results.csv").read_bytes() != uninterrupted:
        return f"{where}: results.csv differs from an uninterrupted sweep's", stopped
    if list(folder.rglob("*.tmp")):
        return f"{where}: temporary files left behind", stopped
    return None, stopped


def test_signals_at_random_moments_stop_cleanly_and_the_same_command_continues(tmp_path):
    """Each try runs in its own process, two at a time."""
    from concurrent.futures import ThreadPoolExecutor

    reference = tmp_path / "uninterrupted"
    assert main([*SWEEP, "--iterations", "40", "--workers", "1", "--out", str(reference)]) == 0
    uninterrupted = (reference / "results.csv").read_bytes()
    with ThreadPoolExecutor(2) as pool:
        tries = list(pool.map(lambda t: one_try(tmp_path / f"try{t[0]}", *t, uninterrupted), TRIES))
    found = [problem for problem, _ in tries if problem is not None]
    assert not found, "\n\n".join(found)
    stopped = sum(stopped for _, stopped in tries)
    assert stopped >= 6, f"only {stopped} of {len(TRIES)} signals came before the sweep had finished"


@pytest.mark.ray
@pytest.mark.slow
def test_a_signal_stops_a_sweep_on_ray_and_the_same_command_continues(tmp_path):
    pytest.importorskip("ray")
    reference = tmp_path / "uninterrupted"
    assert main([*SWEEP, "--iterations", "60", "--workers", "1", "--out", str(reference)]) == 0
    folder = tmp_path / "ray"
    command = [sys.executable, "-m", "groupps", *SWEEP, "--iterations", "60", "--workers", "2"]
    command += ["--backend", "ray", "--checkpoint-every", "7", "--out", str(folder)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(folder.glob("runs/*/checkpoint.ckpt")) and time.monotonic() < deadline:
        time.sleep(0.2)  # Ray takes a while to start: signal once a run has saved a checkpoint
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    text = err.decode()
    assert "Traceback" not in text
    assert child.returncode in (0, 130), text
    again = subprocess.run(command, capture_output=True, timeout=180)
    assert again.returncode == 0, again.stderr.decode()
    assert (folder / "results.csv").read_bytes() == (reference / "results.csv").read_bytes()


def test_two_signals_during_a_checkpoint_write_leave_no_torn_file(tmp_path, monkeypatch):
    """The first signal asks for a stop, the second, inside the write, stops at once: the write is
    abandoned and its temporary file removed, the earlier checkpoint is whole, and the run
    continues to the uninterrupted numbers."""
    spec = RunSpec(**{**SPEC.__dict__, "iterations": 20})
    straight = run_sweep([spec], tmp_path / "straight")
    fsync = os.fsync
    writes = []

    def signals_during_the_second_checkpoint(fd):  # writes: config.json, settings.json, checkpoints
        writes.append(fd)
        if len(writes) == 4:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)
        fsync(fd)

    monkeypatch.setattr("groupps.files.os.fsync", signals_during_the_second_checkpoint)
    out = tmp_path / "stopped"
    with pytest.raises(stopping.Interrupted), stopping.stop_on_signals():
        run_sweep([spec], out, SweepOptions(checkpoint_every=3))
    assert len(writes) == 4 and not list(out.rglob("*.tmp"))
    saved = checkpoint.load(out / "runs" / spec.name / "checkpoint.ckpt", kind="run")
    assert len(saved.value("rows")) == 4  # the first checkpoint, after iteration 3, whole
    monkeypatch.undo()
    assert run_sweep([spec], out, SweepOptions(checkpoint_every=3)) == straight


def test_a_scheduler_signalling_every_process_leaves_no_worker_behind(tmp_path):
    """Slurm and Kubernetes send SIGTERM to every process of a job: the workers save their runs and
    exit, the main process stops with 143, and no process of the group is left."""
    command = [sys.executable, "-m", "groupps", *SWEEP, "--iterations", "40", "--workers", "2"]
    command += ["--backend", "process", "--out", str(tmp_path / "sweep")]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("sweep/runs/*/checkpoint.ckpt")) and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(child.pid, signal.SIGTERM)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 143 and "Traceback" not in err.decode(), err.decode()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(child.pid, 0)  # still a process in the group
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a worker process outlived the sweep")
    again = subprocess.run(command, capture_output=True, timeout=120)
    assert again.returncode == 0, again.stderr.decode()


def test_workers_of_a_script_without_the_signal_handling_die_with_their_group(tmp_path):
    """A script that calls run_sweep itself keeps the default handlers: SIGTERM to its process group
    ends the main process and its workers alike, and leaves none running on."""
    script = (
        "from groupps.experiments.backends import ProcessBackend\n"
        "from groupps.experiments.runner import RunSpec, SweepOptions, run_sweep\n"
        "specs = [RunSpec(task='synergy-30', grouping='true', seed=s, iterations=400, rollouts=10, keep=5)"
        " for s in range(2)]\n"
        f"run_sweep(specs, {str(tmp_path / 'sweep')!r}, SweepOptions(backend=ProcessBackend(2)))\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("sweep/runs/*/checkpoint.ckpt")) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert child.poll() is None, "the script ended before it was signalled"
    os.killpg(child.pid, signal.SIGTERM)
    child.wait(timeout=30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(child.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.killpg(child.pid, signal.SIGKILL)
    pytest.fail("a worker process outlived its main process")
