"""The same sweep gives the same numbers on every backend."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from groupps.cli import main
from groupps.experiments.backends import LostWorkers, ProcessBackend, make_backend
from groupps.experiments.runner import RunSpec, SweepOptions, run_sweep

SPECS = [RunSpec(algorithm=a, grouping=g, seed=s, iterations=4, rollouts=10, keep=5)
         for a, g in (("groups", "four"), ("cmaes", "none")) for s in (0, 1)]  # fmt: skip


def csv_of(out):
    return (out / "results.csv").read_text()


@pytest.fixture
def ray_backend():
    """The Ray backend on a local 2-CPU cluster, shut down after the test."""
    ray = pytest.importorskip("ray")
    try:
        yield make_backend("ray", workers=2)
    finally:
        ray.shutdown()


def test_process_backend_equals_serial(tmp_path):
    run_sweep(SPECS, tmp_path / "serial")
    run_sweep(SPECS, tmp_path / "process", SweepOptions(backend=make_backend("process", workers=2)))
    assert csv_of(tmp_path / "process") == csv_of(tmp_path / "serial")


@pytest.mark.ray
@pytest.mark.slow
def test_ray_on_a_local_two_cpu_cluster_equals_serial(tmp_path, ray_backend):
    run_sweep(SPECS, tmp_path / "ray", SweepOptions(backend=ray_backend))
    run_sweep(SPECS, tmp_path / "serial")
    assert csv_of(tmp_path / "ray") == csv_of(tmp_path / "serial")


def test_unknown_backend():
    with pytest.raises(ValueError, match="unknown backend 'slurm'; known: serial, process, ray"):
        make_backend("slurm")


class Item:
    """A call of the lost-worker tests: its name, and how it behaves (see :func:`kill_or_square`)."""

    def __init__(self, name, value, mode="fine", marker=None):
        self.name, self.value, self.mode, self.marker = name, value, mode, marker


def kill_or_square(item):
    """``value ** 2``; a ``killer`` kills its own process every time, a ``flaky`` one only when its
    marker file does not exist yet (it creates it first)."""
    if item.mode == "killer" or (item.mode == "flaky" and not item.marker.exists()):
        if item.mode == "flaky":
            item.marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return item.value**2


def test_process_backend_survives_a_lost_worker_and_names_a_run_that_keeps_killing_it(tmp_path):
    lines = []
    backend = ProcessBackend(2, retries=2, notify=lines.append)
    items = [Item(f"run{i}", i) for i in range(6)] + [Item("flaky", 7, "flaky", tmp_path / "flaky")]
    assert sorted(backend.map_unordered(kill_or_square, items)) == sorted([i**2 for i in range(6)] + [49])
    items.append(Item("killer", 9, "killer"))
    results = []
    with pytest.raises(
        LostWorkers, match=r"1 run.* lost their worker process on all 3 attempts.*: killer"
    ) as lost:
        for result in backend.map_unordered(kill_or_square, items):
            results.append(result)
    assert lost.value.names == ["killer"]
    assert sorted(results) == sorted([i**2 for i in range(6)] + [49])  # every other call finished
    assert any("running it again (retry 2 of 2)" in line and "killer" in line for line in lines)


def test_a_sweep_whose_worker_is_killed_finishes_with_the_uninterrupted_results(tmp_path):
    args = [
        "run",
        "--iterations",
        "40",
        "--rollouts",
        "10",
        "--keep",
        "5",
        "--seeds",
        "4",
        "--checkpoint-every",
        "5",
    ]
    reference, killed = tmp_path / "reference", tmp_path / "killed"
    assert main([*args, "--workers", "1", "--out", str(reference)]) == 0
    process = subprocess.Popen(
        [sys.executable, "-m", "groupps.cli", *args, "--workers", "2", "--out", str(killed)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list((killed / "runs").glob("*/checkpoint.ckpt")):
        assert process.poll() is None, "the sweep ended before a worker could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.002)
    children = Path(f"/proc/{process.pid}/task/{process.pid}/children").read_text().split()
    os.kill(int(children[0]), signal.SIGKILL)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    assert "a worker process died" in err and "Traceback" not in err
    assert (killed / "results.csv").read_text() == (reference / "results.csv").read_text()


@pytest.mark.ray
@pytest.mark.slow
def test_ray_retries_a_task_whose_worker_died_and_names_one_that_keeps_killing_it(tmp_path, ray_backend):
    items = [Item("run0", 2), Item("flaky", 3, "flaky", tmp_path / "flaky"), Item("killer", 4, "killer")]
    results = []
    with pytest.raises(LostWorkers, match="killer") as lost:
        for result in ray_backend.map_unordered(kill_or_square, items):
            results.append(result)
    assert lost.value.names == ["killer"] and sorted(results) == [4, 9]
