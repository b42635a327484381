"""Running optimisers on tasks: one run, and sweeps of runs with their result files.

A sweep writes, under its output folder::

    runs/<algorithm>-<grouping>-seed<seed>/config.json    the run's settings
    runs/<algorithm>-<grouping>-seed<seed>/metrics.csv    one row per iteration
    runs/<algorithm>-<grouping>-seed<seed>/policy.npz     the final policy (M, W, tau, alpha, ...)
    results.csv                                           every finished run's rows

Each file is written atomically as soon as its run finishes, so a crash loses no finished run.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from groupps.algorithms import Optimizer, make_optimizer, uses_groups
from groupps.experiments import store
from groupps.grouping import Grouping
from groupps.tasks import Task, grouping_of, make_task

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
    rollouts: int = 30
    keep: int = 15
    profile: str = "default"

    @property
    def name(self) -> str:
        """The run's folder name."""
        return f"{self.algorithm}-{self.grouping}-seed{self.seed}"

    def build(self) -> tuple[Task, Optimizer]:
        """The task and a fresh optimiser; ``ValueError`` for any bad setting."""
        for field_name in ("iterations", "rollouts", "keep"):
            value = getattr(self, field_name)
            if int(value) != value or value < 1:
                raise ValueError(f"{field_name} must be an integer >= 1, got {value}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed}")
        if self.keep > self.rollouts:
            raise ValueError(f"keep ({self.keep}) must not exceed rollouts ({self.rollouts})")
        task = make_task(self.task)
        if uses_groups(self.algorithm):
            if self.grouping == NO_GROUPING:
                raise ValueError(
                    f"{self.algorithm} needs a grouping; {self.task} has: {', '.join(task.groupings)}"
                )
            grouping = grouping_of(task, self.grouping)
        elif self.grouping != NO_GROUPING:
            raise ValueError(
                f"{self.algorithm} does not use groups: its grouping must be {NO_GROUPING!r}, "
                f"got {self.grouping!r}"
            )
        else:
            grouping = Grouping((tuple(range(task.action_dim)),), NO_GROUPING)
        optimizer = make_optimizer(
            self.algorithm,
            task.features,
            grouping,
            profile=self.profile,
            seed=np.random.SeedSequence(self.seed),
            population_size=self.rollouts,
            keep=self.keep,
        )
        return task, optimizer


def columns(task: Task) -> tuple[str, ...]:
    """The result columns of a task's runs."""
    return (*BASE_COLUMNS, task.metric, "policy_return", "mean_return")


@dataclass(frozen=True)
class RunResult:
    """Rows of one run (iteration 0 is the initial policy) and its final policy's arrays."""

    spec: RunSpec
    rows: list[dict[str, Any]]
    policy: dict[str, np.ndarray]


def run(spec: RunSpec, on_iteration: Callable[[], None] | None = None) -> RunResult:
    """Run one spec: ``iterations`` rounds of ask, rollout, tell.

    Row i describes the policy after i updates: its noise-free metric and return, the rollouts used
    so far, and ``mean_return``, the mean return of the batch that produced update i (empty at 0).
    """
    task, optimizer = spec.build()

    def row(iteration: int, mean_return: float | str) -> dict[str, Any]:
        metrics = task.evaluate(optimizer.mean)
        return {
            **{k: v for k, v in asdict(spec).items() if k in BASE_COLUMNS},
            "iteration": iteration,
            "rollouts": iteration * spec.rollouts,
            task.metric: metrics[task.metric],
            "policy_return": metrics["return"],
            "mean_return": mean_return,
        }

    rows = [row(0, "")]
    for iteration in range(1, spec.iterations + 1):
        controllers = optimizer.ask()
        returns = task.rollout(controllers)
        optimizer.tell(controllers, returns)
        rows.append(row(iteration, float(returns.mean())))
        if on_iteration is not None:
            on_iteration()
    policy = {**optimizer.policy(), "joint_names": np.array(task.joint_names)}
    return RunResult(spec, rows, policy)


def save_run(result: RunResult, out: Path) -> None:
    """Write a run's folder: config.json, metrics.csv, policy.npz."""
    folder = Path(out) / "runs" / result.spec.name
    task = make_task(result.spec.task)
    store.write_json(folder / "config.json", asdict(result.spec))
    store.write_csv(folder / "metrics.csv", result.rows, columns(task))
    store.write_npz(folder / "policy.npz", result.policy)


def load_run(folder: Path) -> tuple[RunSpec, dict[str, np.ndarray]]:
    """The spec and final policy of a finished run folder; ``ValueError`` naming what is missing."""
    folder = Path(folder)
    config, policy = folder / "config.json", folder / "policy.npz"
    for path in (config, policy):
        if not path.is_file():
            raise ValueError(f"{folder} is not a finished run folder: {path.name} is missing")
    try:
        spec = RunSpec(**json.loads(config.read_text()))
    except (json.JSONDecodeError, TypeError) as error:
        raise ValueError(f"{config} is not a run config: {error}") from None
    with np.load(policy) as arrays:
        return spec, {name: arrays[name] for name in arrays.files}


def _run_and_save(spec: RunSpec, out: Path) -> RunResult:
    result = run(spec)
    save_run(result, out)
    return result


def _single_blas_thread() -> None:
    """Worker initialiser. The updates multiply small matrices, where BLAS threads only compete:
    two workers with two BLAS threads each on two cores took 65 s for fig4, one thread each 24 s.
    Runs of a sweep always use one thread, so their numbers do not depend on the worker count."""
    threadpool_limits(limits=1, user_api="blas")


def check_sweep(specs: Sequence[RunSpec], workers: int = 1) -> Task:
    """Check every spec of a sweep (``ValueError`` naming the problem); returns the shared task."""
    if not specs:
        raise ValueError("a sweep needs at least one run")
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers}")
    names = [spec.name for spec in specs]
    if len(set(names)) != len(names):
        raise ValueError("a sweep must not contain the same run twice")
    tasks = {spec.task for spec in specs}
    if len(tasks) != 1:
        raise ValueError(f"a sweep's runs must share one task, got {sorted(tasks)}")
    for spec in specs:
        task, _ = spec.build()
    return task


def run_sweep(
    specs: Sequence[RunSpec],
    out: Path,
    *,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every spec, saving each run as it finishes and ``out/results.csv`` after each.

    All specs are checked before anything is written. ``progress(n)`` is called with the number of
    iterations completed since its last call. Returns all rows, in the order of ``specs``.
    """
    task = check_sweep(specs, workers)
    out = Path(out)
    finished: dict[str, RunResult] = {}

    def record(result: RunResult) -> None:
        finished[result.spec.name] = result
        rows = [row for spec in specs if spec.name in finished for row in finished[spec.name].rows]
        store.write_csv(out / "results.csv", rows, columns(task))

    if workers == 1:
        with threadpool_limits(limits=1, user_api="blas"):
            for spec in specs:
                result = run(spec, on_iteration=(lambda: progress(1)) if progress else None)
                save_run(result, out)
                record(result)
    else:
        with ProcessPoolExecutor(max_workers=workers, initializer=_single_blas_thread) as pool:
            futures = {pool.submit(_run_and_save, spec, out): spec for spec in specs}
            for future in as_completed(futures):
                result = future.result()
                record(result)
                if progress:
                    progress(result.spec.iterations)
    return [row for spec in specs for row in finished[spec.name].rows]
