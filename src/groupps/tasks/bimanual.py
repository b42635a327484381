"""The planar bimanual reaching task of the paper's Fig. 3, vectorised over rollouts, and its
family with n links per arm.

Two planar arms of six unit links share the base (0, 0) (with n links, each of length 6 / n, so
the reach, the goals and the reward stay the same). The action is the 12 joint angles
[1l..6l, 1r..6r], each relative to the previous link; the left arm's first link points along -x at
zero angle, the right arm's along +x. Over T = 25 steps both tips follow goals on the circle of
radius 4, from (-4, 0) and (4, 0) to (0, 4). Return (paper Eq. 28):
``R = sum_t exp(-|eff_l - goal_l|) exp(-|eff_r - goal_r|)``; metric: the summed distance
``sum_t |eff_l - goal_l| + |eff_r - goal_r|`` of the noise-free mean policy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from groupps.arrays import as_controllers
from groupps.checks import check_integer
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping
from groupps.tasks.base import Task

Array = NDArray[np.float64]

N_LINKS = 6
"""Links per arm in the paper's task."""
N_STEPS = 25
REACH = 6.0
GOAL_RADIUS = 4.0


def _tip_leverage(n_links: int) -> float:
    """The sum over the joints of a straight arm of n links of length 6 / n of their squared
    distances to the tip: ``sum_i (6 i / n)^2 = 6 (n + 1) (2 n + 1) / n``."""
    return 6.0 * (n_links + 1) * (2 * n_links + 1) / n_links


def _named(groups: list[list[str]], joints: list[str], name: str) -> Grouping:
    index = {j: i for i, j in enumerate(joints)}
    return Grouping.from_lists([[index[j] for j in g] for g in groups], name)


def _bimanual_groupings(n_links: int) -> dict[str, Grouping]:
    """one, arms and four (per arm a proximal segment of round(2n/3) joints and a distal one: the
    paper's 1-4 and 5-6 for n = 6), and for n = 6 the paper's Swap1 to Swap5."""
    left = [f"{i}l" for i in range(1, n_links + 1)]
    right = [f"{i}r" for i in range(1, n_links + 1)]
    split = round(2 * n_links / 3)
    spec = {
        "one": [left + right],
        "arms": [left, right],
        "four": [left[:split], left[split:], right[:split], right[split:]],
    }
    if n_links == N_LINKS:
        spec |= {
            "swap1": [left[:2], left[2:], right[:2], right[2:]],
            "swap2": [left[0:2], left[2:4], left[4:6], right[0:2], right[2:4], right[4:6]],
            "swap3": [left[:3], left[3:], right[:3], right[3:]],
            "swap4": [["1l", "2l", "2r", "4l"], ["5l", "5r"], ["1r", "3l", "3r", "4r"], ["6l", "6r"]],
            "swap5": [["1l", "6r", "2r", "4l"], ["3r", "6l"], ["1r", "3l", "5l", "4r"], ["5r", "2l"]],
        }
    return {name: _named(groups, left + right, name) for name, groups in spec.items()}


class BimanualReaching(Task):
    """The bimanual reaching task: 2 n joints (the paper: n = 6), 11 normalised Gaussian time
    features, T = 25.

    Parameters
    ----------
    n_links
        links per arm, each of length 6 / n_links; the task's registry name is ``bimanual``
        for 6 and ``bimanual-<n>`` otherwise

    Attributes
    ----------
    exploration_scale
        the joints' variance at the start, relative to the paper's task, at which
        independent noise on every joint moves the straight arms' tips as much as on the paper's
        task: a tip's variance is then the joints' variance times the sum over the joints of their
        squared distances to the tip, ``S(n) = 6 (n + 1) (2 n + 1) / n`` for n links of length 6 / n,
        so the scale is ``S(6) / S(n)`` (1 for the paper's task, 0.147 for n = 50)
    """

    metric = "summed_distance"
    default_grouping = "four"  # the paper's

    def __init__(self, n_links: int = N_LINKS) -> None:
        check_integer("n_links", n_links, minimum=2)
        self.n_links = int(n_links)
        self.name = "bimanual" if self.n_links == N_LINKS else f"bimanual-{self.n_links}"
        self.link_length = REACH / self.n_links
        self.exploration_scale = _tip_leverage(N_LINKS) / _tip_leverage(self.n_links)
        self.joint_names: tuple[str, ...] = tuple(
            [f"{i}l" for i in range(1, self.n_links + 1)] + [f"{i}r" for i in range(1, self.n_links + 1)]
        )
        self.action_dim = len(self.joint_names)
        self.features: Array = gaussian_time_features(N_STEPS, np.arange(-3.0, 28.0, 3.0), 3.0)
        self.groupings = _bimanual_groupings(self.n_links)
        progress = np.arange(N_STEPS) / (N_STEPS - 1) * (np.pi / 2)
        left = np.pi - progress
        right = progress
        self.goals: Array = GOAL_RADIUS * np.stack(
            [np.stack([np.cos(left), np.sin(left)], -1), np.stack([np.cos(right), np.sin(right)], -1)],
            axis=1,
        )
        """Goal positions, shape (T, 2 arms, 2 coordinates)."""

    def joint_positions(self, actions: Array) -> Array:
        """Positions of the base, every joint and the tip of both arms.

        Parameters
        ----------
        actions
            (..., 2 n) joint angles

        Returns
        -------
        ndarray
            (..., 2 arms, n + 1 points, 2 coordinates): base first, tip last; left arm first
        """
        q = np.asarray(actions, dtype=np.float64)
        if q.shape[-1] != self.action_dim:
            raise ValueError(f"actions must have {self.action_dim} entries, got shape {q.shape}")
        arms = q.reshape(*q.shape[:-1], 2, self.n_links)
        absolute = np.cumsum(arms, axis=-1) + np.array([np.pi, 0.0])[:, None]
        links = self.link_length * np.stack([np.cos(absolute), np.sin(absolute)], axis=-1)  # (..., 2, n, 2)
        base = np.zeros((*links.shape[:-2], 1, 2))
        return np.concatenate([base, np.cumsum(links, axis=-2)], axis=-2)

    def end_effectors(self, actions: Array) -> Array:
        """Tip positions of both arms, shape (..., 2 arms, 2 coordinates), from actions (..., 2 n)."""
        return self.joint_positions(actions)[..., -1, :]

    def actions(self, controllers: Array) -> Array:
        """Actions of controllers (H, D, p) at every step, shape (H, T, D)."""
        k = as_controllers(controllers, (self.action_dim, self.features.shape[1]))
        return np.einsum("hdp,tp->htd", k, self.features)

    def distances(self, controllers: Array) -> Array:
        """Distance of each tip to its goal, shape (H, T, 2 arms)."""
        tips = self.end_effectors(self.actions(controllers))
        return np.linalg.norm(tips - self.goals, axis=-1)

    def returns(self, controllers: Array) -> Array:
        """Returns (paper Eq. 28) of controllers (H, D, p), shape (H,), each in (0, 25]."""
        return np.exp(-self.distances(controllers).sum(-1)).sum(-1)

    def summed_distance(self, controllers: Array) -> Array:
        """Summed tip-to-goal distance of controllers (H, D, p), shape (H,)."""
        return self.distances(controllers).sum(axis=(1, 2))

    def evaluate(self, controller: Array) -> dict[str, float]:
        """Summed distance and return of one noise-free controller (D, p)."""
        k = np.asarray(controller, dtype=np.float64)[None]
        return {
            "summed_distance": float(self.summed_distance(k)[0]),
            "return": float(self.returns(k)[0]),
        }
