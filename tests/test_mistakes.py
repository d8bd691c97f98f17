"""Every classic mistake of tests/mistakes.py is caught by its exercise's tests, with a message.

For each mistake: a fresh copy of the teacher's repository (exercises.teacher_copy), the
mistake pasted into that exercise's fenced body, and `pytest -m exN` run in the copy. It must
fail, on an assertion whose message says in words what was expected. The mutation score
(caught / catalogued) is printed at the end of the run (tests/conftest.py).
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

import exercises
from mistakes import MISTAKES, PLANNER_MUTANTS

pytestmark = [
    pytest.mark.slow,  # 74 mistakes, one pytest run each
    pytest.mark.skipif(
        (exercises.ROOT / exercises.MARKER).exists(),
        reason="a student copy: the catalogue patches the solution's text, not the student's",
    ),
]


EXERCISE_TESTS = "tests/test_exercises.py"  # every exercise test is there (checked below)


def apply_mistake(path, n, old, new):
    """Replace `old` by `new` inside exercise n's fenced body(ies) of the file at `path`."""
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    changed = 0
    for number, _, _, _, first, last in reversed(exercises.find_exercises(text, path.name)):
        if number != n:
            continue
        body = "".join(lines[first : last - 1])
        changed += body.count(old)
        lines[first : last - 1] = [body.replace(old, new)]
    assert changed, f"{old!r} is not in exercise {n}'s fence of {path.name}: the catalogue is stale"
    path.write_text("".join(lines))


@pytest.mark.parametrize(
    "n, file, old, new, what", MISTAKES, ids=[f"ex{m[0]}-{i}" for i, m in enumerate(MISTAKES)]
)
def test_mistake_is_caught(tmp_path, n, file, old, new, what):
    copy = exercises.teacher_copy(tmp_path / "lab")  # the full solution and every test
    apply_mistake(copy / file, n, old, new)
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", EXERCISE_TESTS, exercises.HIDDEN_TESTS, "-m", f"ex{n}",
         "-q", "-x"]
        + ["-p", "no:cacheprovider"],
        cwd=copy,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1, (
        f"exercise {n} with the mistake '{what}' should fail its tests (status 1), got status "
        f"{proc.returncode}:\n{proc.stdout[-1500:]}"
    )
    message = exercises.first_failure(proc.stdout)
    assert message.startswith("AssertionError: ") and len(message.split()) >= 5, (
        f"exercise {n} with the mistake '{what}' fails, but not with a message a student can act "
        f"on (an assertion saying what was expected):\n{proc.stdout[-1500:]}"
    )


@pytest.mark.parametrize(
    "file, old, new, what", PLANNER_MUTANTS, ids=[f"planner-{i}" for i in range(len(PLANNER_MUTANTS))]
)
def test_planner_mutant_is_caught(tmp_path, file, old, new, what):
    """A wrong planner or a wrong rule of the sea fails the sea's and the planner's tests."""
    copy = exercises.teacher_copy(tmp_path / "lab")
    text = (copy / file).read_text()
    assert text.count(old) == 1, f"{old!r} is not once in {file}: the mutant list is stale"
    (copy / file).write_text(text.replace(old, new))
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "tests/test_plan.py", "tests/test_sea.py", "-q", "-x",
         "-p", "no:cacheprovider"],
        cwd=copy, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 1, (
        f"the mutant '{what}' should fail tests/test_plan.py or tests/test_sea.py (status 1), got "
        f"status {proc.returncode}:\n{proc.stdout[-1500:]}"
    )


def test_catalogue_has_three_mistakes_per_exercise():
    counts = {n: sum(m[0] == n for m in MISTAKES) for n in exercises.all_exercises()}
    assert min(counts.values()) >= 3, counts


def test_every_exercise_test_is_in_the_file_the_catalogue_runs():
    """pytest -m exN is the mechanism; the catalogue runs only the marked tests of
    EXERCISE_TESTS and of the hidden tests grade runs, which is the same set as grade's as long
    as no other file marks a test exN."""
    others = [
        path.name
        for path in sorted((exercises.ROOT / "tests").glob("test_*.py"))
        if path.name not in (Path(EXERCISE_TESTS).name, Path(exercises.HIDDEN_TESTS).name)
        and re.search(r"@pytest\.mark\.ex\d", path.read_text())
    ]
    assert not others, f"{others} mark exercise tests: run them in test_mistake_is_caught too"


def test_the_docs_count_the_catalogue():
    """The README and the teaching plan count the catalogue right (the student's EXERCISES.md
    leaves it to the teacher)."""
    readme = (exercises.ROOT / "README.md").read_text()
    lab = (exercises.ROOT / "docs" / "teaching.md").read_text()
    assert f"the {len(MISTAKES)} classic mistakes" in readme, "README.md miscounts the catalogue"
    named = re.search(r"catalogue of classic mistakes \(`tests/mistakes.py`: (.*?), and (\d+) more\)",
                      " ".join(lab.split()))  # fmt: skip
    assert named, "docs/teaching.md no longer says how many classic mistakes there are"
    count = len(named[1].split(", ")) + int(named[2])
    assert count == len(
        MISTAKES
    ), f"docs/teaching.md counts {count} mistakes, the catalogue has {len(MISTAKES)}"
