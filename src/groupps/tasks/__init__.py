"""Tasks and their registry."""

from groupps.tasks.base import Task, grouping_of
from groupps.tasks.bimanual import BimanualReaching

TASKS = {"bimanual": BimanualReaching}


def make_task(name: str) -> Task:
    """A new task by registry name; ``ValueError`` listing the known names otherwise."""
    try:
        return TASKS[name]()
    except KeyError:
        raise ValueError(f"unknown task {name!r}; known: {', '.join(TASKS)}") from None


__all__ = ["TASKS", "BimanualReaching", "Task", "grouping_of", "make_task"]
