"""The code stays readable: no function in src/ over 60 lines without a comment saying why."""

import ast
from pathlib import Path

SRC = Path(__file__).parents[1] / "src" / "groupps"
LONGEST = 60


def test_no_function_is_over_60_lines_without_a_comment_saying_why():
    long = []
    for path in sorted(SRC.rglob("*.py")):
        lines = path.read_text().splitlines()
        for node in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                span = lines[node.lineno - 1 : node.end_lineno]
                if len(span) > LONGEST and not any("over 60 lines" in line for line in span):
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({len(span)} lines)")
    assert not long
