"""The lab: a student copy without the answers, the exercises, a student's check, a teacher's grade.

`make` writes a copy of the repo with the core pieces cut out; `grade` grades a class with the
teacher's own tests, hidden ones included.

    python exercises.py list                # the exercises, in order, with file, function, paper
    python exercises.py make ../lab1 --session 1   # session 1's copy (docs/teaching.md)
    python exercises.py make ../lab         # a student copy: every exercise to do
    python exercises.py check ../lab1       # a student: the copy's own tests, one line each
    python exercises.py grade subs/* --session 1 --csv grades.csv --feedback notes/

In the solution code each piece is fenced by a pair of comments:

    # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
    ...the solution...
    # END EXERCISE

`make` replaces every fenced body by `raise NotImplementedError("Exercise N: ... — run pytest
-m exN")`, keeping the signature, the docstring and the shape comments of the body, so the copy
imports cleanly and only a call of an unfinished piece fails. A session's copy (SESSIONS) holds
the solutions of the sessions before it and stubs for that session and every later one. The
copy is lean (COPY): the paper's modules, what `train.py` needs, the exercises' tests and golden
data, the maps its EXERCISES.md uses, a README for the student; beyond/ (the sea, many charts)
only with the exercise that needs it. `make` refuses to finish a copy in which any expression of
an exercise to do still shows, by its tokens (tests/lab_leaks.py).

`grade` trusts nothing of a submission but its exercise source files: it copies those into a
fresh copy of the teacher's repository and runs the teacher's tests there (tests/test_hidden.py
among them, which no copy holds), each exercise within a time limit, all in one pytest run. It runs the students' code: grade untrusted submissions in a container or a
throwaway account.
"""

import settings  # noqa: F401  first: an older Python stops here with one line

import argparse
import csv
import functools
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent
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
COPY = ["EXERCISES.md", "requirements.txt", "pytest.ini", ".gitignore", "study",
        "tests/conftest.py", "tests/test_exercises.py", "tests/golden.py", "tests/standins.py",
        "tests/golden", "tests/test_network.py"]  # fmt: skip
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
TEACHER = ["pytest.ini", "study", "beyond", "tests", "maps"]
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


# ------------------------------------------------------------------------- the student copy
def _copy(item, target):
    target.parent.mkdir(parents=True, exist_ok=True)
    if item.is_dir():
        shutil.copytree(item, target, ignore=IGNORE, dirs_exist_ok=True)
    elif item.exists():
        shutil.copy2(item, target)


def copy_items(todo, shown=None):
    """The paths (relative to ROOT) a student copy with exercises `todo` to do holds; beyond/
    comes only with an exercise of `shown` (the copy's own, default `todo`) that needs it."""
    shown = todo if shown is None else shown
    items = [p.name for p in sorted(ROOT.glob("*.py"))] + COPY
    for n, parts in BEYOND.items():
        items += [p for p in parts if n in shown and p not in items]
    maps = sorted(set(MAP_FILE.findall(student_exercises(shown))))
    return items + [m for m in maps if (ROOT / m).exists()]


def sections(text):
    """[(title, text)] of a Markdown text cut at its '## ' headings; the first title is ''."""
    parts = re.split(r"(?m)^(?=## )", text)
    return [(p.splitlines()[0] if p.startswith("## ") else "", p) for p in parts]


def student_exercises(shown):
    """EXERCISES.md's student part, for a copy with the exercises `shown`: the opening, their
    sections, and the lessons whose maps such a copy holds (a sea's only with exercise 10)."""
    text = (ROOT / "EXERCISES.md").read_text().split(TEACHER_PART)[0]
    kept = []
    for title, part in sections(text):
        m = re.match(r"## Exercise (\d+):", title)
        if m and int(m.group(1)) not in shown:
            continue
        if title.startswith("## What to observe") and not shown & ({10} if "maps/seas/" in part
                                                                  else {7, 8, 9}):
            continue  # a lesson comes with the session whose copy first runs it
        kept.append(part)
    return "".join(kept).rstrip() + "\n"


