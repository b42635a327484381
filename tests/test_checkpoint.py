"""Saving and loading optimisers: continuing equals never stopping; bad files are refused."""

import json
import zipfile

import numpy as np
import pytest

from groupps import checkpoint
from groupps.algorithms import ALGORITHMS, GrouPS, make_optimizer
from groupps.algorithms.power import PoWER
from groupps.tasks import BimanualReaching

TASK = BimanualReaching()


def step(opt, n):
    for _ in range(n):
        k = opt.ask()
        opt.tell(k, TASK.rollout(k))


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_save_load_and_continue_equals_never_stopping(tmp_path, name):
    grouping = TASK.groupings["four" if name == "groups" else "one"]
    straight = make_optimizer(name, TASK.features, grouping, seed=3)
    stopped = make_optimizer(name, TASK.features, grouping, seed=3)
    step(straight, 6)
    step(stopped, 3)
    stopped.save(tmp_path / "opt.ckpt")
    del stopped
    resumed = type(straight).load(tmp_path / "opt.ckpt")
    step(resumed, 3)
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    assert resumed.iteration == straight.iteration == 6


@pytest.fixture
def saved(tmp_path):
    opt = GrouPS(TASK.features, TASK.groupings["four"], seed=0)
    step(opt, 1)
    path = tmp_path / "opt.ckpt"
    opt.save(path)
    return path


def test_truncated_checkpoint_is_refused(saved):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="is damaged"):
        GrouPS.load(saved)


def test_corrupted_payload_is_refused(saved):
    with zipfile.ZipFile(saved) as archive:
        meta, payload = archive.read("checkpoint.json"), bytearray(archive.read("payload.pickle"))
    payload[len(payload) // 2] ^= 0xFF
    with zipfile.ZipFile(saved, "w") as archive:
        archive.writestr("checkpoint.json", meta)
        archive.writestr("payload.pickle", bytes(payload))
    with pytest.raises(ValueError, match="does not match its checksum"):
        GrouPS.load(saved)


def test_unknown_version_kind_and_class_are_refused(saved, tmp_path):
    with zipfile.ZipFile(saved) as archive:
        meta, payload = json.loads(archive.read("checkpoint.json")), archive.read("payload.pickle")
    meta["version"] = 99
    with zipfile.ZipFile(tmp_path / "v99.ckpt", "w") as archive:
        archive.writestr("checkpoint.json", json.dumps(meta))
        archive.writestr("payload.pickle", payload)
    with pytest.raises(ValueError, match="format version 99; this groupps reads version 1"):
        GrouPS.load(tmp_path / "v99.ckpt")
    with pytest.raises(ValueError, match="holds a 'optimizer', not a 'run'"):
        checkpoint.load(saved, kind="run")
    with pytest.raises(ValueError, match="holds a GrouPS, not a PoWER"):
        PoWER.load(saved)
    with pytest.raises(ValueError, match="no checkpoint at"):
        GrouPS.load(tmp_path / "missing.ckpt")
    (tmp_path / "text.ckpt").write_text("not a zip")
    with pytest.raises(ValueError, match="is damaged"):
        GrouPS.load(tmp_path / "text.ckpt")
