"""The task contract: what an episodic task offers to the experiment runner, with defaults for the
parts that only some tasks need."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from groupps.grouping import Grouping
from groupps.names import unknown_name
from groupps.state import StateReader, generator_state


class Rollouts(NamedTuple):
    """What a batch of H rollouts gives: ``returns`` (H,), positive; ``features`` (H, T, p), the
    features each rollout saw for a task with state features, else None (the task's time features);
    and ``episode_returns`` (H,), the task's own returns of any sign where ``returns`` are a positive
    transform of them (a gymnasium task's), else None (``returns`` are the task's own).

    It unpacks into [`tell`][groupps.algorithms.base.Optimizer.tell]'s arguments:
    ``opt.tell(controllers, *task.rollout(controllers))``.
    """

    returns: NDArray[np.float64]
    features: NDArray[np.float64] | None = None
    episode_returns: NDArray[np.float64] | None = None


class Task(ABC):
    """An episodic task driven by linear controllers ``a_t = K phi_t``; every task inherits this.

    Attributes
    ----------
    name
        registry name
    features
        (T, p) time features the controllers act on
    action_dim : D
    joint_names
        D labels of the action dimensions
    groupings
        named partitions of the action dimensions
    default_grouping
        the name of the grouping to use when none is asked for: the one matching the
        task's structure where it has one, else ``"one"``
    metric
        the name of the headline metric reported by `evaluate` (lower is better)
    extra_metrics
        further keys of `evaluate` that runs record (none by default)
    rng
        the generator of a task whose returns or resets are random (None: deterministic); a run
        seeds it through `seed`
    exploration_scale
        the variance of a controller entry's exploration at the start, relative to
        the paper's bimanual task (where every method's default was chosen): runs
        ([`RunSpec`][groupps.experiments.runner.RunSpec]) multiply every method's starting variance by
        it; 1 unless the task says otherwise (finite and > 0)
    """

    name: str
    features: NDArray[np.float64]
    action_dim: int
    joint_names: tuple[str, ...]
    groupings: dict[str, Grouping]
    default_grouping: str = "one"
    metric: str
    extra_metrics: tuple[str, ...] = ()
    rng: np.random.Generator | None = None
    exploration_scale: float = 1.0

    @abstractmethod
    def returns(self, controllers: NDArray[np.float64]) -> NDArray[np.float64]:
        """Positive returns of controllers (H, D, p), shape (H,)."""

    def rollout(self, controllers: NDArray[np.float64]) -> Rollouts:
        """The returns of controllers (H, D, p), and the features they saw if the task has state
        features (by default it has not: `returns` and no features)."""
        return Rollouts(self.returns(controllers))

    @abstractmethod
    def evaluate(self, controller: NDArray[np.float64]) -> dict[str, float]:
        """Metrics of one noise-free controller (D, p), including ``metric`` and ``"return"``."""

    def seed(self, seed: np.random.SeedSequence) -> None:
        """Draw the task's randomness from ``seed`` (nothing for a deterministic task)."""
        if self.rng is not None:
            self.rng = np.random.default_rng(seed)

    def state(self) -> dict[str, Any]:
        """What changes in the task as it runs, for checkpoints (`groupps.state`): here its
        generator's state, if it has one."""
        return {} if self.rng is None else {"rng": generator_state(self.rng)}

    def restore_state(self, state: StateReader) -> None:
        """Set what `state` saved, validated."""
        if self.rng is not None:
            self.rng = state.generator("rng")

    def policy_arrays(self) -> dict[str, NDArray[np.float64]]:
        """What a saved policy (``policy.npz``) needs besides the optimiser's arrays (nothing here; a
        gymnasium task's observation statistics)."""
        return {}

    def close(self) -> None:  # noqa: B027  (optional: most tasks hold nothing)
        """Release what the task holds (an environment); nothing here."""


def grouping_of(task: Task, name: str) -> Grouping:
    """The task's grouping called ``name``, or one written out: groups separated by ``;``, their
    members by ``,``, each an action index or a joint name (``"0,1,2;3,4,5"``,
    ``"bthigh,bshin,bfoot;fthigh,fshin,ffoot"``); it must partition the task's D action dimensions.
    ``ValueError`` naming the problem, or listing the named groupings."""
    if name in task.groupings:
        return task.groupings[name]
    if ";" not in name and "," not in name:
        raise unknown_name("grouping", name, task.groupings, f" for task {task.name!r}")
    index = {joint: d for d, joint in enumerate(task.joint_names)}
    groups = []
    for group in name.split(";"):
        members = []
        for member in (m.strip() for m in group.split(",")):
            if member.isdigit():
                members.append(int(member))
            elif member in index:
                members.append(index[member])
            else:
                raise unknown_name(
                    "joint", member, task.joint_names, f" in grouping {name!r} of task {task.name!r}"
                )
        groups.append(members)
    try:
        grouping = Grouping.from_lists(groups, name)
        grouping.check_action_dim(task.action_dim)
    except ValueError as error:
        raise ValueError(f"grouping {name!r} for task {task.name!r}: {error}") from None
    return grouping
