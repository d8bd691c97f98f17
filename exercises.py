"""The lab: a student copy without the answers, the exercises, a student's check, a teacher's grade.

`make` writes a copy of the repo with the core pieces cut out; `grade` grades a class with the
teacher's own tests.

    python exercises.py list                # the exercises, in order, with file, function, paper
    python exercises.py make ../lab         # a student copy: every exercise to do
    python exercises.py make ../lab --only 3 5   # only exercises 3 and 5 cut out
    python exercises.py check ../lab        # a student: the copy's own tests, one line each
    python exercises.py grade subs/* --csv grades.csv   # a teacher: the teacher's tests

In the solution code each piece is fenced by a pair of comments:

    # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
    ...the solution...
    # END EXERCISE

`make` replaces every fenced body by `raise NotImplementedError("Exercise N: ... — run pytest
-m exN")`, keeping the signature, the docstring and the shape comments of the body, so the copy
imports cleanly and only a call of an unfinished piece fails. The copy is lean (COPY): the
paper's modules, what `train.py` needs, the exercises' tests and golden data, the maps that
EXERCISES.md uses; beyond/ (the sea, many charts) only with the exercise that needs it. `make`
refuses to finish a copy in which any line of a solution still shows (`leaks`).

`grade` trusts nothing of a submission but its exercise source files: it copies those into a
fresh copy of the teacher's repository and runs the teacher's tests there, each exercise within
a time limit. It runs the students' code: grade untrusted submissions in a container or a
throwaway account.
"""

import settings  # noqa: F401  first: an older Python stops here with one line

import argparse
import csv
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

# What a student copy holds, besides the top-level *.py (the paper's modules, train.py and its
# helpers, this file): what train.py needs to run (study/), the lab's tests and golden data.
COPY = ["EXERCISES.md", "requirements.txt", "pytest.ini", ".gitignore", "study",
        "docs/reading_guide.md", "docs/deviations.md", "tests/conftest.py",
        "tests/test_exercises.py", "tests/golden.py", "tests/standins.py", "tests/golden",
        "tests/test_network.py"]  # fmt: skip
# What goes beyond the paper comes only with the exercise that needs it.
BEYOND = {
    10: ["beyond/__init__.py", "beyond/sea.py", "beyond/plan.py", "beyond/colreg.py"],  # a sea
    11: ["beyond/__init__.py", "beyond/charts.py", "beyond/navigate.py", "maps/generate.py"],
    12: ["beyond/__init__.py", "beyond/sea.py", "beyond/plan.py", "beyond/colreg.py"],  # COLREG
}
# A fresh copy of the teacher's repository, as grade and the mistake catalogue use it.
TEACHER = ["pytest.ini", "study", "beyond", "tests", "maps"]
EXERCISE_TESTS = "tests/test_exercises.py"  # every exercise's tests are there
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


def copy_items(todo):
    """The paths (relative to ROOT) a student copy with exercises `todo` to do holds."""
    items = [p.name for p in sorted(ROOT.glob("*.py"))] + COPY
    for n, parts in BEYOND.items():
        items += [p for p in parts if n in todo and p not in items]
    maps = sorted(set(MAP_FILE.findall((ROOT / "EXERCISES.md").read_text())))
    maps = [m for m in maps if (ROOT / m).exists() and (todo & {10, 12} or "/seas/" not in m)]
    return items + maps


