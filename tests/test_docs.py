"""The docs cannot drift from the code: quoted code is the code, the README's file table lists
the top level and its folders and docs/layout.md every module, and docs/deviations.md's preset
table is train.py's preset and the defaults.

A quote is a line of a ```python block in the README, EXERCISES.md or docs/, and, in
EXERCISES.md and docs/reading_guide.md, an inline `...` span that is a Python statement with an
assignment (`go_right = v >= left_sum`). Whitespace is ignored; everything else must match.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", ROOT / "EXERCISES.md", *sorted((ROOT / "docs").glob("*.md")),
        *sorted((ROOT / "docs" / "research").glob("*.md"))]  # fmt: skip
INLINE_DOCS = [ROOT / "EXERCISES.md", ROOT / "docs" / "reading_guide.md"]
ASSIGNMENT = re.compile(r"^[\w\[\], .()*/+-]+ ([-+*/]|//)?= (?!=)")  # `x = ...`, `v -= ...`


def squeeze(text):
    return re.sub(r"\s+", "", text)


def code_lines():
    """Every line of the project's Python files, whitespace removed."""
    lines = set()
    folders = ("*.py", "study/*.py", "experiments/*.py", "benchmarks/*.py")
    for path in [p for pattern in folders for p in ROOT.glob(pattern)]:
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


def file_rows(path):
    """The files and folders that the rows of a page's tables name first: `train.py`, `beyond/`."""
    rows = re.findall(r"^\| `([\w/.]+)`(?:, `([\w/.]+)`)*", path.read_text(), re.M)
    return {name for row in rows for name in row if name}


def test_readme_file_table_lists_every_top_level_file_and_folder():
    """The README's file table has a row for each module of the top level and one for each
    folder of code (no line counts there: they would turn every code edit into a README edit)."""
    listed = file_rows(ROOT / "README.md")
    top = sorted(p.name for p in ROOT.glob("*.py"))
    folders = ["beyond/", "study/", "lab/", "experiments/", "benchmarks/", "maps/", "tests/"]
    unlisted = sorted(m for m in top + folders if m not in listed)
    assert not unlisted, f"missing from the README's file table: {unlisted}"
    gone = sorted(m for m in listed if not (ROOT / m).exists())
    assert not gone, f"the README's file table lists files that do not exist: {gone}"


def test_the_layout_lists_every_module():
    """docs/layout.md has a row for each module of both floors, of beyond/ and of the lab."""
    listed = file_rows(ROOT / "docs" / "layout.md")
    modules = [p.name for p in ROOT.glob("*.py")]
    for package in ("study", "beyond", "lab"):
        modules += [f"{package}/{p.name}" for p in (ROOT / package).glob("*.py")
                    if p.name != "__init__.py"]  # fmt: skip
    unlisted = sorted(m for m in modules if m not in listed)
    assert not unlisted, f"modules missing from docs/layout.md's file table: {unlisted}"
    gone = sorted(m for m in listed if not (ROOT / m).exists())
    assert not gone, f"docs/layout.md's file table lists files that do not exist: {gone}"


def shown(value):
    """A setting's value as the preset table writes it: (50, 20) -> '50 20', 1e-4 -> '0.0001'."""
    return " ".join(map(str, value)) if isinstance(value, tuple) else str(value)


def test_the_preset_table_is_the_preset_and_the_defaults():
    """docs/deviations.md's `--preset paper` table: one row per setting the preset sets, with the
    preset's value and the default (on a static map), both as the code has them."""
    import dataclasses

    import train
    from agent import Config
    from env import EnvConfig

    rows = re.findall(
        r"^\| `--([\w-]+)` \| ([^|]+) \| ([^|]+) \| [^|]+ \|$",
        (ROOT / "docs" / "deviations.md").read_text(),
        re.M,
    )
    table = {name.replace("-", "_"): (paper.strip(), default.strip()) for name, paper, default in rows}
    paper = train.PRESETS["paper"]
    assert set(table) == set(paper), f"rows {sorted(table)} vs the preset's {sorted(paper)}"
    defaults = {f.name: f.default for f in dataclasses.fields(Config)}  # the plain defaults
    defaults.update({f.name: f.default for f in dataclasses.fields(EnvConfig)})
    for name, (says_paper, says_default) in table.items():
        assert says_paper == shown(paper[name]), f"--{name}: table {says_paper}, preset {paper[name]}"
        assert says_default == shown(defaults[name]), f"--{name}: table {says_default}, default {defaults[name]}"


