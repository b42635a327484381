"""The same sweep gives the same numbers on every backend."""

import pytest

from groupps.experiments.backends import make_backend
from groupps.experiments.runner import RunSpec, run_sweep

SPECS = [RunSpec(algorithm=a, grouping=g, seed=s, iterations=4, rollouts=10, keep=5)
         for a, g in (("groups", "four"), ("cmaes", "none")) for s in (0, 1)]  # fmt: skip


def csv_of(out):
    return (out / "results.csv").read_text()


def test_process_backend_equals_serial(tmp_path):
    run_sweep(SPECS, tmp_path / "serial")
    run_sweep(SPECS, tmp_path / "process", backend=make_backend("process", workers=2))
    assert csv_of(tmp_path / "process") == csv_of(tmp_path / "serial")


def test_ray_on_a_local_two_cpu_cluster_equals_serial(tmp_path):
    ray = pytest.importorskip("ray")
    try:
        backend = make_backend("ray", workers=2)
        run_sweep(SPECS, tmp_path / "ray", backend=backend)
    finally:
        ray.shutdown()
    run_sweep(SPECS, tmp_path / "serial")
    assert csv_of(tmp_path / "ray") == csv_of(tmp_path / "serial")


def test_unknown_backend():
    with pytest.raises(ValueError, match="unknown backend 'slurm'; known: serial, process, ray"):
        make_backend("slurm")