def student_readme(shown, session):
    """The copy's README.md: docs/student_readme.md with its rows of exercises cut to `shown`."""
    lines = (ROOT / STUDENT_README).read_text().splitlines(keepends=True)
    lines = [x for x in lines if not (m := re.match(r"\| (\d+) \|", x)) or int(m[1]) in shown]
    which = f"session {session}: exercises " if session else "exercises "
    return "".join(lines).replace("{exercises}", which + ", ".join(map(str, sorted(shown))))


def other_form(text, helper, form):
    """`text` with the top-level function `helper` taken out and `form` renamed to it."""
    blocks = re.split(r"(?m)^(?=def |class |\S)", text)
    kept = [x for x in blocks if not x.startswith(f"def {helper}(")]
    assert len(kept) == len(blocks) - 1, f"no function {helper} to take out"
    return re.sub(rf"(?m)^def {form}\(", f"def {helper}(", "".join(kept))


def plan(only=None, session=None):
    """(todo, shown): the exercises a copy stubs and the ones it is for. A session's copy stubs
    its own exercises and every later session's; --only stubs just those given."""
    known = all_exercises()
    if session is not None:
        if session not in SESSIONS:
            raise ValueError(f"no session {session}; there are {sorted(SESSIONS)}")
        later = [n for k, ns in SESSIONS.items() if k >= session for n in ns]
        return set(later) & set(known), set(SESSIONS[session])
    if only is not None and not set(only) <= set(known):
        raise ValueError(f"no exercise {sorted(set(only) - set(known))}; there are {sorted(known)}")
    todo = set(known if only is None else only)
    return todo, todo


def make(dest, only=None, session=None):
    """Write the student copy into `dest` (which must not exist or be empty); ValueError if the
    copy would show an expression of an exercise to do (leaks)."""
    dest = Path(dest)
    if (ROOT / MARKER).exists():
        raise ValueError("this is a student copy: make copies from the teacher's repository")
    if only is not None and session is not None:
        raise ValueError("give --only or --session, not both")
    if dest.exists() and any(dest.iterdir()):
        raise ValueError(f"{dest} exists and is not empty; give a new directory")
    if dest.resolve() == ROOT or ROOT in dest.resolve().parents:
        raise ValueError(f"{dest} is inside the solution repo; give a directory outside it")
    todo, shown = plan(only, session)
    dest.mkdir(parents=True, exist_ok=True)
    for name in copy_items(todo, shown):
        _copy(ROOT / name, dest / name)
    for name in SOURCES:
        if (dest / name).exists():
            (dest / name).write_text(stub((ROOT / name).read_text(), todo, name))
    for name, (helper, form) in COPY_FORMS.items():
        if (dest / name).exists():
            (dest / name).write_text(other_form((dest / name).read_text(), helper, form))
    (dest / "EXERCISES.md").write_text(student_exercises(shown))
    (dest / "README.md").write_text(student_readme(shown, session))
    (dest / MARKER).write_text(f"exercises: {' '.join(map(str, sorted(shown)))}\n")
    found = leaks(dest, todo)
    pending = [x for x in found if x[0] in CONFORMING]
    if pending:
        print(f"warning: exercise {sorted({n for n, _, _ in pending})} still shows "
              f"{len(pending)} expression(s) of its answer in the copy, e.g. "
              f"{pending[0][1]}: {pending[0][2]!r}", file=sys.stderr)  # fmt: skip
    found = [x for x in found if x[0] not in CONFORMING]
    if found:
        where = "; ".join(f"{f}: {unit!r} (exercise {n})" for n, f, unit in found[:3])
        raise ValueError(f"the copy in {dest} shows {len(found)} solution expression(s): {where}")
    return dest


def leaks(dest, todo=None):
    """[(n, file, expression)]: each expression of an exercise in `todo` (all if None) that a
    text file in `dest` shows, by its tokens (tests/lab_leaks.py says the rule)."""
    sys.path.insert(0, str(ROOT / "tests"))
    import lab_leaks  # the teacher's: a copy has no tests/lab_leaks.py, and needs none

    return lab_leaks.leaks(dest, _answer_units(None if todo is None else frozenset(todo)))


