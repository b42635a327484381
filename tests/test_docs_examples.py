"""The Python examples of the README and of every docs page run as written."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [
    (page, index, block)
    for page in PAGES
    for index, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S))
]


def test_the_readme_and_the_docs_have_examples():
    pages = {page.name for page, _, _ in BLOCKS}
    assert {"README.md", "your-own-robot.md", "scaling-out.md"} <= pages
    assert {"write-your-own-optimiser.md", "write-your-own-task.md"} <= pages


@pytest.mark.parametrize(
    ("page", "index", "block"), BLOCKS, ids=[f"{page.name}-{index}" for page, index, _ in BLOCKS]
)
def test_example_runs(page, index, block, monkeypatch):
    import groupps.tasks

    monkeypatch.setattr(groupps.tasks, "TASKS", dict(groupps.tasks.TASKS))  # tasks it registers go after
    exec(compile(block, f"{page.name} block {index}", "exec"), {})
