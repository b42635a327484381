"""Tasks and their registry."""

import re
from collections.abc import Callable
from functools import partial
from typing import Any

from groupps.names import unknown_name
from groupps.tasks.base import Task, grouping_of
from groupps.tasks.bimanual import BimanualReaching
from groupps.tasks.synergy import SynergyTask


def _humanoid(small_feet: bool = False, **kwargs: Any) -> Task:
    from groupps.tasks.humanoid import FIRST_VERSION, HumanoidLegLift  # MuJoCo is an optional extra

    settings: dict[str, Any] = {**(FIRST_VERSION if small_feet else {}), **kwargs}
    return HumanoidLegLift(**settings)


TASKS: dict[str, Callable[[], Task]] = {
    "bimanual": BimanualReaching,
    "humanoid": _humanoid,
    "humanoid-small-feet": partial(_humanoid, small_feet=True, name="humanoid-small-feet"),
    **{f"bimanual-{n}": partial(BimanualReaching, n) for n in (12, 25, 50)},
    "synergy": SynergyTask,
    **{
        f"synergy-{5 * size}": partial(SynergyTask, group_size=size, n_idle=size, name=f"synergy-{5 * size}")
        for size in (6, 12, 24)
    },
}
"""Registry names -> task factories; ``bimanual-<n>`` for any n >= 2 is accepted too, and
``gym:<env id>`` / ``gym-state:<env id>`` for a gymnasium environment with time or state features. ``synergy``
has 4 groups of 3 relevant dimensions and 4 idle ones (D = 16); ``synergy-<D>`` has 4 groups of D/5
and D/5 idle ones. ``humanoid-small-feet`` is the leg lift as its first versions had it (22 x 10 cm
soles, 8 time features, 1 rad per unit, a 1 s hold), on which no method lifts the leg and stays up."""


TASK_FORMS: dict[str, str] = {
    "bimanual-<n>": "the bimanual task with n links per arm (n >= 2), 2n action dimensions",
    "gym:<env id>": "a gymnasium environment with a Box action space, on Gaussian time features",
    "gym-state:<env id>": "a gymnasium environment with a Box action space and observation space, "
    "on features of the state (the scaled observation and a bias)",
}
"""Task names that follow a pattern instead of being listed one by one."""


def make_task(name: str) -> Task:
    """A new task by registry name; ``ValueError`` listing the known names otherwise."""
    if name in TASKS:
        return TASKS[name]()
    match = re.fullmatch(r"bimanual-(\d+)", name)
    if match:
        return BimanualReaching(int(match.group(1)))
    match = re.fullmatch(r"gym(-state)?:(.+)", name)
    if match:
        from groupps.tasks.gym import GymTask

        return GymTask(match.group(2), features="state" if match.group(1) else "time")
    raise unknown_name("task", name, [*TASKS, *TASK_FORMS])


__all__ = ["TASKS", "TASK_FORMS", "BimanualReaching", "SynergyTask", "Task", "grouping_of", "make_task"]
