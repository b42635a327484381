"""Saving and loading optimisers: continuing equals never stopping; bad, crafted and fuzzed files are
refused with a ValueError, and loading never runs code."""

import gc
import io
import json
import os
import pickle
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groupps import checkpoint
from groupps.algorithms import ALGORITHMS, CMAES, GrouPS, make_optimizer
from groupps.algorithms.power import PoWER
from groupps.tasks import BimanualReaching

TASK = BimanualReaching()


def step(opt, n, change=None):
    for _ in range(n):
        k = opt.ask()
        if change is not None:
            k = change(k)
        opt.tell(k, TASK.returns(k))


def grouping_for(name):
    return TASK.groupings["four" if name == "groups" else "one"]


@pytest.mark.parametrize(
    ("name", "profile"),
    [(name, "default") for name in sorted(ALGORITHMS)]
    + [("groups", "unmirrored"), ("pepper", "unmirrored"), ("cmaes", "mirrored")]
    + [("groups", "progress"), ("pepper", "progress")],
)
def test_save_load_and_continue_equals_never_stopping(tmp_path, name, profile):
    straight = make_optimizer(name, TASK.features, grouping_for(name), profile=profile, seed=3)
    stopped = make_optimizer(name, TASK.features, grouping_for(name), profile=profile, seed=3)
    step(straight, 6)
    step(stopped, 3)
    stopped.save(tmp_path / "opt.ckpt")
    del stopped
    resumed = type(straight).load(tmp_path / "opt.ckpt")
    step(resumed, 3)
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    np.testing.assert_array_equal(resumed.ask(), straight.ask())
    assert resumed.iteration == straight.iteration == 6


@pytest.mark.parametrize("name", ["groups", "cmaes", "vkdcma"])
def test_saved_between_ask_and_tell_continues_exactly(tmp_path, name):
    straight = make_optimizer(name, TASK.features, grouping_for(name), seed=4)
    stopped = make_optimizer(name, TASK.features, grouping_for(name), seed=4)
    step(straight, 2)
    step(stopped, 2)
    k = straight.ask()
    stopped.ask()
    stopped.save(tmp_path / "opt.ckpt")
    resumed = type(stopped).load(tmp_path / "opt.ckpt")
    straight.tell(k, TASK.returns(k))
    resumed.tell(k, TASK.returns(k))
    np.testing.assert_array_equal(resumed.mean, straight.mean)


def test_cmaes_told_other_controllers_than_asked_resumes_exactly(tmp_path):
    """pycma accepts changed solutions (here: clipped); the replay must tell the same ones."""

    def clip(k):
        return np.clip(k, -0.3, 0.3)

    straight, stopped = (
        CMAES(TASK.features, TASK.groupings["one"], seed=1),
        CMAES(TASK.features, TASK.groupings["one"], seed=1),
    )
    step(straight, 5, clip)
    step(stopped, 3, clip)
    stopped.save(tmp_path / "opt.ckpt")
    resumed = CMAES.load(tmp_path / "opt.ckpt")
    step(resumed, 2, clip)
    np.testing.assert_array_equal(resumed.mean, straight.mean)
    np.testing.assert_array_equal(resumed.es.C, straight.es.C)
    assert resumed.es.sigma == straight.es.sigma


def test_grown_factors_and_step_size_resume_exactly(tmp_path):
    kwargs = dict(latent_dim=1, max_latent_dim=4, step_size="csa", weights="rank", seed=2)
    straight = GrouPS(TASK.features, TASK.groupings["four"], **kwargs)
    stopped = GrouPS(TASK.features, TASK.groupings["four"], **kwargs)
    step(straight, 8)
    step(stopped, 5)
    assert stopped.latent_dim > 1  # the test covers a grown K
    stopped.save(tmp_path / "opt.ckpt")
    resumed = GrouPS.load(tmp_path / "opt.ckpt")
    assert resumed.grouping == stopped.grouping and resumed.posterior is None
    step(resumed, 3)
    np.testing.assert_array_equal(resumed.w, straight.w)
    assert resumed.sigma == straight.sigma


@pytest.fixture
def saved(tmp_path):
    opt = GrouPS(TASK.features, TASK.groupings["four"], seed=0)
    step(opt, 1)
    path = tmp_path / "opt.ckpt"
    opt.save(path)
    return path


def members(path):
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def write_members(path, contents):
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in contents.items():
            archive.writestr(name, data)