@functools.lru_cache(maxsize=None)
def _answer_units(todo):
    """The leak rule's units of the exercises in `todo`, read once per process."""
    sys.path.insert(0, str(ROOT / "tests"))
    import lab_leaks

    return lab_leaks.answer_units(ROOT, SOURCES, find_exercises, todo)


# ------------------------------------------------------------------------- checking a copy
def first_failure(output):
    """The first failure's message in pytest's output ('E   AssertionError: ...'), or ''."""
    m = re.search(r"^E\s+(\w*Error|Failed): (.+)$", output, flags=re.M)
    return f"{m.group(1)}: {m.group(2).strip()}" if m else ""


def child_env():
    """The environment a copy's code runs in: this one's without its PYTHON* variables (no
    PYTHONPATH or PYTHONSTARTUP reaching past the copy), no bytecode written, one BLAS thread."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(PYTHONDONTWRITEBYTECODE="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return env


def pytest_exercise(n, cwd, timeout=None, expected=None):
    """Run exercise n's tests in `cwd`: (passed, message). passed only if they all passed and,
    given `expected`, that many of them ran; message: the first failure, or 'timed out after
    N s'."""
    command = [sys.executable, "-m", "pytest", EXERCISE_TESTS, "-m", f"ex{n}", "-q", "-x",
               "-p", "no:cacheprovider"]  # fmt: skip
    proc = subprocess.Popen(command, cwd=cwd, env=child_env(), stdout=subprocess.PIPE, text=True,
                            stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole group: a test may have started others
        proc.communicate()
        return False, f"timed out after {timeout} s"
    ran = re.search(r"^(\d+) passed", _last_line(out))
    passed = proc.returncode == 0 and ran is not None
    if passed and expected is not None and int(ran.group(1)) != expected:
        return False, f"{ran.group(1)} of the teacher's {expected} tests ran"
    return passed, "" if passed else (first_failure(out) or _last_line(out))


def _last_line(output):
    lines = [x for x in output.strip().splitlines() if x.strip()]
    return lines[-1].strip() if lines else "no output"


def copy_exercises(dest):
    """The exercises a copy is for (written by make into its MARKER), else every one."""
    marker = Path(dest) / MARKER
    m = re.search(r"^exercises:(.*)$", marker.read_text(), re.M) if marker.is_file() else None
    return [int(x) for x in m.group(1).split()] if m else list(all_exercises())


def check(dest):
    """Run the tests of each exercise the copy at `dest` is for, the copy's own tests:
    [(n, passed, first failure message)]."""
    return [(n, *pytest_exercise(n, dest)) for n in copy_exercises(dest)]


# ------------------------------------------------------------------------- grading a class
def teacher_copy(dest):
    """A fresh copy of the teacher's repository in `dest` (the solution, every test and golden
    file, the maps): where grade puts a submission's source files, and the mistake catalogue
    its mistakes."""
    dest = Path(dest)
    for item in sorted(ROOT.glob("*.py")) + [ROOT / name for name in TEACHER]:
        _copy(item, dest / item.name)
    return dest


def submitted(folder, name):
    """The student's version of the source `name` in `folder` (as in a copy, or all in one
    folder), or None."""
    for path in (Path(folder) / name, Path(folder) / Path(name).name):
        if path.is_file():
            return path
    return None


def grading_run(cwd, numbers, timeout, results, collect=False):
    """pytest on the teacher's tests of exercises `numbers` in `cwd`, with the grading plugin
    (tests/lab_grading.py) writing {n: {tests, passed, failed}} to `results`; returns them,
    with the exercises it never finished marked as timed out."""
    command = [sys.executable, "-m", "pytest", EXERCISE_TESTS, HIDDEN_TESTS, "-q", "-p",
               "lab_grading", "-p", "no:cacheprovider", "-m",
               " or ".join(f"ex{n}" for n in numbers)] + (["--collect-only"] if collect else [])
    env = child_env()
    env.update(PYTHONPATH=str(Path(cwd) / "tests"), LAB_TIMEOUT=str(timeout),
               LAB_RESULTS=str(results))  # fmt: skip
    proc = subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.PIPE, text=True,
                            stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout * len(numbers) + 60)
    except subprocess.TimeoutExpired:  # a loop the alarm cannot stop (inside NumPy's C code)
        os.killpg(proc.pid, signal.SIGKILL)  # the whole group: a test may have started others
        out, _ = proc.communicate()
    try:
        found = {int(n): r for n, r in json.loads(Path(results).read_text()).items()}
    except (OSError, ValueError):
        found = {}
    if not found and proc.returncode:
        raise RuntimeError(f"the teacher's tests did not run: {_last_line(out)}")
    for n in numbers:
        r = found.setdefault(n, {"tests": 0, "passed": 0, "failed": None})
        if not collect and not r["failed"] and r["passed"] < r["tests"]:
            r["failed"] = f"timed out after {timeout} s"  # killed before its tests ended
    return found


