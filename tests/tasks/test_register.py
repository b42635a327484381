"""A task of one's own, registered by name, is made as the built-in ones are; taken or malformed
names are refused."""

import pytest

import groupps.tasks
from groupps.tasks import SynergyTask, make_task, register_task


@pytest.fixture(autouse=True)
def _fresh_registry(monkeypatch):
    monkeypatch.setattr(groupps.tasks, "TASKS", dict(groupps.tasks.TASKS))


def test_a_registered_task_is_made_by_name_with_its_options():
    register_task("my-synergy", lambda **options: SynergyTask(name="my-synergy", **options))
    task = make_task("my-synergy", {"noise": 0.1})
    assert task.name == "my-synergy" and task.noise == 0.1


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("synergy", "the task name 'synergy' is taken"),
        ("bimanual-9", "the task name 'bimanual-9' is taken"),
        ("gym:Hopper-v5", "is letters, digits"),
        ("", "is letters, digits"),
    ],
)
def test_taken_or_malformed_names_are_refused(name, message):
    with pytest.raises(ValueError, match=message):
        register_task(name, SynergyTask)


def test_a_factory_must_be_callable():
    with pytest.raises(ValueError, match="must be callable, got int"):
        register_task("mine", 3)
