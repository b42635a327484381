"""Running optimisers on tasks: one run, and sweeps of runs into their folders.

A sweep writes, under its output folder, one folder per run
([`run_folder`][groupps.experiments.run_folder]) and ``results.csv``, every finished run's rows.
Started again with the same settings after a crash (Ctrl-C, ``kill -9``, a lost machine), a sweep
skips the finished runs and continues the others from their last checkpoint, with exactly the
numbers of an uninterrupted sweep (a run folder whose optimiser settings differ from the ones its
spec gives now, because a profile changed between versions, is refused): a checkpoint
([`groupps.checkpoint`][groupps.checkpoint], no code in it) holds the spec, the optimiser's state,
the state of the task's and the reuse's random generators, the rows so far and the last iteration's
told arrays (for reuse).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from functools import lru_cache, partial
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from groupps import checkpoint
from groupps.algorithms import Optimizer, algorithm
from groupps.checks import check_integer
from groupps.experiments import stopping, store
from groupps.experiments.backends import RETRIES, Backend, SerialBackend, one_blas_thread
from groupps.experiments.run_folder import RunFolder, load_run
from groupps.experiments.spec import BASE_COLUMNS, NO_GROUPING, RunSpec, columns, run_name
from groupps.experiments.stopping import FailedRuns, RunFailure
from groupps.state import StateReader, generator_state
from groupps.tasks import Task

Array = NDArray[np.float64]

__all__ = [  # the names of a run's spec and folder are here too, where sweeps are run
    "BASE_COLUMNS",
    "NO_GROUPING",
    "FailedRuns",
    "RunFailure",
    "RunFolder",
    "RunResult",
    "RunSpec",
    "SweepOptions",
    "check_sweep",
    "columns",
    "load_run",
    "run",
    "run_name",
    "run_sweep",
]


@dataclass(frozen=True)
class RunResult:
    """Rows of one run (iteration 0 is the initial policy), their columns, and the final policy's
    arrays."""

    spec: RunSpec
    rows: list[dict[str, Any]]
    columns: tuple[str, ...]
    policy: dict[str, np.ndarray]


def run(
    spec: RunSpec,
    on_iteration: Callable[[], None] | None = None,
    checkpoint_path: Path | None = None,
    checkpoint_every: int = 10,
    iteration_timeout: float | None = None,
    in_worker: bool = False,
) -> RunResult:
    """Run one spec: ``iterations`` rounds of ask, rollout, tell.

    Row i describes the policy after i updates: its noise-free metric and return, the rollouts used
    so far, and, of the batch of new rollouts that produced update i (empty at 0), ``mean_return``,
    their mean training return in reward units (a gymnasium task's episode returns less its
    ``shift``, not the positive weights made of them), and ``exploration_rms``, the root mean square
    over all entries of the controllers' deviations from the mean they were drawn around (how widely
    the method explores).
    With ``checkpoint_path``, the run is saved there every ``checkpoint_every`` iterations, and a
    checkpoint already there (of the same spec) is continued instead of starting again.

    Asked to stop (`stopping`), the run saves its checkpoint after the
    current iteration and raises `Interrupted`; an iteration
    longer than ``iteration_timeout`` seconds raises
    `IterationTimeout` (``in_worker``: the run is in a worker
    process, which also ends if the iteration hangs outside Python).
    """
    check_integer("checkpoint_every", checkpoint_every)
    stopping.raise_if_requested()
    if checkpoint_path is not None and Path(checkpoint_path).exists():
        state = _RunState.restored(checkpoint.load(checkpoint_path, kind="run"), spec)
    else:
        state = _RunState.started(spec)
    with _hang_log(checkpoint_path, in_worker and iteration_timeout is not None) as hang_log:
        for iteration in range(len(state.rows), spec.iterations + 1):
            what = f"iteration {iteration} of {spec.name}"
            with stopping.iteration_deadline(iteration_timeout, what, hang_log):
                state.step(iteration)
            stop = iteration < spec.iterations and stopping.requested() is not None
            due = iteration % checkpoint_every == 0 and iteration < spec.iterations
            if checkpoint_path is not None and (due or stop):
                checkpoint.save(state.tree(), checkpoint_path, kind="run")
            if on_iteration is not None:
                on_iteration()
            if stop:
                stopping.exit_if_signalled()
                stopping.raise_if_requested()
    return state.finish()


@contextmanager
def _hang_log(checkpoint_path: Path | None, wanted: bool) -> Iterator[IO[str] | None]:
    """``hang.log`` beside the checkpoint, for where a worker hung (removed if nothing was written)."""
    if not wanted or checkpoint_path is None:
        yield None
        return
    path = Path(checkpoint_path).parent / RunFolder.HANG_LOG
    with open(path, "a") as handle:
        yield handle
    if path.stat().st_size == 0:
        path.unlink()


class _Told(NamedTuple):
    """What one iteration told the optimiser: controllers (N, D, p), returns (N,), and the features
    (N, T, p) of a task with state features, else None."""

    controllers: Array
    returns: Array
    features: Array | None


@dataclass
class _RunState:
    """A run in progress: its task and optimiser, the rows so far, the reuse's own generator and
    the last iteration's told arrays (for reuse)."""

    spec: RunSpec
    task: Task
    optimizer: Optimizer
    rows: list[dict[str, Any]]
    reuse_rng: np.random.Generator
    previous: _Told | None = None

    @classmethod
    def started(cls, spec: RunSpec) -> _RunState:
        """A new run, its row 0 written."""
        task, optimizer = spec.build()
        # a stream of its own, so that reuse leaves the optimiser's and the task's draws alone
        reuse_rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 2]))
        state = cls(spec, task, optimizer, [], reuse_rng)
        state.rows.append(state.row(0, "", ""))
        return state

    @classmethod
    def restored(cls, saved: StateReader, spec: RunSpec) -> _RunState:
        """The run of a checkpoint's `tree`, on a fresh task and optimiser of ``spec``, every
        field validated."""
        stored = saved.value("spec")  # fields added since the checkpoint take their defaults
        if not isinstance(stored, dict) or {**asdict(RunSpec()), **stored} != asdict(spec):
            raise ValueError(f"{saved.where} is a checkpoint of another run: {saved.value('spec')}")
        task, optimizer = spec.build()
        task.restore_state(saved.child("task"))
        optimizer.restore_state(saved.child("optimizer"))
        rows = _checked_rows(saved, columns(task), spec.iterations)
        reuse_rng = saved.generator("reuse_rng")
        told = saved.child("previous")
        (d, p), size = optimizer.shape, spec.rollouts + (spec.reuse if len(rows) > 2 else 0)
        previous = _Told(
            told.array("controllers", (size, d, p)),
            told.array("returns", (size,), positive=True),
            None if told.is_none("features") else told.array("features", (size, None, p)),
        )
        saved.finish()
        return cls(spec, task, optimizer, rows, reuse_rng, previous)

    def row(self, iteration: int, mean_return: float | str, exploration_rms: float | str) -> dict[str, Any]:
        """The row of the policy after ``iteration`` updates."""
        metrics = self.task.evaluate(self.optimizer.mean)
        return {
            **{k: v for k, v in asdict(self.spec).items() if k in BASE_COLUMNS},
            "iteration": iteration,
            "rollouts": iteration * self.spec.rollouts,
            self.task.metric: metrics[self.task.metric],
            **{name: metrics[name] for name in self.task.extra_metrics},
            "policy_return": metrics["return"],
            "mean_return": mean_return,
            "exploration_rms": exploration_rms,
        }

    def step(self, iteration: int) -> None:
        """Ask, roll out, tell (with ``reuse`` samples of the last iteration), and write the row."""
        controllers = self.optimizer.ask()
        exploration = float(np.sqrt(np.mean((controllers - self.optimizer.mean) ** 2)))
        returns, seen, episode_returns = self.task.rollout(controllers)
        # in reward units: a task's own returns, or the episode returns a positive transform came from
        batch_return = float((returns if episode_returns is None else episode_returns).mean())
        told = _Told(controllers, returns, seen)
        if self.spec.reuse and self.previous is not None:  # reused rollouts keep only their positive returns
            episode_returns = None
            old = self.previous
            pick = self.reuse_rng.choice(old.returns.shape[0], size=self.spec.reuse, replace=False)
            told = _Told(
                np.concatenate([controllers, old.controllers[pick]]),
                np.concatenate([returns, old.returns[pick]]),
                None if seen is None or old.features is None else np.concatenate([seen, old.features[pick]]),
            )
        self.optimizer.tell(
            told.controllers, told.returns, features=told.features, episode_returns=episode_returns
        )
        self.previous = told
        self.rows.append(self.row(iteration, batch_return, exploration))

    def tree(self) -> dict[str, Any]:
        """The run as a checkpoint's state tree (`restored` reads it)."""
        return {
            "spec": asdict(self.spec),
            "task": self.task.state(),
            "optimizer": self.optimizer.state(),
            "rows": self.rows,
            "reuse_rng": generator_state(self.reuse_rng),
            "previous": None if self.previous is None else self.previous._asdict(),
        }

    def finish(self) -> RunResult:
        """The result, the task closed (a task holding an environment)."""
        task = self.task
        policy = {
            **self.optimizer.policy(),
            **task.policy_arrays(),
            "joint_names": np.array(task.joint_names),
        }
        task.close()
        return RunResult(self.spec, self.rows, columns(task), policy)