def expected_counts():
    """{n: number of the teacher's tests of exercise n} (a submission passes an exercise only if
    every one of them passed): counted once, kept in COUNTS until a test file changes."""
    files = sorted((ROOT / "tests").rglob("*.py")) + [ROOT / "pytest.ini"]
    key = hashlib.sha256(b"".join(p.read_bytes() for p in files)).hexdigest()
    try:
        kept = json.loads(COUNTS.read_text())
        if kept["key"] == key:
            return {int(n): c for n, c in kept["counts"].items()}
    except (OSError, ValueError, KeyError):
        pass
    with tempfile.TemporaryDirectory(prefix="count-") as tmp:
        found = grading_run(ROOT, list(all_exercises()), TIMEOUT, Path(tmp) / "r.json", True)
    counts = {n: r["tests"] for n, r in sorted(found.items())}
    tmp = COUNTS.with_suffix(".tmp")
    tmp.write_text(json.dumps({"key": key, "counts": counts}))
    os.replace(tmp, COUNTS)
    return counts


IMPORTS = """import importlib, json, os, sys, traceback
out = {}
for name in sys.argv[1:]:
    try:
        importlib.import_module(name.removesuffix(".py").replace("/", "."))
    except BaseException as e:
        here = os.getcwd() + os.sep
        frames = [(f.filename, f.lineno) for f in traceback.extract_tb(e.__traceback__)]
        if isinstance(e, SyntaxError) and e.filename:
            frames.append((e.filename, e.lineno))
        mine = [(f[len(here):], n) for f, n in frames if f.startswith(here)]
        where = mine[-1] if mine else (name, None)
        out[name] = [where[0], where[1], f"{type(e).__name__}: {e}"]
print(json.dumps(out))
"""


