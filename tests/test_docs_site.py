"""The docs site as a reader sees it: built strictly, no Sphinx role printed raw, no Type cell of the
API reference holding a parameter's description, and no code line wider than the page shows."""

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
ROLE = re.compile(r":(?:meth|attr|func|class|data|mod|obj|exc):`")
WIDEST_CODE_LINE = 100
"""Characters a code block shows without scrolling on a 1440-pixel screen (docs/stylesheets/extra.css)."""


def text_of(fragment):
    return html.unescape(re.sub(r"<[^>]+>", "", fragment)).strip()


def type_cells(page):
    """(name, type) of every row of the tables with a Type column."""
    for table in re.findall(r"<table>(.*?)</table>", page, flags=re.S):
        heads = [text_of(h) for h in re.findall(r"<th>(.*?)</th>", table)]
        if "Type" not in heads:
            continue
        for row in re.findall(r"<tr[^>]*>(.*?)</tr>", table, flags=re.S)[1:]:
            cells = [text_of(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row, flags=re.S)]
            yield cells[0], cells[heads.index("Type")]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    out = tmp_path_factory.mktemp("site")
    build = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)]
    done = subprocess.run(
        build, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    )
    assert done.returncode == 0, done.stderr
    return out


def test_no_page_prints_a_sphinx_role_raw(site):
    raw = {
        page.relative_to(site).as_posix(): ROLE.findall(text_of(page.read_text()))
        for page in site.rglob("*.html")
    }
    assert not {page: roles for page, roles in raw.items() if roles}


def test_the_api_references_type_column_holds_types_not_descriptions(site):
    cells = list(type_cells((site / "api" / "index.html").read_text()))
    assert len(cells) > 100  # the parameters and attributes of every documented object
    prose = [(name, kind) for name, kind in cells if re.search(r"[a-z]{2,} [a-z]{2,}", kind)]
    assert not prose


def test_no_code_line_of_the_docs_is_wider_than_the_page_shows():
    wide = [
        f"{page.name}: {line}"
        for page in sorted((ROOT / "docs").glob("*.md"))
        for block in re.findall(r"```\w*\n(.*?)```", page.read_text(), flags=re.S)
        for line in block.splitlines()
        if len(line) > WIDEST_CODE_LINE
    ]
    assert not wide
