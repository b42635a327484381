"""Pictures of the leg-lift experiment: the final mean policy rendered offscreen (MuJoCo, EGL)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from groupps.experiments import store
from groupps.experiments.run_folder import load_run
from groupps.experiments.spec import run_name
from groupps.tasks import make_task


def illustrate(out: Path, rows: Sequence[Mapping[str, Any]]) -> list[Path]:
    """Render the final mean policy of the GrouPS five-group run with the lowest final regret:
    ``pose.png`` (the end of the hold, like the paper's Fig. 7) and ``motion.gif``."""
    from PIL import Image

    from groupps.tasks.humanoid import HumanoidLegLift  # MuJoCo is an optional extra

    last = max(int(r["iteration"]) for r in rows)
    finals = [r for r in rows if r["grouping"] == "five" and int(r["iteration"]) == last]
    best = min(finals, key=lambda r: float(r["regret"]))
    _, policy = load_run(Path(out) / "runs" / run_name("groups", "five", int(best["seed"])))
    task = make_task(best["task"])
    if not isinstance(task, HumanoidLegLift):
        raise ValueError(f"the leg-lift pictures need a humanoid task, not {best['task']!r}")
    frames = [Image.fromarray(f) for f in task.frames(policy["M"])]
    pose, gif = io.BytesIO(), io.BytesIO()
    frames[-1].save(pose, format="PNG")
    frames[0].save(gif, format="GIF", save_all=True, append_images=frames[1:], duration=100, loop=0)
    paths = [Path(out) / "pose.png", Path(out) / "motion.gif"]
    for path, buffer in zip(paths, (pose, gif), strict=True):
        store.write_bytes(path, buffer.getvalue())
    return paths
