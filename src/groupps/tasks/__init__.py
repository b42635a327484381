"""Tasks and their registry."""

import inspect
import re
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

from groupps.names import unknown_name
from groupps.tasks.base import Rollouts, Task, grouping_of
from groupps.tasks.bimanual import BimanualReaching
from groupps.tasks.synergy import SynergyTask
from groupps.tasks.valley import ValleyTask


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
    **{
        f"valley-{9 * size // 2}": partial(
            ValleyTask, group_size=size, n_extra=size // 2, name=f"valley-{9 * size // 2}"
        )
        for size in (8, 16, 32)
    },
}
"""Registry names -> task factories; ``bimanual-<n>`` for any n >= 2 is accepted too, and
``gym:<env id>`` / ``gym-state:<env id>`` for a gymnasium environment with time or state features. ``synergy``
has 4 groups of 3 relevant dimensions and 4 idle ones (D = 16); ``synergy-<D>`` has 4 groups of D/5
and D/5 idle ones. ``valley-<D>`` (36, 72, 144) has 4 groups of 2D/9 dimensions and one of D/9, 2
synergies and a valley 30 times steeper across than along. ``humanoid-small-feet`` is the leg lift
as its first versions had it (22 x 10 cm soles, 8 time features, 1 rad per unit, a 1 s hold), on
which no method lifts the leg and stays up."""


TASK_FORMS: dict[str, str] = {
    "bimanual-<n>": "the bimanual task with n links per arm (n >= 2), 2n action dimensions",
    "gym:<env id>": "a gymnasium environment with a Box action space, on Gaussian time features",
    "gym-state:<env id>": "a gymnasium environment with a Box action space and observation space, "
    "on features of the state (the running-normalised or scaled observation, and a bias)",
}
"""Task names that follow a pattern instead of being listed one by one."""
BIMANUAL_FORM = re.compile(r"bimanual-(\d+)")
GYM_FORM = re.compile(r"gym(-state)?:(.+)")
"""The patterns of `TASK_FORMS`' names, which `make_task` reads and `register_task` keeps free."""


def register_task(name: str, factory: Callable[..., Task]) -> None:
    """Make ``factory`` (a `Task` subclass, or a function that returns a task, taking the
    task's options as keywords) known as ``name``: to `make_task`, and so to
    [`RunSpec`][groupps.experiments.runner.RunSpec] and the sweeps, in this process and in the worker
    processes it starts (the serial and process backends; Ray's workers import afresh). ``ValueError``
    for a name already taken, one of the `TASK_FORMS`, or one that is not a plain name."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise ValueError(f"a task name is letters, digits, '_', '.' and '-', got {name!r}")
    if name in TASKS or BIMANUAL_FORM.fullmatch(name) or GYM_FORM.fullmatch(name):
        raise ValueError(f"the task name {name!r} is taken")
    if not callable(factory):
        raise ValueError(f"a task factory must be callable, got {type(factory).__name__}")
    TASKS[name] = factory


RESERVED_OPTIONS = ("name", "seed", "features")
"""Constructor arguments that a task's name or its run sets, not its options."""


def make_task(name: str, options: Mapping[str, Any] | None = None) -> Task:
    """A new task by registry name, with ``options`` (keyword arguments of its constructor, for
    example ``{"horizon": 1000}`` for a gymnasium task); ``ValueError`` listing the known names for
    an unknown task, and naming the option (with the close matches) for an unknown or bad option."""
    factory: Callable[..., Task]
    if name in TASKS:
        factory = TASKS[name]
    elif match := BIMANUAL_FORM.fullmatch(name):
        factory = partial(BimanualReaching, int(match.group(1)))
    elif match := GYM_FORM.fullmatch(name):
        from groupps.tasks.gym import GymTask

        factory = partial(GymTask, match.group(2), features="state" if match.group(1) else "time")
    else:
        raise unknown_name("task", name, [*TASKS, *TASK_FORMS])
    options = dict(options or {})
    known = _option_names(factory)
    for option in options:
        if option in RESERVED_OPTIONS or (known is not None and option not in known):
            raise unknown_name("option", option, known or (), f" of task {name!r}")
    try:
        return factory(**options)
    except TypeError as error:  # a constructor that takes **kwargs found a name it does not know
        raise ValueError(f"task {name!r}: {error}") from None


def _option_names(factory: Callable[..., Task]) -> list[str] | None:
    """The options a task factory takes, or None when it passes any keyword on (``**kwargs``)."""
    parameters = inspect.signature(factory).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    names = [p.name for p in parameters if p.kind is not inspect.Parameter.VAR_POSITIONAL]
    # a partial's bound positional arguments are gone from its signature; its keywords stay
    bound = set(factory.keywords) if isinstance(factory, partial) else set()
    return [n for n in names if n not in RESERVED_OPTIONS and n not in bound]


__all__ = [
    "TASKS",
    "TASK_FORMS",
    "BimanualReaching",
    "Rollouts",
    "SynergyTask",
    "Task",
    "ValleyTask",
    "grouping_of",
    "make_task",
    "register_task",
]
