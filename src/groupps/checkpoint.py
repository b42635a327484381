"""A versioned file format for saving Python objects (optimisers, runs in progress).

A checkpoint is a zip file with two members: ``checkpoint.json`` (format name, version, kind, the
groupps version that wrote it, the SHA-256 of the payload) and ``payload.pickle``. Loading checks
all of them and raises ``ValueError`` naming the problem for a truncated or otherwise damaged file,
an unknown format version or the wrong kind, so a bad checkpoint is never used silently.

The payload is a pickle: load only checkpoints you trust (as with ``torch.load``).
"""

from __future__ import annotations

import hashlib
import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

FORMAT = "groupps-checkpoint"
VERSION = 1
_META = "checkpoint.json"
_PAYLOAD = "payload.pickle"


def save(obj: Any, path: Path, kind: str) -> None:
    """Write ``obj`` to ``path`` atomically as a checkpoint of the given ``kind``."""
    from groupps import __version__
    from groupps.experiments.store import write_bytes

    payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "groupps": __version__,
        "sha256": hashlib.sha256(payload).hexdigest(),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(_META, json.dumps(meta, indent=2))
        archive.writestr(_PAYLOAD, payload)
    write_bytes(Path(path), buffer.getvalue())


def load(path: Path, kind: str) -> Any:
    """Read a checkpoint of the given ``kind``; ``ValueError`` if it is damaged or not readable."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            meta = json.loads(archive.read(_META))
            payload = archive.read(_PAYLOAD)
    except FileNotFoundError:
        raise ValueError(f"no checkpoint at {path}") from None
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, EOFError, OSError) as error:
        raise ValueError(f"checkpoint {path} is damaged ({error})") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path} is not a groupps checkpoint")
    if meta.get("version") != VERSION:
        raise ValueError(
            f"checkpoint {path} has format version {meta.get('version')!r}; "
            f"this groupps reads version {VERSION}"
        )
    if meta.get("kind") != kind:
        raise ValueError(f"checkpoint {path} holds a {meta.get('kind')!r}, not a {kind!r}")
    if hashlib.sha256(payload).hexdigest() != meta.get("sha256"):
        raise ValueError(f"checkpoint {path} is damaged (its payload does not match its checksum)")
    return pickle.loads(payload)