def _checked_rows(state: StateReader, names: tuple[str, ...], iterations: int) -> list[dict[str, Any]]:
    """The rows of a run checkpoint: 1 to ``iterations`` rows (one per iteration from 0), each
    with exactly the run's columns, holding numbers or strings."""
    rows = state.items("rows")
    if not 1 <= len(rows) <= iterations:
        raise state.error("rows", f"must hold 1 to {iterations} rows, got {len(rows)}")
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or set(row) != set(names):
            raise state.error(f"rows[{i}]", f"must have the columns {', '.join(names)}")
        if row["iteration"] != i or not all(isinstance(v, int | float | str) for v in row.values()):
            raise state.error(f"rows[{i}]", "must be row number i of numbers and strings")
    return rows


def _execute(
    spec: RunSpec,
    out: Path,
    checkpoint_every: int,
    on_iteration: Callable[[], None] | None = None,
    iteration_timeout: float | None = None,
    in_worker: bool = False,
) -> RunResult | RunFailure:
    """One run of a sweep, checkpointed in its folder; the driver writes its final files. A run
    whose iteration passes ``iteration_timeout`` is continued from its checkpoint up to
    `RETRIES` more times, then given up."""
    path = RunFolder.of(out, spec).checkpoint
    with one_blas_thread():
        for _ in range(RETRIES + 1):
            try:
                return run(spec, on_iteration, path, checkpoint_every, iteration_timeout, in_worker)
            except stopping.IterationTimeout as error:
                reason = str(error)
    return RunFailure(spec, f"{reason}, on all {RETRIES + 1} attempts")