def train_commands(text, script=r"python train\.py"):
    """The `python train.py ...` commands of a page (or of another `script`): in backticks or on
    a line of a code block, up to a closing backtick or a comment; those with a shell variable
    are left out."""
    found = []
    for m in re.finditer(script + r"([^`\n]*)", text):
        words = m.group(1).split("#")[0].strip()
        if "$" not in words and "|" not in words:
            found.append(words)
    return found


def test_every_command_in_the_docs_parses():
    """A command the docs give runs with today's flags: each parses with its job's parser,
    train.py's, --compare's (study/compare.py) or the evaluation's (study/evaluate.py): a
    renamed or removed flag would fail here, not on a reader's machine."""
    import shlex

    import train
    from study import compare, evaluate

    parsers = {"run": train.build_parser(), "compare": compare.build_parser(),
               "evaluate": evaluate.build_parser()}  # fmt: skip
    bad = []
    for doc in DOCS:
        text = doc.read_text()
        commands = [("evaluate", w) for w in train_commands(text, r"python -m study\.evaluate")]
        for words in train_commands(text):
            job = "compare" if "--compare" in words.split() else "run"
            commands.append((job, words.replace("--compare", "", 1) if job == "compare" else words))
        for job, words in commands:
            try:
                parsers[job].parse_args(shlex.split(words))
            except SystemExit as e:  # --help exits 0: that is the command working
                if e.code != 0:
                    bad.append(f"{doc.name}: ({job}) {words}")
    assert not bad, "commands that no longer parse:\n" + "\n".join(bad)


def test_the_command_finder_finds_commands():
    page = "Run `python train.py --map 2 --lr 1e-3` or\n    python train.py --compare  # all\n"
    assert train_commands(page) == ["--map 2 --lr 1e-3", "--compare"]
    page = "`python -m study.evaluate --load a.npz --maps 1`"
    assert train_commands(page, r"python -m study\.evaluate") == ["--load a.npz --maps 1"]


def slug(heading):
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path):
    return {slug(h) for h in re.findall(r"^#+ (.+)$", path.read_text(), re.M)}


def links(text):
    """The relative targets of the markdown links [text](target) of a page (not web addresses),
    code spans and blocks left out."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    return [t for t in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"\w+://", t)]


def test_the_link_finder_and_the_slugs():
    assert links("see [a](docs/x.md#b-c), [w](https://e.org), `f[k](x)`") == ["docs/x.md#b-c"]
    assert slug("The edge of the map (item 31)") == "the-edge-of-the-map-item-31"
    assert slug("`--preset paper`: the paper's own setting") == "--preset-paper-the-papers-own-setting"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_link_in_the_docs_resolves(doc):
    """Each relative link of a page names a file that exists, and its #anchor a heading there."""
    bad = []
    for target in links(doc.read_text()):
        path, _, anchor = target.partition("#")
        where = (doc.parent / path).resolve() if path else doc
        if not where.exists():
            bad.append(f"{target}: no such file")
        elif anchor and where.suffix == ".md" and anchor not in anchors(where):
            bad.append(f"{target}: no heading #{anchor} in {where.name}")
    assert not bad, f"{doc.name}: " + "; ".join(bad)


def test_deviations_is_a_short_table_with_its_evidence():
    """docs/deviations.md: at most 150 lines, and every row of its table links its evidence."""
    text = (ROOT / "docs" / "deviations.md").read_text()
    assert len(text.splitlines()) <= 150
    rows = re.findall(r"^\| (\d+) \|.*\|$", text, re.M)
    assert len(rows) >= 40, f"{len(rows)} numbered rows"
    lines = [line for line in text.splitlines() if re.match(r"^\| \d+ \|", line)]
    unlinked = [line.split("|")[1].strip() for line in lines if "](" not in line.split("|")[-2]]
    assert not unlinked, f"rows without an evidence link: {unlinked}"


SCRATCH = re.compile(r"(?<![\w.])/(?:tmp|work|home|root|Users|var/folders)/")


def test_the_scratch_pattern_sees_a_scratch_path():
    for text in ("wrote /tmp/w/nav4.png", "see /home/me/x", "/work/main/README.md"):
        assert SCRATCH.search(text), text
    for text in ("results/charts/summary.json", "docs/tmp/x", "a km/tmp ratio", "maps/work/x"):
        assert not SCRATCH.search(text), text


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_no_doc_prints_a_scratch_path(doc):
    """A doc's numbers come from commands a reader can run: an absolute path of a scratch file
    (a `wrote /tmp/...` line pasted into a table) is one machine's leftover."""
    hits = [line.strip() for line in doc.read_text().splitlines() if SCRATCH.search(line)]
    assert not hits, f"{doc.name}: {hits[:3]}"
