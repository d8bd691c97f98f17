"""The lab's fences: where each exercise sits in the solution, and its stub.

What a student copy and the teacher's grade share (lab/copy.py, lab/grade.py, exercises.py):
the files that hold exercises (SOURCES), the sessions, what a copy holds, and the fences, a
pair of comments around each piece:

    # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
    # END EXERCISE

    exercises = all_exercises()  # {n: [(file, function, what, reference), ...]}
"""

import re
import shutil
from pathlib import Path


ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["env.py", "sumtree.py", "network.py", "agent.py", "beyond/sea.py", "beyond/colreg.py"]
START = re.compile(r"^(?P<indent>\s*)# EXERCISE (?P<n>\d+): (?P<what>.*?)(?: \((?P<ref>.*)\))?$")
END = re.compile(r"^\s*# END EXERCISE\s*$")
DEF = re.compile(r"^\s*(?:def|class) (\w+)")

# The sessions of docs/teaching.md, in teaching order: a network needs no agent, the loop on
# uniform replay needs no sum tree, and prioritized replay comes once its TD errors exist.
SESSIONS = {1: (4, 5, 6), 2: (7, 8, 9), 3: (1, 2, 3), 4: (10, 11, 12)}
# What a student copy holds, besides the top-level *.py (the paper's modules, train.py and its
# helpers, this file) and its README (STUDENT_README): what train.py needs to run (study/), the
# lab's tests and golden data. No docs: theirs are the teacher's, with links the copy lacks.
COPY = ["EXERCISES.md", "requirements.txt", "pytest.ini", ".gitignore", "lab", "study",
        "tests/conftest.py", "tests/test_exercises.py", "tests/golden.py", "tests/standins.py",
        "tests/golden", "tests/test_network.py", "tests/student.py", "tests/drivers.py",
        "tests/golden_runs.py"]  # fmt: skip
# Exercises whose files are being rewritten and do not yet keep the token rule: make warns
# about their leaks instead of refusing the copy (the rules of the road's docstrings state the
# comparisons their answer makes). Empty once they conform.
CONFORMING = set()
# Helpers that a student copy holds in another form, being an exercise's answer as they are:
# {file: (function, the function whose body replaces it in the copy)}.
COPY_FORMS = {"beyond/charts.py": ("around", "around_by_window")}
STUDENT_README = "docs/student_readme.md"  # the copy's README.md, its table cut to the copy
TEACHER_PART = "\n## For the teacher"  # where EXERCISES.md's student part ends
# What goes beyond the paper comes only with the exercise that needs it.
BEYOND = {
    10: ["beyond/__init__.py", "beyond/sea.py", "beyond/plan.py", "beyond/colreg.py"],  # a sea
    11: ["beyond/__init__.py", "beyond/charts.py", "beyond/navigate.py", "maps/generate.py"],
    12: ["beyond/__init__.py", "beyond/sea.py", "beyond/plan.py", "beyond/colreg.py"],  # COLREG
}
# A fresh copy of the teacher's repository, as grade and the mistake catalogue use it.
TEACHER = ["pytest.ini", "lab", "study", "beyond", "tests", "maps"]
EXERCISE_TESTS = "tests/test_exercises.py"  # every exercise's tests a student has
HIDDEN_TESTS = "tests/test_hidden.py"  # the teacher's: only grade runs them
COUNTS = ROOT / ".lab-counts.json"  # the teacher's test counts, kept until a test file changes
MAP_FILE = re.compile(r"maps/[\w/.-]+\.txt")
MARKER = ".student-copy"  # in a copy's root: tests written against the solution's text skip
TIMEOUT = 60  # seconds for one exercise's tests in grade; a correct piece takes about 1 s
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")


def find_exercises(text, path="?"):
    """[(n, what, reference, function, first line, last line)] of the fences in `text` (1-based
    line numbers of the two marker comments). ValueError on an unclosed or stray fence."""
    found, open_fence, context = [], None, []
    for number, line in enumerate(text.splitlines(), 1):
        d = DEF.match(line)
        if d:
            indent = len(line) - len(line.lstrip())
            context = [(i, name) for i, name in context if i < indent] + [(indent, d.group(1))]
        m = START.match(line)
        if m:
            if open_fence:
                raise ValueError(
                    f"{path}:{number}: EXERCISE inside the fence opened at line "
                    f"{open_fence[-1]}"
                )
            function = ".".join(name for _, name in context)
            open_fence = (int(m["n"]), m["what"], m["ref"] or "", function, number)
        elif END.match(line):
            if not open_fence:
                raise ValueError(f"{path}:{number}: END EXERCISE without an EXERCISE")
            found.append((*open_fence, number))
            open_fence = None
    if open_fence:
        raise ValueError(f"{path}:{open_fence[-1]}: EXERCISE {open_fence[0]} is never closed")
    return found


SHAPE = re.compile(
    r"^\s*(?:(?P<lhs>[\w, \[\].]+?)\s*[-+*/]?=[^=].*?|return .*?)\s+#\s*(?P<shape>\([^)]*\))"
)


def shape_comments(body, indent):
    """The shape comments of a fenced body, kept for the student: 'dx = ...  # (B, D)' becomes
    '# dx: (B, D)', 'return ...  # (B,)' becomes '# returns (B,)'."""
    kept = []
    for line in body:
        m = SHAPE.match(line)
        if m:
            name = f"{m['lhs'].strip()}:" if m["lhs"] else "returns"
            kept.append(f"{indent}# {name} {m['shape']}\n")
    return kept


def stub(text, only=None, path="?"):
    """`text` with the fenced bodies of the exercises in `only` (all if None) cut out."""
    lines = text.splitlines(keepends=True)
    for n, what, _, _, first, last in reversed(find_exercises(text, path)):
        if only is not None and n not in only:
            continue
        indent = START.match(lines[first - 1].rstrip("\n"))["indent"]
        message = f"Exercise {n}: {what} \N{EM DASH} run pytest -m ex{n}"
        lines[first - 1 : last] = [
            lines[first - 1],
            *shape_comments(lines[first : last - 1], indent),
            f'{indent}raise NotImplementedError("{message}")\n',
            lines[last - 1],
        ]
    return "".join(lines)


def all_exercises():
    """{n: [(file, function, what, reference), ...]} over the solution sources."""
    table = {}
    for name in SOURCES:
        path = ROOT / name
        if path.exists():  # a student copy holds beyond/sea.py only with exercise 10
            for n, what, ref, function, _, _ in find_exercises(path.read_text(), name):
                table.setdefault(n, []).append((name, function, what, ref))
    return dict(sorted(table.items()))
