"""The docs cannot drift from the code: quoted code is the code, and the README's line counts
are the files' real counts.

A quote is a line of a ```python block in the README, EXERCISES.md or docs/, and, in
EXERCISES.md and docs/reading_guide.md, an inline `...` span that is a Python statement with an
assignment (`go_right = v >= left_sum`). Whitespace is ignored; everything else must match.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", ROOT / "EXERCISES.md", *sorted((ROOT / "docs").glob("*.md"))]
INLINE_DOCS = [ROOT / "EXERCISES.md", ROOT / "docs" / "reading_guide.md"]
ASSIGNMENT = re.compile(r"^[\w\[\], .()*/+-]+ ([-+*/]|//)?= (?!=)")  # `x = ...`, `v -= ...`


def squeeze(text):
    return re.sub(r"\s+", "", text)


def code_lines():
    """Every line of the project's Python files, whitespace removed."""
    lines = set()
    for path in [*ROOT.glob("*.py"), *ROOT.glob("experiments/*.py"), *ROOT.glob("benchmarks/*.py")]:
        lines.update(squeeze(line) for line in path.read_text().splitlines())
    lines.discard("")
    return lines


def fenced_python(text):
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def inline_statements(text):
    spans = re.findall(r"`([^`\n]+)`", text)
    return [s for s in spans if ASSIGNMENT.match(s) and not s.startswith("python")]


def test_the_quote_finders_find_quotes():
    """The checkers themselves, on a made-up page."""
    page = (
        "Walk: `go_right = v >= left_sum`, not `v >= 0` nor `python x.py`.\n```python\na = 1\n```"
    )
    assert inline_statements(page) == ["go_right = v >= left_sum"]
    assert fenced_python(page) == ["a = 1\n"]
    assert ASSIGNMENT.match("nodes //= 2") and ASSIGNMENT.match("dq[rows, a] = 0")
    assert not ASSIGNMENT.match("v == 0")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_fenced_python_is_the_code(doc):
    code = code_lines()
    missing = [
        line.strip()
        for block in fenced_python(doc.read_text())
        for line in block.splitlines()
        if line.strip() and squeeze(line) not in code
    ]
    assert not missing, f"{doc.name} quotes lines that are not in the code: {missing}"


@pytest.mark.parametrize("doc", INLINE_DOCS, ids=lambda p: p.name)
def test_inline_statements_are_in_the_code(doc):
    code = code_lines()
    missing = [
        s
        for s in inline_statements(doc.read_text())
        if not any(squeeze(s) in line for line in code)
    ]
    assert not missing, f"{doc.name} quotes statements that no code line contains: {missing}"


def test_readme_file_table_counts_are_the_real_line_counts():
    rows = re.findall(r"^\| `([\w/.]+\.py)` \| (\d+) \|", (ROOT / "README.md").read_text(), re.M)
    assert len(rows) >= 10, f"the README's file table should list the modules; found {rows}"
    wrong = {
        name: (int(n), len((ROOT / name).read_text().splitlines()))
        for name, n in rows
        if int(n) != len((ROOT / name).read_text().splitlines())
    }
    assert not wrong, f"README file table: {{file: (says, has)}} = {wrong}"
    listed = {name for name, _ in rows}
    unlisted = sorted(p.name for p in ROOT.glob("*.py") if p.name not in listed)
    assert not unlisted, f"modules missing from the README's file table: {unlisted}"
