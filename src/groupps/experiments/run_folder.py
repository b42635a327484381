"""One run's folder in a sweep folder, and the files it holds.

A sweep folder ``OUT`` holds ``OUT/runs/<algorithm>-<grouping>-seed<seed>/`` per run
([`run_name`][groupps.experiments.spec.run_name]), with:

- ``config.json``: the run's spec, written first;
- ``settings.json``: the optimiser's settings the spec gave;
- ``checkpoint.ckpt``: the run so far, every few iterations (removed once it finishes);
- ``hang.log``: where a worker hung, if one did;
- ``metrics.csv``: one row per iteration, when finished;
- ``policy.npz``: the final policy (M, W, tau, alpha, ...), written last: its presence marks the run
  finished.

Every file is written atomically ([`groupps.files`][groupps.files]).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from groupps import checkpoint
from groupps.experiments import store
from groupps.experiments.spec import RunSpec


class RunFolder:
    """The folder of one run: where each of its files is, and reading and writing them."""

    CONFIG = "config.json"
    SETTINGS = "settings.json"
    CHECKPOINT = "checkpoint.ckpt"
    HANG_LOG = "hang.log"
    METRICS = "metrics.csv"
    POLICY = "policy.npz"

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    @classmethod
    def of(cls, out: Path, spec: RunSpec) -> RunFolder:
        """The folder of ``spec``'s run in the sweep folder ``out``."""
        return cls(Path(out) / "runs" / spec.name)

    @property
    def checkpoint(self) -> Path:
        return self.path / self.CHECKPOINT

    @property
    def hang_log(self) -> Path:
        return self.path / self.HANG_LOG

    def start(self, spec: RunSpec, settings: str) -> None:
        """Write the spec and the optimiser's settings (``settings.json``'s text) of a run to come."""
        store.write_json(self.path / self.CONFIG, asdict(spec))
        store.write_text(self.path / self.SETTINGS, settings + "\n")

    def spec(self) -> RunSpec | None:
        """The spec in ``config.json``, None without one; ``ValueError`` if it is not a run's."""
        config = self.path / self.CONFIG
        if not config.is_file():
            return None
        try:
            return RunSpec(**json.loads(config.read_text()))
        except (json.JSONDecodeError, TypeError) as error:
            raise ValueError(f"{config} is not a run config: {error}") from None

    def settings(self) -> dict[str, Any] | None:
        """The settings in ``settings.json``, None without one (an earlier groupps's folder)."""
        path = self.path / self.SETTINGS
        return json.loads(path.read_text()) if path.is_file() else None

    def has_work(self) -> bool:
        """Whether the folder holds a run, finished or under way."""
        return self.checkpoint.is_file() or (self.path / self.POLICY).is_file()

    def finished_rows(self) -> list[dict[str, Any]] | None:
        """The rows of a finished run (cells as strings), None when the run has not finished."""
        if (self.path / self.POLICY).is_file() and (self.path / self.METRICS).is_file():
            return store.read_csv(self.path / self.METRICS)
        return None

    def saved_rows(self) -> list[dict[str, Any]] | None:
        """The rows the folder holds, from iteration 0: a finished run's, else those of its
        checkpoint (a run under way or interrupted; numbers as numbers), else None; ``ValueError``
        naming the file if the checkpoint is damaged."""
        finished = self.finished_rows()
        if finished is not None:
            return finished
        if not self.checkpoint.is_file():
            return None
        saved = checkpoint.load(self.checkpoint, kind="run")
        rows = saved.items("rows")
        for i, row in enumerate(rows):
            if not isinstance(row, dict) or row.get("iteration") != i:
                raise saved.error(f"rows[{i}]", "must be row number i")
        return rows

    def saved_iterations(self) -> int:
        """The iterations the folder holds: all of a finished run's, its checkpoint's, or none (also
        for a damaged checkpoint)."""
        try:
            rows = self.saved_rows()
        except ValueError:
            return 0
        return 0 if rows is None else len(rows) - 1

    def save(
        self,
        spec: RunSpec,
        rows: list[dict[str, Any]],
        columns: tuple[str, ...],
        policy: dict[str, np.ndarray],
    ) -> None:
        """Write a finished run: its spec, ``metrics.csv`` and ``policy.npz`` (last: its presence
        marks the run finished); then remove its checkpoint."""
        store.write_json(self.path / self.CONFIG, asdict(spec))
        store.write_csv(self.path / self.METRICS, rows, columns)
        store.write_npz(self.path / self.POLICY, policy)
        self.checkpoint.unlink(missing_ok=True)

    def load(self) -> tuple[RunSpec, dict[str, np.ndarray]]:
        """The spec and final policy of a finished run; ``ValueError`` naming what is missing."""
        spec = self.spec()
        if spec is None or not (self.path / self.POLICY).is_file():
            missing = self.CONFIG if spec is None else self.POLICY
            raise ValueError(f"{self.path} is not a finished run folder: {missing} is missing")
        with np.load(self.path / self.POLICY) as arrays:
            return spec, {name: arrays[name] for name in arrays.files}


def load_run(folder: Path) -> tuple[RunSpec, dict[str, np.ndarray]]:
    """The spec and final policy of a finished run folder; ``ValueError`` naming what is missing."""
    return RunFolder(folder).load()