def rewrite(path, edit_state=None, edit_arrays=None, out=None):
    """Change a checkpoint's state or arrays and give it a matching checksum: what an attacker
    who can write the file can do."""
    contents = members(path)
    state = json.loads(contents["state.json"])
    with np.load(io.BytesIO(contents["arrays.npz"])) as stored:
        arrays = {name: stored[name] for name in stored.files}
    if edit_state is not None:
        edit_state(state)
    if edit_arrays is not None:
        edit_arrays(arrays)
    npz = io.BytesIO()
    np.savez(npz, **arrays)
    contents["state.json"], contents["arrays.npz"] = json.dumps(state).encode(), npz.getvalue()
    meta = json.loads(contents["checkpoint.json"])
    meta["sha256"] = checkpoint._digest(contents["state.json"], contents["arrays.npz"])
    contents["checkpoint.json"] = json.dumps(meta)
    write_members(out or path, contents)
    return out or path


def test_the_file_holds_no_pickle(saved):
    contents = members(saved)
    assert set(contents) == {"checkpoint.json", "state.json", "arrays.npz"}
    with np.load(io.BytesIO(contents["arrays.npz"]), allow_pickle=False) as stored:
        assert all(stored[name].dtype.kind in "biuf" for name in stored.files)


def test_truncated_checkpoint_is_refused(saved):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="is damaged"):
        GrouPS.load(saved)


