"""Result files, each written atomically (`groupps.files`), so a crash never leaves a
half-written file behind."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from groupps.files import write_atomically, write_bytes


def write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode())


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as indented JSON atomically."""
    write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    """Write ``rows`` with the given ``columns`` as CSV atomically; floats keep full precision."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: repr(v) if isinstance(v, float) else v for c, v in row.items()})
    write_text(path, buffer.getvalue())


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV file as dictionaries of strings."""
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def read_csv_numbers(path: Path) -> list[dict[str, Any]]:
    """Rows of a CSV file with every cell that holds an int or a float read as one."""
    return [{k: _number(v) for k, v in row.items()} for row in read_csv(path)]


def _number(text: str) -> Any:
    try:
        return int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        return text


def write_npz(path: Path, arrays: Mapping[str, Any]) -> None:
    """Save arrays to ``path`` (.npz) atomically."""
    named = {k: np.asarray(v) for k, v in arrays.items()}
    # numpy's stub types **kwds as if they could be its allow_pickle flag
    write_atomically(Path(path), lambda handle: np.savez(handle, **named))  # type: ignore[arg-type]
