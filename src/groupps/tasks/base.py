"""The Task protocol: what an episodic task offers to the experiment runner."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from groupps.grouping import Grouping
from groupps.names import unknown_name


class Task(Protocol):
    """An episodic task driven by linear controllers ``a_t = K phi_t``.

    Attributes
    ----------
    name : registry name
    features : (T, p) time features the controllers act on
    action_dim : D
    joint_names : D labels of the action dimensions
    groupings : named partitions of the action dimensions
    default_grouping : the name of the grouping to use when none is asked for: the one matching the
        task's structure where it has one, else ``"one"``
    metric : the name of the headline metric reported by :meth:`evaluate` (lower is better)

    A task may list further keys of :meth:`evaluate` in ``extra_metrics`` to have them recorded.
    A task whose returns are random draws them from its attribute ``rng`` (a numpy Generator),
    which a run reseeds from its own seed.
    """

    name: str
    features: NDArray[np.float64]
    action_dim: int
    joint_names: tuple[str, ...]
    groupings: dict[str, Grouping]
    default_grouping: str
    metric: str

    def rollout(
        self, controllers: NDArray[np.float64]
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positive returns of controllers (H, D, p), shape (H,); a task with state features returns
        them with the features each rollout saw, (H, T, p)."""
        ...

    def evaluate(self, controller: NDArray[np.float64]) -> dict[str, float]:
        """Metrics of one noise-free controller (D, p), including ``metric`` and ``"return"``."""
        ...


def grouping_of(task: Task, name: str) -> Grouping:
    """The task's grouping called ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return task.groupings[name]
    except KeyError:
        raise unknown_name("grouping", name, task.groupings, f" for task {task.name!r}") from None
