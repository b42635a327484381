"""The README stays a front page: at most 120 lines, its two set-up commands first, and its table of
the studies generated from the summaries in benchmarks/results (scripts/study_table.py), as is the
verdict each study page opens with."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"


def study_table():
    spec = importlib.util.spec_from_file_location("study_table", ROOT / "scripts" / "study_table.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_readme_is_at_most_120_lines_and_opens_with_the_two_commands():
    lines = README.read_text().splitlines()
    assert len(lines) <= 120, len(lines)
    commands = [line for line in lines[:8] if line.startswith("python3 -m venv")]
    assert len(commands) == 2 and "groupps reproduce fig4" in commands[0] and "pytest" in commands[1]
    assert all(len(line) <= 110 for line in lines[:8])


def generated(module, path):
    text = path.read_text()
    return text[text.index(module.START) + len(module.START) : text.index(module.END)]


def test_the_studies_table_and_the_pages_verdicts_are_generated_from_the_summaries():
    module = study_table()
    assert generated(module, README) == "\n" + module.table()
    for page in module.PAGES:
        path = ROOT / "docs" / page
        assert path.read_text().split("\n", 3)[2] == module.START, f"{page} must open with its verdict"
        assert generated(module, path) == "\n" + module.verdict(page), page


def test_the_verdict_follows_welch_p_and_the_direction():
    module = study_table()
    a = module.Result("t", "groups", "four", "default", 10, 1.0, 0.1)
    b = module.Result("t", "cmaes", "none", "mirrored", 10, 2.0, 0.1)
    assert module.welch_p(a, b) < 1e-10 and module.welch_p(a, a) == 1.0
    assert module.profiles_in("fig4-cmaes-mirrored-sepcma-mirrored-vkdcma-mirrored-summary") == {
        "cmaes": "mirrored", "sepcma": "mirrored", "vkdcma": "mirrored",
    }  # fmt: skip
    assert module.profiles_in("valley-36-groups-progress-pepper-progress-summary") == {
        "groups": "progress", "pepper": "progress",
    }  # fmt: skip