def make(dest, only=None):
    """Write the student copy into `dest` (which must not exist or be empty); ValueError if the
    copy would show a line of a solution (`leaks`)."""
    dest = Path(dest)
    if (ROOT / MARKER).exists():
        raise ValueError("this is a student copy: make copies from the teacher's repository")
    if dest.exists() and any(dest.iterdir()):
        raise ValueError(f"{dest} exists and is not empty; give a new directory")
    if dest.resolve() == ROOT or ROOT in dest.resolve().parents:
        raise ValueError(f"{dest} is inside the solution repo; give a directory outside it")
    known = all_exercises()
    if only is not None and not set(only) <= set(known):
        raise ValueError(f"no exercise {sorted(set(only) - set(known))}; there are {sorted(known)}")
    todo = set(known if only is None else only)
    dest.mkdir(parents=True, exist_ok=True)
    for name in copy_items(todo):
        _copy(ROOT / name, dest / name)
    for name in SOURCES:
        if (dest / name).exists():
            (dest / name).write_text(stub((ROOT / name).read_text(), todo, name))
    (dest / MARKER).write_text("a student copy written by exercises.py make\n")
    found = leaks(dest, todo)
    if found:
        where = "; ".join(f"{f}: {line!r} (exercise {n})" for n, f, line in found[:3])
        raise ValueError(f"the copy in {dest} shows {len(found)} solution line(s): {where}")
    return dest


def squeeze(line):
    """A code line without its comment and without spaces: how a leak is recognised."""
    return re.sub(r"\s+", "", line.split("#", 1)[0])


def solution_lines(todo=None):
    """{n: [squeezed line]}: the code lines of every fenced body of the exercises in `todo`
    (all if None) that are 12 or more characters long once squeezed, and that the solution's
    modules show nowhere else (outside those fences a line is scaffolding, or an exercise not
    to do, and no answer)."""
    inside, outside = {}, set()
    for name in SOURCES:
        lines = (ROOT / name).read_text().splitlines()
        cut = set()
        for n, _, _, _, first, last in find_exercises("\n".join(lines), name):
            if todo is None or n in todo:
                cut |= set(range(first, last - 1))
                inside.setdefault(n, set()).update(squeeze(x) for x in lines[first : last - 1])
        outside |= {squeeze(x) for i, x in enumerate(lines) if i not in cut}
    return {n: sorted(x for x in v if len(x) >= 12 and x not in outside) for n, v in inside.items()}


def leaks(dest, todo=None):
    """[(n, file, line)]: each solution line of an exercise in `todo` (solution_lines) that some
    text file in `dest` shows, as a line, inside a string or a Markdown code span (a file is
    read squeezed, so that neither spaces nor line breaks hide a line)."""
    lines = solution_lines(todo)
    found = []
    for path in sorted(Path(dest).rglob("*")):
        try:
            text = re.sub(r"\s+", "", path.read_text()) if path.is_file() else ""
        except UnicodeDecodeError:
            continue  # the golden data: numbers, not code
        rel = path.relative_to(dest).as_posix()
        found += [(n, rel, x) for n, xs in lines.items() for x in xs if x in text]
    return found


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


def check(dest):
    """Run each exercise's tests in the copy at `dest`, the copy's own tests:
    [(n, passed, first failure message)]."""
    return [(n, *pytest_exercise(n, dest)) for n in all_exercises()]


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


def expected_counts():
    """{n: number of tests of exercise n} in the teacher's repository (a submission passes an
    exercise only if every one of them ran)."""
    counts = {}
    for n in all_exercises():
        out = subprocess.run([sys.executable, "-m", "pytest", EXERCISE_TESTS, "-m", f"ex{n}",
                              "--collect-only", "-q", "-p", "no:cacheprovider"],
                             cwd=ROOT, capture_output=True, text=True).stdout  # fmt: skip
        counts[n] = sum("::" in line for line in out.splitlines())
    return counts


def grade_one(folder, counts, timeout=TIMEOUT):
    """(problem, {n: (passed, message)}): the teacher's tests run on the exercise source files
    of `folder` alone; problem is a one-line reason when nothing could be graded."""
    folder = Path(folder)
    if not folder.is_dir():
        return f"not a folder: {folder}", {}
    found = {name: submitted(folder, name) for name in SOURCES}
    if not any(found.values()):
        return f"no exercise file ({', '.join(SOURCES)}) in {folder}", {}
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        work = teacher_copy(Path(tmp) / "repo")
        for name, path in found.items():
            text = path.read_bytes() if path else stub((ROOT / name).read_text()).encode()
            (work / name).write_bytes(text)  # a file not submitted: its exercises to do
        modules = "import env, sumtree, network, agent, beyond.sea"
        try:
            proc = subprocess.run([sys.executable, "-c", modules], cwd=work, env=child_env(),
                                  capture_output=True, text=True, timeout=timeout)  # fmt: skip
        except subprocess.TimeoutExpired:
            return f"does not import: timed out after {timeout} s", {}
        if proc.returncode != 0:
            return f"does not import: {_last_line(proc.stderr)}", {}
        return None, {n: pytest_exercise(n, work, timeout, counts[n]) for n in counts}