@pytest.mark.parametrize("member", ["state.json", "arrays.npz"])
def test_corrupted_member_is_refused(saved, member):
    contents = members(saved)
    data = bytearray(contents[member])
    data[len(data) // 2] ^= 0xFF
    contents[member] = bytes(data)
    write_members(saved, contents)
    with pytest.raises(ValueError, match="do not match its checksum"):
        GrouPS.load(saved)


def test_a_users_own_optimiser_class_loads_and_two_of_one_name_are_refused(tmp_path):
    class MyPoWER(PoWER):
        """A user's subclass: found by its name among the classes this process defines."""

    opt = MyPoWER(TASK.features, TASK.groupings["one"], seed=1)
    step(opt, 2)
    opt.save(tmp_path / "mine.ckpt")
    assert type(PoWER.load(tmp_path / "mine.ckpt")) is MyPoWER
    with pytest.raises(ValueError, match="holds a MyPoWER, not a GrouPS"):
        GrouPS.load(tmp_path / "mine.ckpt")

    class PoWER2(PoWER):
        pass

    PoWER2.__name__ = "MyPoWER"
    with pytest.raises(ValueError, match="two optimiser classes are called MyPoWER"):
        PoWER.load(tmp_path / "mine.ckpt")
    PoWER(TASK.features, TASK.groupings["one"], seed=1).save(tmp_path / "power.ckpt")
    assert type(PoWER.load(tmp_path / "power.ckpt")) is PoWER  # other names still load
    del opt, MyPoWER, PoWER2
    gc.collect()  # the classes leave Optimizer's subclasses, for the other tests


def test_unknown_version_kind_and_class_are_refused(saved, tmp_path):
    contents = members(saved)
    meta = json.loads(contents["checkpoint.json"])
    meta["version"] = 99
    write_members(tmp_path / "v99.ckpt", {**contents, "checkpoint.json": json.dumps(meta)})
    with pytest.raises(ValueError, match="format version 99; this groupps reads the optimizer versions 3, 4"):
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
    rewrite(saved, edit_state=lambda s: s.update({"class": "Popen"}))
    with pytest.raises(
        ValueError,
        match=r"optimizer\.class must be one of 'ARS', 'CMAES', 'ENAC', 'GrouPS', .*got 'Popen'",
    ):
        GrouPS.load(saved)


class _Payload:
    """Pickles to a call of os.system: what a malicious checkpoint of format 1 would hold."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_version_2_optimiser_checkpoint_is_refused_and_a_version_2_run_checkpoint_is_read(tmp_path):
    """Version 2 held an optimiser's constructor arguments (groupps 0.2); a run checkpoint's
    contents did not change."""

    def as_version_2(path):
        contents = members(path)
        meta = json.loads(contents["checkpoint.json"])
        write_members(path, {**contents, "checkpoint.json": json.dumps({**meta, "version": 2})})

    GrouPS(TASK.features, TASK.groupings["four"], seed=0).save(tmp_path / "opt.ckpt")
    as_version_2(tmp_path / "opt.ckpt")
    with pytest.raises(
        ValueError, match="format version 2, which holds an optimiser's constructor arguments"
    ):
        GrouPS.load(tmp_path / "opt.ckpt")
    checkpoint.save({"rows": []}, tmp_path / "run.ckpt", kind="run")
    as_version_2(tmp_path / "run.ckpt")
    assert checkpoint.load(tmp_path / "run.ckpt", kind="run").value("rows") == []


def test_a_checkpoint_from_before_a_setting_was_added_loads_as_it_was_made(tmp_path):
    """``mirrored`` and ``memory_shrinkage`` came after 0.3.0, defaulting to True: a file without
    them was made without mirrors or shrinkage, and resumes so."""
    GrouPS(TASK.features, TASK.groupings["four"], seed=0).save(tmp_path / "opt.ckpt")
    assert GrouPS.load(tmp_path / "opt.ckpt").config.mirrored

    def drop_added(state):
        del state["config"]["mirrored"], state["config"]["memory_shrinkage"]

    rewrite(tmp_path / "opt.ckpt", drop_added)
    config = GrouPS.load(tmp_path / "opt.ckpt").config
    assert not config.mirrored and not config.memory_shrinkage
    assert config == GrouPS(TASK.features, TASK.groupings["four"], seed=0).config.replace(
        mirrored=False, memory_shrinkage=False
    )


def test_a_checkpoint_of_0_4_loads_with_the_levers_of_progress_off(tmp_path):
    """0.4 wrote none of the settings of the levers of progress, which joined the default in 0.5:
    its files ran without them, at the default of 0.4 (now the ``es`` profile)."""
    from groupps.algorithms.groups import profile

    GrouPS(TASK.features, TASK.groupings["four"], profile("es"), seed=0).save(tmp_path / "opt.ckpt")
    added = ("mean_start", "path_weight", "path_rate", "path_share", "flat_share", "flat_gate")

    def drop_added(state):
        for name in added:
            del state["config"][name]

    rewrite(tmp_path / "opt.ckpt", drop_added)
    assert GrouPS.load(tmp_path / "opt.ckpt").config == profile("es")


def test_a_checkpoint_crafted_to_run_code_does_not_run_it(tmp_path):
    marker = tmp_path / "ran"
    payload = pickle.dumps(_Payload(marker))
    # format 1, a pickle with a valid checksum
    meta = {"format": "groupps-checkpoint", "version": 1, "kind": "optimizer", "groupps": "0.2.0"}
    import hashlib

    meta["sha256"] = hashlib.sha256(payload).hexdigest()
    write_members(tmp_path / "v1.ckpt", {"checkpoint.json": json.dumps(meta), "payload.pickle": payload})
    with pytest.raises(ValueError, match="format version 1, which holds a pickle"):
        GrouPS.load(tmp_path / "v1.ckpt")
    # format 2 with the pickle hidden in an object array of arrays.npz, checksum matching
    opt = GrouPS(TASK.features, TASK.groupings["four"], seed=0)
    opt.save(tmp_path / "v2.ckpt")
    contents = members(tmp_path / "v2.ckpt")
    npz = io.BytesIO()
    np.savez(npz, a0=np.array([_Payload(marker)], dtype=object))
    contents["arrays.npz"] = npz.getvalue()
    meta2 = json.loads(contents["checkpoint.json"])
    meta2["sha256"] = checkpoint._digest(contents["state.json"], contents["arrays.npz"])
    write_members(tmp_path / "v2.ckpt", {**contents, "checkpoint.json": json.dumps(meta2)})
    with pytest.raises(ValueError, match=r"is refused .*allow_pickle"):
        GrouPS.load(tmp_path / "v2.ckpt")
    assert not marker.exists()
    pickle.loads(payload)  # the control: unpickled, the payload does run
    assert marker.exists()


def set_array(name, value):
    def edit(state):
        state["state"][name] = value

    return edit


@pytest.mark.parametrize(
    ("edit_state", "edit_arrays", "message"),
    [
        (None, lambda a: a.update(a1=np.zeros(3)), r"optimizer\.state\.(m|w|tau|alpha) must have shape"),
        (set_array("tau", [1.0, 2.0]), None, r"optimizer\.state\.tau must be an array, got list"),
        (set_array("latent_dim", 99), None, r"optimizer\.state\.latent_dim must be in 6\.\.6"),
        (set_array("iteration", -1), None, r"optimizer\.state\.iteration must be in 0"),
        (set_array("rng", {"bit_generator": "os.system"}), None, r"optimizer\.state\.rng must be the state"),
        (set_array("rng", {"bit_generator": "PCG64", "state": 3}), None, r"rng is not a valid PCG64 state"),
        (set_array("step_size", {"sigma": 1.0}), None, r"optimizer\.state\.step_size has no field 'path'"),
        (lambda s: s["config"].update(step_size="none"), None, r"optimizer\.state\.step_size must be null"),
        (lambda s: s["config"].update(memory=None), None, r"optimizer\.state\.memory must be null"),
        (set_array("extra", 1), None, r"optimizer\.state has unexpected fields: extra"),
        (lambda s: s["config"].update(latent_dim="six"), None, r"optimizer\.config are refused: latent_dim"),
        (lambda s: s["config"].update(seed=3), None, r"optimizer\.config are refused: .*'seed'"),
        (
            lambda s: s.update(grouping={"groups": [[0], [0]], "name": "x"}),
            None,
            r"grouping is refused: .*in group 0 and",
        ),
        (lambda s: s["state"].update(m={"__array__": "zz"}), None, "refers to an array 'zz'"),
    ],
)
def test_crafted_fields_are_refused_by_name(saved, edit_state, edit_arrays, message):
    rewrite(saved, edit_state, edit_arrays)
    with pytest.raises(ValueError, match=message):
        GrouPS.load(saved)


def test_non_finite_and_non_positive_arrays_are_refused(saved):
    state = json.loads(members(saved)["state.json"])
    tau_key = state["state"]["tau"]["__array__"]
    rewrite(saved, edit_arrays=lambda a: a.update({tau_key: -a[tau_key]}))
    with pytest.raises(ValueError, match=r"state\.tau must be > 0 everywhere"):
        GrouPS.load(saved)
    m_key = state["state"]["m"]["__array__"]
    rewrite(saved, edit_arrays=lambda a: a.update({m_key: a[m_key] * np.nan}))
    with pytest.raises(ValueError, match=r"state\.m holds non-finite values"):
        GrouPS.load(saved)


def test_cmaes_replay_that_ends_elsewhere_is_refused(tmp_path):
    opt = CMAES(TASK.features, TASK.groupings["one"], seed=1)
    step(opt, 3)
    opt.save(tmp_path / "opt.ckpt")
    state = json.loads(members(tmp_path / "opt.ckpt")["state.json"])
    key = state["state"]["told_returns"]["__array__"]
    rewrite(tmp_path / "opt.ckpt", edit_arrays=lambda a: a.update({key: a[key][:, ::-1].copy()}))
    with pytest.raises(ValueError, match="replaying its tells does not end at its saved mean"):
        CMAES.load(tmp_path / "opt.ckpt")


@pytest.fixture(scope="module")
def saved_bytes(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "opt.ckpt"
    opt = GrouPS(TASK.features, TASK.groupings["four"], latent_dim=2, seed=0)
    step(opt, 1)
    opt.save(path)
    return path.read_bytes()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_files_are_refused_cleanly(tmp_path, saved_bytes, data):
    """Truncated and bit-flipped files: a ValueError, nothing else."""
    raw = bytearray(saved_bytes)
    if data.draw(st.booleans(), label="truncate"):
        raw = raw[: data.draw(st.integers(0, len(raw) - 1), label="length")]
    else:
        positions = st.lists(st.integers(0, len(raw) - 1), min_size=1, max_size=8)
        for position in data.draw(positions, label="flips"):
            raw[position] ^= 1 << data.draw(st.integers(0, 7))
    path = tmp_path / "fuzzed.ckpt"
    path.write_bytes(bytes(raw))
    try:
        GrouPS.load(path)
    except ValueError:
        return
    # a flip in zip metadata that nothing reads (a timestamp, say) may leave the checkpoint intact
    assert GrouPS.load(path).iteration == 1


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    field=st.sampled_from(["iteration", "rng", "m", "w", "tau", "alpha", "latent_dim", "step_size"]),
    value=JSON_VALUES,
)
def test_crafted_field_values_are_refused_cleanly(tmp_path, saved_bytes, field, value):
    """Any JSON value in any field of a checksum-valid file: loaded if valid, else a ValueError."""
    path = tmp_path / "crafted.ckpt"
    path.write_bytes(saved_bytes)
    rewrite(path, set_array(field, value))
    try:
        opt = GrouPS.load(path)
    except ValueError as error:
        assert f"optimizer.state.{field}" in str(error)
        return
    assert opt.iteration == value or opt.latent_dim == value or value is None  # a valid value