def check_sweep(specs: Sequence[RunSpec]) -> tuple[str, ...]:
    """Check every spec of a sweep (``ValueError`` naming the problem), closing the tasks it builds
    to do so; returns the columns of the sweep's result rows (`columns`)."""
    if not specs:
        raise ValueError("a sweep needs at least one run")
    names = [spec.name for spec in specs]
    if len(set(names)) != len(names):
        raise ValueError("a sweep must not contain the same run twice")
    tasks = {spec.task for spec in specs}
    if len(tasks) != 1:
        raise ValueError(f"a sweep's runs must share one task, got {sorted(tasks)}")
    return [_checked(spec).columns for spec in specs][-1]


class _Checked(NamedTuple):
    """What building a spec tells a sweep: its result columns and its optimiser's settings (as
    ``settings.json`` stores them)."""

    columns: tuple[str, ...]
    settings: str


@lru_cache(maxsize=4096)
def _checked(spec: RunSpec) -> _Checked:
    """Build ``spec`` (closing the task: a gymnasium task holds an environment). A spec that passed
    is not built again in this process: the command line checks a sweep before its progress bar
    shows, and `run_sweep` checks it again."""
    task, optimizer = spec.build()
    task.close()
    return _Checked(columns(task), _settings_text(optimizer.config.settings()))


def _settings_text(settings: Mapping[str, Any]) -> str:
    return json.dumps(settings, indent=2, sort_keys=True)


def _check_settings(folder: RunFolder, spec: RunSpec) -> None:
    """``ValueError`` when the run folder of ``spec`` (its ``config.json`` holds ``spec``) holds work
    (a checkpoint or a finished run) of other optimiser settings than ``spec`` gives now, or of a
    version that did not record them. A setting that the folder does not name, added in a later
    version, matches at the value the folder's run was made with
    ([`settings_of_earlier_files`][groupps.algorithms.base.Config.settings_of_earlier_files])."""
    if not folder.has_work():
        return
    stored = folder.settings()
    if stored is None:
        raise ValueError(
            f"{folder.path} holds a run of an earlier groupps that did not record its settings, which "
            "may have changed since (the default profile of groups and pepper did after 0.3.0): use "
            "another output folder"
        )
    now = json.loads(_checked(spec).settings)
    earlier = algorithm(spec.algorithm).optimizer.config_class.settings_of_earlier_files()
    expected = {**json.loads(_settings_text(earlier)), **stored}
    changed = sorted(key for key in {*expected, *now} if expected.get(key) != now.get(key))
    if changed:
        raise ValueError(
            f"{folder.path} holds a run made with other settings of profile {spec.profile!r} "
            f"({', '.join(changed)} differ): use another output folder"
        )


