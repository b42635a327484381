"""What groupps list shows, as plain data: every task's sizes and groupings, every algorithm's
profiles, and a task that cannot be built here with the reason."""

import json

from groupps.algorithms import ALGORITHMS
from groupps.experiments import catalogue
from groupps.experiments.catalogue import algorithm_catalogue, task_entry


def test_a_task_entry_names_its_sizes_and_groupings_in_joint_names():
    entry = task_entry("bimanual")
    assert (entry["action_dim"], entry["features"], entry["steps"], entry["metric"]) == (
        12,
        11,
        25,
        "summed_distance",
    )
    assert entry["groupings"]["arms"] == [
        ["1l", "2l", "3l", "4l", "5l", "6l"],
        ["1r", "2r", "3r", "4r", "5r", "6r"],
    ]


def test_a_task_that_cannot_be_built_here_says_why(monkeypatch):
    def missing_extra(name, options=None):
        raise ValueError('the humanoid task needs MuJoCo: pip install "groupps[mujoco]"')

    monkeypatch.setattr(catalogue, "make_task", missing_extra)
    assert task_entry("humanoid") == {
        "name": "humanoid",
        "available": False,
        "reason": 'the humanoid task needs MuJoCo: pip install "groupps[mujoco]"',
    }


def test_every_algorithms_profiles_are_its_settings_and_json_ready():
    entries = algorithm_catalogue()
    assert [e["name"] for e in entries] == list(ALGORITHMS)
    groups = next(e for e in entries if e["name"] == "groups")
    assert groups["uses_groups"] and groups["profiles"]["paper"]["a_tau"] == 1000.0
    assert groups["profiles"]["default"] == ALGORITHMS["groups"].profiles["default"].settings()
    json.dumps(entries)
