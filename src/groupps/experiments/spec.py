"""What determines one run: its spec, the folder name it gets and the columns of its rows."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from groupps.algorithms import (
    Optimizer,
    make_optimizer,
    reuses_samples,
    settings_of,
    takes_cma_options,
    uses_groups,
)
from groupps.checks import check_integer
from groupps.grouping import Grouping
from groupps.names import unknown_name
from groupps.tasks import Task, grouping_of, make_task
from groupps.weighting import KEEP, POPULATION_SIZE

NO_GROUPING = "none"
"""The grouping name of runs of algorithms that take no groups."""

BASE_COLUMNS = ("task", "algorithm", "grouping", "profile", "seed", "iteration", "rollouts")


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run: the same spec gives the same numbers."""

    task: str = "bimanual"
    algorithm: str = "groups"
    grouping: str = "four"
    seed: int = 0
    iterations: int = 100
    rollouts: int = POPULATION_SIZE
    keep: int = KEEP
    profile: str = "default"
    reuse: int = 0
    """Samples drawn at random from the previous iteration's set and told again with the new ones
    (the paper's leg-lift protocol: 10 new, 10 reused, the best 10 of the 20 used)."""
    cma_options: str = ""
    """pycma options for the CMA-ES family, as a JSON object (``""``: none), for example
    ``'{"CMA_elitist": true}'``; a string, so that the spec stays hashable and round-trips through
    ``config.json``."""
    task_options: str = ""
    """Options of the task (keyword arguments of its constructor, see
    [`make_task`][groupps.tasks.make_task]) as a JSON object, for example ``'{"horizon": 1000}'``."""
    settings: str = ""
    """Settings of the algorithm that replace its profile's (the fields of its ``Config``, as
    ``groupps list algorithms`` shows them) as a JSON object, for example ``'{"latent_dim": 1}'``; a
    starting variance given here is taken as it is (the task's exploration scale does not apply).
    ``rollouts``, ``keep`` and ``cma_options`` are their own fields."""

    def parsed_cma_options(self) -> dict[str, Any]:
        """``cma_options`` as a dict; ``ValueError`` unless it is a JSON object."""
        return _json_object(self.cma_options, "cma_options")

    def parsed_task_options(self) -> dict[str, Any]:
        """``task_options`` as a dict; ``ValueError`` unless it is a JSON object."""
        return _json_object(self.task_options, "task_options")

    def parsed_settings(self) -> dict[str, Any]:
        """``settings`` as a dict; ``ValueError`` unless it is a JSON object of the algorithm's
        settings, naming an unknown one with the close ones (their values are checked by
        `build`)."""
        settings = _json_object(self.settings, "settings")
        own = {"population_size": "rollouts", "keep": "keep", "options": "cma_options"}
        known = [s for s in settings_of(self.algorithm) if s not in own]
        for name in settings:
            if name in own:
                raise ValueError(f"{name!r} is not given as a setting but as the run's {own[name]}")
            if name not in known:
                raise unknown_name("setting", name, known, f" of {self.algorithm}")
        return settings

    @property
    def name(self) -> str:
        """The run's folder name (see `run_name`)."""
        return run_name(self.algorithm, self.grouping, self.seed)

    def check(self) -> None:
        """``ValueError`` naming the first bad setting that can be told without building the task:
        the numbers, the reuse, the pycma options and whether the algorithm takes a grouping (the
        task's options and the grouping's name are checked by `build`, which needs the task)."""
        for field_name in ("iterations", "rollouts", "keep"):
            check_integer(field_name, getattr(self, field_name))
        check_integer("seed", self.seed, minimum=0)
        if self.keep > self.rollouts and "keep" in settings_of(self.algorithm):
            raise ValueError(f"keep ({self.keep}) must not exceed rollouts ({self.rollouts})")
        if int(self.reuse) != self.reuse or not 0 <= self.reuse <= self.rollouts:
            raise ValueError(f"reuse must be an integer in 0..rollouts={self.rollouts}, got {self.reuse}")
        if self.reuse and not reuses_samples(self.algorithm):
            raise ValueError(f"{self.algorithm} cannot be told reused samples (reuse must be 0)")
        self.parsed_settings()
        if self.parsed_cma_options() and not takes_cma_options(self.algorithm):
            raise ValueError(f"pycma options apply to the CMA-ES family only, not to {self.algorithm}")
        if uses_groups(self.algorithm) and self.grouping == NO_GROUPING:
            groupings = ", ".join(make_task(self.task, self.parsed_task_options()).groupings)
            raise ValueError(f"{self.algorithm} needs a grouping; {self.task} has: {groupings}")
        if not uses_groups(self.algorithm) and self.grouping != NO_GROUPING:
            raise ValueError(
                f"{self.algorithm} does not use groups: its grouping must be {NO_GROUPING!r}, "
                f"got {self.grouping!r}"
            )

    def build(self, overrides: Mapping[str, Any] | None = None) -> tuple[Task, Optimizer]:
        """The task and a fresh optimiser, after `check`; ``ValueError`` for any bad setting.
        ``overrides`` are keyword arguments of the optimiser that replace its profile's (for
        studies of options that no profile names)."""
        self.check()
        cma_options = self.parsed_cma_options()
        task = make_task(self.task, self.parsed_task_options())
        task.seed(np.random.SeedSequence([self.seed, 1]))  # a stream apart from the optimiser's
        grouping = (
            grouping_of(task, self.grouping)
            if uses_groups(self.algorithm)
            else Grouping((tuple(range(task.action_dim)),), NO_GROUPING)
        )
        optimizer = make_optimizer(
            self.algorithm,
            task.features,
            grouping,
            profile=self.profile,
            seed=np.random.SeedSequence(self.seed),
            exploration_scale=task.exploration_scale,
            population_size=self.rollouts,
            **({"keep": self.keep} if "keep" in settings_of(self.algorithm) else {}),  # CMA-ES ranks all
            **({"options": cma_options} if cma_options else {}),
            **{**self.parsed_settings(), **(overrides or {})},
        )
        return task, optimizer


def run_name(algorithm: str, grouping: str, seed: int) -> str:
    """The folder name of a run, ``<algorithm>-<grouping>-seed<seed>`` (a written-out grouping's
    separators replaced: ``0,1;2`` -> ``0-1_2``)."""
    grouping = grouping.replace(" ", "").replace(",", "-").replace(";", "_")
    return f"{algorithm}-{grouping}-seed{seed}"


def _json_object(text: str, field_name: str) -> dict[str, Any]:
    """``text`` read as a JSON object (``""``: an empty one); ``ValueError`` naming the field."""
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{field_name} is not JSON: {error}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{field_name} must be a JSON object, got {text!r}")
    return value


def columns(task: Task) -> tuple[str, ...]:
    """The result columns of a task's runs: its metric and any ``extra_metrics`` it reports."""
    extra = task.extra_metrics
    return (*BASE_COLUMNS, task.metric, *extra, "policy_return", "mean_return", "exploration_rms")