def broken_files(work, timeout):
    """{source: one-line reason} for each exercise file in `work` that does not import, naming
    its file and line; the file that breaks is blamed, not the ones that import it."""
    proc = subprocess.run([sys.executable, "-c", IMPORTS, *SOURCES], cwd=work, env=child_env(),
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip
    try:
        failed = json.loads(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return {name: f"does not import: {_last_line(proc.stderr)}" for name in SOURCES}
    broken = {}
    for name, (file, line, error) in failed.items():
        culprit = file if file in SOURCES else name
        broken[culprit] = f"{file}:{line}: does not import: {error}" if line else (
            f"{name} does not import: {error}")  # fmt: skip
    return broken


def grade_one(folder, counts, timeout=TIMEOUT, numbers=None):
    """(problem, {n: (passed, message)}): the teacher's tests of exercises `numbers` (all if
    None) run on the exercise source files of `folder` alone; problem is a one-line reason when
    nothing could be graded. A file that does not import fails the exercises in it only."""
    folder = Path(folder)
    numbers = list(counts) if numbers is None else list(numbers)
    if not folder.is_dir():
        return f"not a folder: {folder}", {}
    found = {name: submitted(folder, name) for name in SOURCES}
    if not any(found.values()):
        return f"no exercise file ({', '.join(SOURCES)}) in {folder}", {}
    places = all_exercises()
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        work = teacher_copy(Path(tmp) / "repo")
        for name, path in found.items():
            text = path.read_bytes() if path else stub((ROOT / name).read_text()).encode()
            (work / name).write_bytes(text)  # a file not submitted: its exercises to do
        problems = {}
        for _ in SOURCES:  # a stub in place of each broken file, until every file imports
            try:
                broken = broken_files(work, timeout)
            except subprocess.TimeoutExpired:
                return f"does not import: timed out after {timeout} s", {}
            if not broken or set(broken) <= set(problems):
                break
            for name, reason in broken.items():
                problems[name] = reason
                (work / name).write_text(stub((ROOT / name).read_text(), path=name))
        runs = grading_run(work, numbers, timeout, Path(tmp) / "results.json")
    results = {}
    for n in numbers:
        files = {f for f, _, _, _ in places[n]}
        blame = [problems[f] for f in sorted(files) if f in problems]
        r = runs[n]
        if blame:
            results[n] = (False, blame[0])
        elif r["failed"]:
            results[n] = (False, r["failed"])
        elif r["passed"] != counts[n]:
            results[n] = (False, f"{r['passed']} of the teacher's {counts[n]} tests passed")
        else:
            results[n] = (True, "")
    return None, results


def grade(folders, timeout=TIMEOUT, jobs=None, numbers=None):
    """[(folder, problem, results)] for every submission folder, graded in parallel."""
    counts = expected_counts()
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        graded = list(pool.map(lambda f: grade_one(f, counts, timeout, numbers), folders))
    return [(folder, *g) for folder, g in zip(folders, graded)]


def grade_lines(graded):
    """One line per submission and exercise (a failure's first line), then the total."""
    for folder, problem, results in graded:
        if problem:
            yield f"{folder}: {problem}"
            continue
        for n, (passed, message) in results.items():
            first = message.splitlines()[0] if message else ""
            yield f"{folder}: exercise {n}: " + ("passed" if passed else f"FAILED  {first}")
        done = sum(p for p, _ in results.values())
        yield f"{folder}: {done}/{len(results)} exercises pass"


def feedback(folder, problem, results):
    """What is sent back to the student of `folder`: every exercise's result and the whole
    first failure of each that failed."""
    lines = [f"Grade of {folder}", ""]
    if problem:
        return "\n".join(lines + [problem, ""])
    for n, (passed, message) in results.items():
        lines += [f"Exercise {n}: " + ("passed" if passed else "FAILED")]
        lines += [f"    {x}" for x in message.splitlines()] + [""] * (not passed)
    done = sum(p for p, _ in results.values())
    lines += ["", f"{done}/{len(results)} exercises pass. The grade ran the teacher's tests, "
              "some of which your copy does not hold.", ""]  # fmt: skip
    return "\n".join(lines)


def write_feedback(graded, folder):
    """One text file per submission in `folder`, named after the submission."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    used = set()
    for sub, problem, results in graded:
        name = Path(sub).name or "submission"
        while name in used:
            name += "_"
        used.add(name)
        (folder / f"{name}.txt").write_text(feedback(sub, problem, results))


def write_csv(graded, path, numbers=None):
    """One row per submission: a column per exercise (passed, failed, or empty for a problem)
    and one with its whole first failure, the number passed, the problem."""
    numbers = list(all_exercises()) if numbers is None else list(numbers)
    tmp = Path(f"{path}.tmp")
    with open(tmp, "w", newline="") as f:
        out = csv.writer(f)
        head = [c for n in numbers for c in (f"ex{n}", f"ex{n} message")]
        out.writerow(["submission", *head, "passed", "problem"])
        for folder, problem, results in graded:
            cells = []
            for n in numbers:
                passed, message = results.get(n, (None, ""))
                cells += ["" if passed is None else "passed" if passed else "failed", message]
            out.writerow([folder, *cells, sum(p for p, _ in results.values()), problem or ""])
    os.replace(tmp, path)


# ------------------------------------------------------------------------- the command line
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="print the exercises in order")
    m = sub.add_parser("make", help="write a student copy of the repo")
    m.add_argument("dir", help="new directory for the student copy")
    which = m.add_mutually_exclusive_group()
    which.add_argument("--session", type=int, metavar="N", help="the copy for session N of "
                       "docs/teaching.md: earlier sessions solved, this one and later ones to do")
    which.add_argument("--only", type=int, nargs="+", metavar="N", help="cut out only these "
                       "exercises (the others stay solved: not a copy to hand out by session)")
    c = sub.add_parser("check", help="a student's check: run the copy's own tests of each "
                       "exercise (a teacher grades with grade, which trusts only its own)")
    c.add_argument("dir", nargs="?", default=".", help="the student copy (default: here)")
    g = sub.add_parser("grade", help="a teacher's grading: each submission's exercise files "
                       "run against the teacher's own tests (runs the students' code)")  # fmt: skip
    g.add_argument("dirs", nargs="+", metavar="DIR", help="submissions: student copies, or "
                   "folders holding the student's exercise files")  # fmt: skip
    graded = g.add_mutually_exclusive_group()
    graded.add_argument("--session", type=int, metavar="N", help="grade session N's exercises")
    graded.add_argument("--only", type=int, nargs="+", metavar="N", help="grade these exercises")
    g.add_argument("--csv", metavar="FILE", help="write one row per submission here")
    g.add_argument("--feedback", metavar="DIR", help="write one file per submission here")
    g.add_argument("--timeout", type=int, default=TIMEOUT,
                   help=f"seconds for one exercise's tests (default {TIMEOUT})")
    g.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="submissions graded at once (default: the CPUs)")
    args = p.parse_args(argv)
    if args.command == "check":
        if not (Path(args.dir) / "pytest.ini").is_file():
            p.exit(2, f"{p.prog}: error: {args.dir} is not a copy of this repository\n")
        results = check(args.dir)
        for n, passed, message in results:
            print(f"exercise {n}: " + ("passed" if passed else f"FAILED  {message}"[:200]))
        done = sum(passed for _, passed, _ in results)
        print(f"{done}/{len(results)} exercises pass")
        print("(these are your copy's tests; the grade also runs tests of the teacher's that "
              "the copy does not hold)")
        return 0 if done == len(results) else 1
    if args.command == "grade":
        if (ROOT / MARKER).exists():
            p.exit(2, f"{p.prog}: error: grade runs in the teacher's repository, not in a "
                   "student copy (whose tests are the student's)\n")  # fmt: skip
        if args.timeout < 1 or args.jobs < 1:
            p.exit(2, f"{p.prog}: error: --timeout and --jobs must be at least 1\n")
        try:
            given = args.only is not None or args.session is not None
            numbers = sorted(plan(args.only, args.session)[1]) if given else list(all_exercises())
        except ValueError as e:
            p.exit(2, f"{p.prog}: error: {e}\n")
        graded = grade(args.dirs, args.timeout, args.jobs, numbers)
        for line in grade_lines(graded):
            print(line)
        if args.csv:
            write_csv(graded, args.csv, numbers)
            print(f"wrote {args.csv}")
        if args.feedback:
            write_feedback(graded, args.feedback)
            print(f"wrote {len(graded)} feedback files to {args.feedback}")
        return 0
    if args.command == "list":
        for n, places in all_exercises().items():
            _, _, what, ref = places[0]
            session = next(k for k, ns in SESSIONS.items() if n in ns)
            print(f"Exercise {n}: {what}  [{ref}]  pytest -m ex{n}  (session {session})")
            for file, function, _, _ in places:
                print(f"    {file}: {function}")
        return 0
    try:
        dest = make(args.dir, args.only, args.session)
    except (ValueError, OSError) as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    todo, shown = plan(args.only, args.session)
    rest = sorted(todo - shown)
    print(f"wrote a student copy to {dest} with exercises {sorted(shown)} to do"
          + (f" (and {rest} stubbed, for later sessions)" if rest else "")
          + "; start with README.md")  # fmt: skip
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # the reader of stdout has gone (| head): end quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        sys.exit(141)  # 128 + SIGPIPE, what a shell reports for a tool stopped that way