@dataclass(frozen=True)
class SweepOptions:
    """How the runs of a sweep execute: the same for every sweep of an experiment or study.

    Attributes
    ----------
    backend
        where the runs execute; None: in this process, one after another
    checkpoint_every
        each run is saved every this many iterations
    progress
        called with the number of iterations completed since its last call (per iteration on the
        serial backend, per run otherwise)
    iteration_timeout
        seconds an iteration may take: past them the run continues from its checkpoint, at most
        `RETRIES` more times, and is then given up (None: no limit)
    """

    backend: Backend | None = None
    checkpoint_every: int = 10
    progress: Callable[[int], None] | None = None
    iteration_timeout: float | None = None


def _executor(out: Path, options: SweepOptions, serial: bool) -> Callable[[RunSpec], RunResult | RunFailure]:
    """What a backend calls with each spec: `_execute` into ``out`` as ``options`` say, reporting
    each iteration to ``options.progress`` when the runs execute in this process (``serial``)."""
    progress = options.progress
    return partial(
        _execute,
        out=out,
        checkpoint_every=options.checkpoint_every,
        on_iteration=(lambda: progress(1)) if serial and progress else None,
        iteration_timeout=options.iteration_timeout,
        in_worker=not serial,
    )


def _checked_folders(specs: Sequence[RunSpec], out: Path) -> dict[str, RunFolder]:
    """The run folders of ``specs`` in ``out`` by run name; ``ValueError`` for a folder that holds
    another run, or this run made with other settings."""
    folders = {spec.name: RunFolder.of(out, spec) for spec in specs}
    for spec in specs:
        stored = folders[spec.name].spec()
        if stored is None:  # a folder without a config.json holds no run yet
            continue
        if stored != spec:
            raise ValueError(
                f"{folders[spec.name].path} holds a run with other settings ({stored}); "
                "use another output folder"
            )
        _check_settings(folders[spec.name], spec)
    return folders


def run_sweep(
    specs: Sequence[RunSpec], out: Path, options: SweepOptions | None = None
) -> list[dict[str, Any]]:
    """Run every spec not yet finished in ``out``, resuming from checkpoints, as ``options`` say;
    write each run's folder as it finishes and ``out/results.csv`` (assembled from the run folders)
    after each.

    Stopped by a signal ([`stopping`][groupps.experiments.stopping]), it raises
    `Interrupted` with the iterations saved; runs given up after the iteration time-out are
    named by `FailedRuns`, raised once the others finished.

    All specs, and any run folders already in ``out``, are checked before anything is written: a
    folder holding another run's config is an error. Returns all rows, in the order of ``specs``.
    """
    options = options or SweepOptions()
    progress = options.progress
    result_columns = check_sweep(specs)
    backend = options.backend or SerialBackend()
    out = Path(out)
    folders = _checked_folders(specs, out)
    rows_of: dict[str, list[dict[str, Any]]] = {}

    def record(name: str, rows: list[dict[str, Any]]) -> None:
        rows_of[name] = rows
        done = [row for spec in specs if spec.name in rows_of for row in rows_of[spec.name]]
        store.write_csv(out / "results.csv", done, result_columns)

    todo = []
    for spec in specs:
        finished = folders[spec.name].finished_rows()
        if finished is None:
            folders[spec.name].start(spec, _checked(spec).settings)
            todo.append(spec)
        else:
            record(spec.name, finished)
            if progress:
                progress(spec.iterations)
    serial = isinstance(backend, SerialBackend)
    failures = []
    try:
        for result in backend.map_unordered(_executor(out, options, serial), todo):
            if isinstance(result, RunFailure):
                failures.append(result)
                continue
            folders[result.spec.name].save(result.spec, result.rows, result.columns, result.policy)
            record(result.spec.name, result.rows)
            if progress and not serial:
                progress(result.spec.iterations)
    except stopping.Interrupted as stop:
        done = sum(folder.saved_iterations() for folder in folders.values())
        number = stopping.requested() or stop.signal_number  # this process's own, not a worker's
        raise stopping.Interrupted(number, done, sum(s.iterations for s in specs)) from None
    if failures:
        raise FailedRuns(failures)
    return [row for spec in specs for row in rows_of[spec.name]]
