"""The leg-lift experiments at a tiny size: their rows, summary, curves and the pictures of the best
run (needs the mujoco extra)."""

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

from groupps.cli import main
from groupps.experiments.reproduce import EXPERIMENTS, specs
from groupps.experiments.runner import check_sweep
from groupps.experiments.store import read_csv

from .looking import plot_and_compare

pytestmark = [pytest.mark.mujoco, pytest.mark.slow]
LEG_LIFTS = ("leglift-small-feet", "leglift")


def test_the_first_versions_leg_lift_is_the_same_protocol_on_the_small_feet():
    """Its runs are the leg lift's on the other task (which the reproduction below runs through)."""
    small, usual = (specs(EXPERIMENTS[n], seeds=1, iterations=2, profile="default") for n in LEG_LIFTS)
    assert {s.task for s in small} == {"humanoid-small-feet"}
    assert [replace(s, task="humanoid") for s in small] == usual
    check_sweep(small)


def test_a_two_iteration_leg_lift_reproduction_writes_its_files(tmp_path, capsys):
    """Two iterations: the second tells reused samples (the protocol's 10 new and 10 reused)."""
    name = "leglift"
    out = tmp_path / name
    assert (
        main(["reproduce", name, "--seeds", "1", "--iterations", "2", "--workers", "2", "--out", str(out)])
        == 0
    )
    rows = read_csv(out / "results.csv")
    assert {"regret", "head_height_min", "left_foot_lift_max", "right_foot_lift_max"} <= set(rows[0])
    assert all(np.isfinite(float(r["regret"])) for r in rows)
    for file in ("summary.csv", f"{name}.png", f"{name}.pdf", "pose.png", "motion.gif"):
        assert (out / file).stat().st_size > 0, file
    plot_and_compare(out, tmp_path, capsys, [rows[0]["task"]])
