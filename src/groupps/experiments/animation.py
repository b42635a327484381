"""The bimanual arms executing a policy, as the paper's Fig. 3 draws them: a strip of poses and an
animated GIF (matplotlib's animation with Pillow)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from groupps.experiments.figures import save_figure
from groupps.tasks.bimanual import BimanualReaching

ARM_COLOURS = ("tab:blue", "tab:orange")


def poses(task: BimanualReaching, controller: NDArray[np.float64]) -> NDArray[np.float64]:
    """Joint positions of both arms at every step under the noise-free controller (D, p),
    shape (T, 2 arms, 7 points, 2)."""
    actions = task.actions(np.asarray(controller, dtype=np.float64)[None])[0]
    return task.joint_positions(actions)


def _draw(
    ax: Axes, task: BimanualReaching, points: NDArray[np.float64], step: int
) -> tuple[list[Line2D], list[Line2D]]:
    """Draw one step's pose; returns the lines of the arms and of the current goals, per arm."""
    arms, stars = [], []
    for arm, colour in enumerate(ARM_COLOURS):
        goals = task.goals[:, arm]
        ax.plot(goals[:, 0], goals[:, 1], ".", color=colour, alpha=0.25, markersize=4)
        stars += ax.plot(*task.goals[step, arm], "*", color=colour, markersize=12, markeredgecolor="k")
        arms += ax.plot(points[arm, :, 0], points[arm, :, 1], "-o", color=colour, markersize=3, linewidth=2)
    ax.plot(0, 0, "ks", markersize=6)
    ax.set_xlim(-6.5, 6.5)
    ax.set_ylim(-6.5, 6.5)
    ax.set_aspect("equal")
    ax.set_title(f"t = {step + 1}", fontsize="small")
    ax.tick_params(labelsize="x-small")
    return arms, stars


def pose_strip(task: BimanualReaching, controller: NDArray[np.float64], n_panels: int = 5) -> Figure:
    """Poses at ``n_panels`` evenly spaced steps, with every step's goals (stars: the current goal)."""
    points = poses(task, controller)
    steps = np.linspace(0, points.shape[0] - 1, n_panels).round().astype(int)
    fig = Figure(figsize=(2.6 * n_panels, 2.9), layout="constrained")
    for i, step in enumerate(steps):
        _draw(fig.add_subplot(1, n_panels, i + 1), task, points[step], int(step))
    fig.suptitle("mean policy: left arm blue, right arm orange; stars are the goals")
    return fig


def save_gif(task: BimanualReaching, controller: NDArray[np.float64], path: Path, fps: int = 5) -> Path:
    """An animated GIF of every step, written atomically to ``path``."""
    points = poses(task, controller)
    fig = Figure(figsize=(4, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    arms, stars = _draw(ax, task, points[0], 0)

    def update(step: int) -> None:
        for arm in range(2):
            arms[arm].set_data(points[step, arm, :, 0], points[step, arm, :, 1])
            stars[arm].set_data([task.goals[step, arm, 0]], [task.goals[step, arm, 1]])
        ax.set_title(f"t = {step + 1}", fontsize="small")

    animation = FuncAnimation(fig, update, frames=points.shape[0])
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".gif")
    os.close(fd)
    try:
        animation.save(tmp, writer=PillowWriter(fps=fps))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def animate_run(task: BimanualReaching, controller: NDArray[np.float64], folder: Path) -> list[Path]:
    """Write ``folder/poses.png``, ``poses.pdf`` and ``motion.gif``; returns the paths."""
    paths = save_figure(pose_strip(task, controller), Path(folder) / "poses")
    paths.append(save_gif(task, controller, Path(folder) / "motion.gif"))
    return paths
