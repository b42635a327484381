"""A versioned checkpoint format with no code in it (optimisers, runs in progress).

A checkpoint is a zip file with three members:

- ``checkpoint.json``: format name, version, kind, the groupps version that wrote it, and the
  SHA-256 of the other two members;
- ``state.json``: the state as a tree of JSON values (`groupps.state`);
- ``arrays.npz``: the tree's arrays, read with ``allow_pickle=False``.

Loading checks all of them and raises ``ValueError`` naming the problem for a truncated or
otherwise damaged file, an unknown format version or the wrong kind. The caller then reads the
state through a [`StateReader`][groupps.state.StateReader], which validates every field. Nothing in the
file is code (an optimiser checkpoint names its class, which is looked up among the classes the
process defines), so a crafted checkpoint can be refused but cannot run code.

Versions: 1 (early groupps 0.2) held a pickle; 2 (groupps 0.2) held an optimiser's constructor
arguments; 3 (groupps 0.3) holds its typed settings; 4 (groupps 0.4) holds the sums over the
remembered steps of a GrouPS or PePPEr memory instead of the steps (a version-3 memory is converted on
reading). A run checkpoint's contents are otherwise the same in 2, 3 and 4, so all are read; an
optimiser checkpoint of version 2 or 1 is refused with a message saying what to do.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from groupps import __version__
from groupps.files import write_bytes
from groupps.state import StateReader, pack, unpack

FORMAT = "groupps-checkpoint"
VERSION = 4
READS: dict[str, tuple[int, ...]] = {"optimizer": (3, 4), "run": (2, 3, 4)}
"""The versions read, by kind."""
EARLIER_SETTINGS: dict[str, dict[str, Any]] = {
    "LatentSearchConfig": {  # added in groupps 0.4
        "memory_shrinkage": False,
        "mirrored": False,
        "mean_start": "previous",
        "memory_centre": "fitted",
        "path_weight": 0.0,
        # added after 0.4, off until they joined the default in 0.5
        "path_rate": 0.1,
        "path_share": "fixed",
        "flat_share": 0.0,
        "flat_gate": "none",
        # added later; files without them ran with the moment estimate, its share kept
        "flat_estimate": "moment",
        "flat_evidence": "kept",
    },
    "GrouPSConfig": {"relative_priors": False},  # added in groupps 0.4
}
"""Settings added after files recorded the settings, whose default is not what the code did before
them: by the name of the config class that declares them, the value that did it. A checkpoint or
run folder that does not name such a setting ran with it (see
[`settings_of_earlier_files`][groupps.algorithms.base.Config.settings_of_earlier_files])."""
_META = "checkpoint.json"
_STATE = "state.json"
_ARRAYS = "arrays.npz"
_UNREADABLE = (
    zipfile.BadZipFile,
    KeyError,  # a member is missing
    json.JSONDecodeError,
    UnicodeDecodeError,
    EOFError,
    OSError,
    zlib.error,
    NotImplementedError,  # a compression method zipfile does not have
    RuntimeError,  # an encrypted member
)
"""What reading a damaged zip, JSON or npz member raises."""
MAX_MEMBER_BYTES = 2**32
"""The largest member a checkpoint may unpack to (4 GiB), so that a crafted zip cannot exhaust memory."""


def save(tree: dict[str, Any], path: Path, kind: str) -> None:
    """Write the state ``tree`` to ``path`` atomically as a checkpoint of the given ``kind``."""
    data, arrays = pack(tree)
    state = json.dumps(data).encode()
    npz = io.BytesIO()
    np.savez(npz, **arrays)  # type: ignore[arg-type]  # numpy's stubs: see store.write_npz
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "groupps": __version__,
        "sha256": _digest(state, npz.getvalue()),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(_META, json.dumps(meta, indent=2))
        archive.writestr(_STATE, state)
        archive.writestr(_ARRAYS, npz.getvalue())
    write_bytes(Path(path), buffer.getvalue())


def load(path: Path, kind: str) -> StateReader:
    """A reader of the state in a checkpoint of the given ``kind``; ``ValueError`` if the file is
    damaged, of another version or of another kind. The reader's messages start with the path."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            members = {name: _member(archive, name) for name in (_META, _STATE, _ARRAYS) if name in names}
        meta = json.loads(members[_META])
    except FileNotFoundError:
        raise ValueError(f"no checkpoint at {path}") from None
    except (ValueError, *_UNREADABLE) as error:
        raise ValueError(f"checkpoint {path} is damaged ({error})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"checkpoint {path} is damaged ({_META} is not a JSON object)")
    _check_meta(meta, path, kind)
    missing = [name for name in (_STATE, _ARRAYS) if name not in members]
    if missing:
        raise ValueError(f"checkpoint {path} is damaged (it has no {' or '.join(missing)})")
    state, npz = members[_STATE], members[_ARRAYS]
    if _digest(state, npz) != meta.get("sha256"):
        raise ValueError(f"checkpoint {path} is damaged (its contents do not match its checksum)")
    try:
        with np.load(io.BytesIO(npz), allow_pickle=False) as stored:
            arrays = {name: stored[name] for name in stored.files}
        tree = unpack(json.loads(state), arrays)
    except (ValueError, *_UNREADABLE) as error:
        raise ValueError(f"checkpoint {path} is refused ({error})") from None
    return StateReader(tree, f"checkpoint {path}: {kind}")


def _check_meta(meta: dict[str, Any], path: Path, kind: str) -> None:
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path} is not a groupps checkpoint")
    if meta.get("kind") != kind:
        raise ValueError(f"checkpoint {path} holds a {meta.get('kind')!r}, not a {kind!r}")
    version = meta.get("version")
    if version == 1:
        raise ValueError(
            f"checkpoint {path} has format version 1, which holds a pickle (loading it could run any "
            f"code); this groupps reads version {VERSION} only. Delete the file to start that run "
            "again (it gives the same numbers), or finish it with groupps 0.2."
        )
    if version == 2 and kind == "optimizer":
        raise ValueError(
            f"checkpoint {path} has format version 2, which holds an optimiser's constructor arguments "
            f"of groupps 0.2; this groupps builds optimisers from typed settings (version {VERSION}). "
            "Continue it with groupps 0.2, or start again (the same seed gives the same numbers)."
        )
    readable = READS.get(kind, (VERSION,))
    if version not in readable:
        raise ValueError(
            f"checkpoint {path} has format version {version!r}; this groupps reads the {kind} "
            f"versions {', '.join(map(str, readable))}"
        )


def _member(archive: zipfile.ZipFile, name: str) -> bytes:
    if archive.getinfo(name).file_size > MAX_MEMBER_BYTES:
        raise ValueError(f"{name} is larger than {MAX_MEMBER_BYTES} bytes")
    return archive.read(name)


def _digest(state: bytes, npz: bytes) -> str:
    return hashlib.sha256(hashlib.sha256(state).digest() + hashlib.sha256(npz).digest()).hexdigest()