def grade(folders, timeout=TIMEOUT, jobs=None):
    """[(folder, problem, results)] for every submission folder, graded in parallel."""
    counts = expected_counts()
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        graded = list(pool.map(lambda f: grade_one(f, counts, timeout), folders))
    return [(folder, *g) for folder, g in zip(folders, graded)]


def grade_lines(graded):
    """One line per submission and exercise, then the submission's total."""
    for folder, problem, results in graded:
        if problem:
            yield f"{folder}: {problem}"
            continue
        for n, (passed, message) in results.items():
            yield f"{folder}: exercise {n}: " + ("passed" if passed else f"FAILED  {message}"[:200])
        done = sum(p for p, _ in results.values())
        yield f"{folder}: {done}/{len(results)} exercises pass"


def write_csv(graded, path):
    """One row per submission: a column per exercise (passed, failed, or the problem), the
    number passed."""
    numbers = list(all_exercises())
    tmp = Path(f"{path}.tmp")
    with open(tmp, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["submission", *(f"ex{n}" for n in numbers), "passed", "problem"])
        for folder, problem, results in graded:
            cells = [("passed" if results[n][0] else "failed") if n in results else ""
                     for n in numbers]  # fmt: skip
            out.writerow([folder, *cells, sum(p for p, _ in results.values()), problem or ""])
    os.replace(tmp, path)


# ------------------------------------------------------------------------- the command line
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="print the exercises in order")
    m = sub.add_parser("make", help="write a student copy of the repo")
    m.add_argument("dir", help="new directory for the student copy")
    m.add_argument("--only", type=int, nargs="+", metavar="N", help="cut out only these exercises")
    c = sub.add_parser("check", help="a student's check: run the copy's own tests of each "
                       "exercise (a teacher grades with grade, which trusts only its own)")
    c.add_argument("dir", nargs="?", default=".", help="the student copy (default: here)")
    g = sub.add_parser("grade", help="a teacher's grading: each submission's exercise files "
                       "run against the teacher's own tests (runs the students' code)")  # fmt: skip
    g.add_argument("dirs", nargs="+", metavar="DIR", help="submissions: student copies, or "
                   "folders holding the student's exercise files")  # fmt: skip
    g.add_argument("--csv", metavar="FILE", help="write one row per submission here")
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
        return 0 if done == len(results) else 1
    if args.command == "grade":
        if (ROOT / MARKER).exists():
            p.exit(2, f"{p.prog}: error: grade runs in the teacher's repository, not in a "
                   "student copy (whose tests are the student's)\n")  # fmt: skip
        if args.timeout < 1 or args.jobs < 1:
            p.exit(2, f"{p.prog}: error: --timeout and --jobs must be at least 1\n")
        graded = grade(args.dirs, args.timeout, args.jobs)
        for line in grade_lines(graded):
            print(line)
        if args.csv:
            write_csv(graded, args.csv)
            print(f"wrote {args.csv}")
        return 0
    if args.command == "list":
        for n, places in all_exercises().items():
            _, _, what, ref = places[0]
            print(f"Exercise {n}: {what}  [{ref}]  pytest -m ex{n}")
            for file, function, _, _ in places:
                print(f"    {file}: {function}")
        return 0
    try:
        dest = make(args.dir, args.only)
    except (ValueError, OSError) as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    todo = sorted(args.only) if args.only else list(all_exercises())
    print(f"wrote a student copy to {dest} with exercises {todo} to do; start with EXERCISES.md")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # the reader of stdout has gone (| head): end quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        sys.exit(141)  # 128 + SIGPIPE, what a shell reports for a tool stopped that way
