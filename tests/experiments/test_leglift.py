"""The leg-lift experiments at a tiny size: their rows, summary, curves and the pictures of the best
run (needs the mujoco extra)."""

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

from groupps.cli import main
from groupps.experiments.store import read_csv

from .looking import plot_and_compare

pytestmark = [pytest.mark.mujoco, pytest.mark.slow]


@pytest.mark.parametrize("name", ["leglift", "leglift-small-feet"])
def test_a_three_iteration_leg_lift_reproduction_writes_its_files(tmp_path, name, capsys):
    out = tmp_path / name
    assert (
        main(["reproduce", name, "--seeds", "1", "--iterations", "3", "--workers", "2", "--out", str(out)])
        == 0
    )
    rows = read_csv(out / "results.csv")
    assert {"regret", "head_height_min", "left_foot_lift_max", "right_foot_lift_max"} <= set(rows[0])
    assert all(np.isfinite(float(r["regret"])) for r in rows)
    for file in ("summary.csv", f"{name}.png", f"{name}.pdf", "pose.png", "motion.gif"):
        assert (out / file).stat().st_size > 0, file
    plot_and_compare(out, tmp_path, capsys, [rows[0]["task"]])
