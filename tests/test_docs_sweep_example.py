"""The how-to on seeing sweeps (docs/seeing-sweeps.md): its commands run as written, and
``compare --markdown`` prints the table the page shows (the same methods, seeds and rollouts; every
number within 1%, as a BLAS of another machine may move a last digit); the README shows the same."""

import re
import shlex
from pathlib import Path

import pytest

from groupps.cli import main

ROOT = Path(__file__).parents[1]
PAGE = ROOT / "docs" / "seeing-sweeps.md"
README = ROOT / "README.md"
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?")


def commands(page):
    """The lines of the page's first bash block that runs groupps compare."""
    blocks = re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S)
    return next(b for b in blocks if "groupps compare" in b).replace("\\\n", " ").splitlines()


def comparison_rows(text):
    """The body rows of the first Markdown table with a P(better) column, as lists of cells."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| method |") and "P(better)" in line)
    body = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        body.append([cell.strip() for cell in line.strip("|").split(" | ")])
    return body


def test_the_pages_commands_print_the_pages_table(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for line in commands(PAGE):
        command = shlex.split(line)
        assert command[0] == "groupps" and main(command[1:]) == 0, command
    capsys.readouterr()
    assert main([*shlex.split(commands(PAGE)[-1])[1:], "--markdown"]) == 0
    shown, printed = comparison_rows(PAGE.read_text()), comparison_rows(capsys.readouterr().out)
    assert [row[:3] for row in printed] == [row[:3] for row in shown]
    for got, want in zip(printed, shown, strict=True):
        got_numbers = [float(n) for n in NUMBER.findall(" ".join(got[3:]))]
        want_numbers = [float(n) for n in NUMBER.findall(" ".join(want[3:]))]
        assert got_numbers == pytest.approx(want_numbers, rel=0.01), got[0]
    assert (tmp_path / "runs" / "groups" / "learning_curves.png").exists()


def test_the_readme_shows_the_pages_commands_and_table():
    assert commands(README)[: len(commands(PAGE))] == commands(PAGE)
    assert comparison_rows(README.read_text()) == comparison_rows(PAGE.read_text())
