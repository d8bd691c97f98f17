"""The teacher's part of the lab: a class graded with the teacher's own tests.

A submission is untrusted code. `grade` takes nothing of it but its exercise source files
(regular files; a link or a device is refused), puts them in a folder of their own with the
act halves of the tests (tests/drivers.py) and what they import, and runs the teacher's tests
(tests/test_hidden.py among them, which no copy holds) in the teacher's repository, one pytest
run per submission: that run holds the tests, the expected values and the results and runs
none of the student's code, which runs in a process of its own in a sandbox (lab/sandbox.py)
and answers plain data (lab/worker.py, tests/student.py). Everything a submission can do ends
with its grade: its processes are ended, its folder removed; the CSV and the feedback are
written here, after every submission is graded.

    graded = grade(["subs/ada", "subs/bo"], numbers=[1, 2, 3], kind=sandbox.available())
    print("\\n".join(grade_lines(graded)))
"""

import csv
import hashlib
import itertools
import json
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from lab.copy import child_env, copy_item, last_line
from lab.fences import (
    COUNTS,
    EXERCISE_TESTS,
    HIDDEN_TESTS,
    ROOT,
    SOURCES,
    TEACHER,
    TIMEOUT,
    all_exercises,
    stub,
)
from lab.remote import StudentError, TimedOut, Worker

# What the student's process sees besides the student's own files: the modules they import,
# the lab's end of the pipes, and the tests' act halves, which hold inputs and no expected value.
WORKER_FILES = ["settings.py", "chart.py", "beyond/__init__.py", "beyond/plan.py",
                "lab/__init__.py", "lab/wire.py", "lab/worker.py", "tests/drivers.py",
                "tests/hidden_drivers.py", "tests/golden_runs.py", "tests/golden.py",
                "tests/standins.py"]  # fmt: skip
LARGEST = 2**20  # bytes of one submitted module
CPU_SECONDS = 600  # CPU time of one student's process in all (wall time is per exercise)
slots = itertools.count(1)  # each student's process its own user, when grading as root


# ------------------------------------------------------------------------- a fresh repository
def teacher_copy(dest):
    """A fresh copy of the teacher's repository in `dest` (the solution, every test and golden
    file, the maps): where the mistake catalogue pastes its mistakes."""
    dest = Path(dest)
    for item in sorted(ROOT.glob("*.py")) + [ROOT / name for name in TEACHER]:
        copy_item(item, dest / item.name)
    return dest


# ------------------------------------------------------------------------- what was handed in
def submitted(folder, name):
    """(bytes, None) of the student's version of the source `name` in `folder` (as in a copy,
    or all in one folder), (None, reason) if what is there is not a plain file, or (None, None)
    if it is not there."""
    for path in (Path(folder) / name, Path(folder) / Path(name).name):
        try:
            mode = os.lstat(path).st_mode
        except OSError:
            continue
        inner = path.relative_to(folder).parents[:-1]  # the folders between it and the module
        linked = [f for f in [Path(folder), *(Path(folder) / up for up in inner)] if f.is_symlink()]
        if linked:  # followed, it could lead to the solution or to another student's files
            return None, f"{linked[0]}: a link, not a folder: hand in the folder itself"
        if stat.S_ISLNK(mode):
            return None, f"{path}: a link, not a file: hand in the module itself"
        if not stat.S_ISREG(mode):
            return None, f"{path}: not a plain file (a folder or a device): hand in the module"
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError as e:
            return None, f"{path}: cannot be read ({e.strerror})"
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                return None, f"{path}: not a plain file: hand in the module"
            data = f.read(LARGEST + 1)
        if len(data) > LARGEST:
            return None, f"{path}: larger than {LARGEST} bytes"
        return data, None
    return None, None


def workshop(folder, files, dest):
    """The folder the student's process sees: the student's `files` {name: bytes}, the
    solution's stub for each source not handed in, and WORKER_FILES; readable by anyone (the
    sandbox's user), writable by no one."""
    for name in WORKER_FILES:
        copy_item(ROOT / name, dest / name)
    for name in SOURCES:
        text = files.get(name)
        if text is None:
            text = stub((ROOT / name).read_text()).encode()  # not handed in: its exercises to do
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        (dest / name).write_bytes(text)
    for path in [dest, *dest.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)
    return dest


# ------------------------------------------------------------------------- the imports
def broken_files(work, kind, timeout):
    """{source: one-line reason} for each exercise file in `work` that does not import within
    `timeout` seconds in a fresh student's process, naming its file and line; the file that
    breaks is blamed, not the ones that import it. Each broken file is replaced by the
    solution's stub, and the rest imported again, until every file imports."""
    problems = {}
    for _ in SOURCES:
        found = first_broken(work, kind, timeout)
        if found is None or found[0] in problems:
            break
        name, reason = found
        problems[name] = reason
        (work / name).write_text(stub((ROOT / name).read_text(), path=name))
    return problems


def first_broken(work, kind, timeout):
    """(source, reason) of the first exercise file that does not import, or None."""
    worker = Worker(work, kind, CPU_SECONDS, next(slots))
    try:
        for name in SOURCES:
            try:
                worker.ask({"import": name}, deadline=time.monotonic() + timeout)
            except TimedOut:
                return name, f"{name} does not import: timed out after {timeout} s"
            except NotImplementedError as e:
                return name, f"{name} does not import: NotImplementedError: {str(e)[:200]}"
            except StudentError as e:
                culprit = e.file if e.file in SOURCES else name
                if e.line is not None:
                    return culprit, f"{e.file}:{e.line}: does not import: {e.reason}"
                return culprit, f"{name} does not import: {e.reason or e}"
        return None
    finally:
        worker.kill()


# ------------------------------------------------------------------------- the teacher's tests
def grading_run(numbers, timeout, results, work=None, kind=None, collect=False):
    """pytest on the teacher's tests of exercises `numbers`, in the teacher's repository, with
    the grading plugin (tests/lab_grading.py) writing {n: {tests, passed, failed}} to
    `results`; returns them, with the exercises it never finished marked as timed out. The
    tests' act halves run in the student's process on the folder `work`, in sandbox `kind`."""
    command = [sys.executable, "-m", "pytest", EXERCISE_TESTS, HIDDEN_TESTS, "-q", "-p",
               "lab_grading", "-p", "no:cacheprovider", "-m",
               " or ".join(f"ex{n}" for n in numbers)] + (["--collect-only"] if collect else [])
    env = child_env()
    env.update(PYTHONPATH=str(ROOT / "tests"), LAB_TIMEOUT=str(timeout), LAB_RESULTS=str(results),
               LAB_SANDBOX=kind or "none", LAB_CPU=str(CPU_SECONDS),
               PYTHONIOENCODING="utf-8:backslashreplace")  # fmt: skip  odd text never stops it
    if work is not None:
        env["LAB_SUBMISSION"] = str(work)
    proc = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout * len(numbers) + 60)
    except subprocess.TimeoutExpired:  # the trusted run itself stuck: end it and its sandboxes
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    try:
        found = {int(n): r for n, r in json.loads(Path(results).read_text()).items()}
    except (OSError, ValueError):
        found = {}
    if not found and proc.returncode:
        text = out.decode("utf-8", "replace")
        raise RuntimeError(f"the teacher's tests did not run: {last_line(text)}")
    for n in numbers:
        r = found.setdefault(n, {"tests": 0, "passed": 0, "failed": None})
        if not collect and not r["failed"] and r["passed"] < r["tests"]:
            r["failed"] = f"timed out after {timeout} s"  # ended before its tests did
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
        found = grading_run(list(all_exercises()), TIMEOUT, Path(tmp) / "r.json", collect=True)
    counts = {n: r["tests"] for n, r in sorted(found.items())}
    tmp = COUNTS.with_suffix(".tmp")
    tmp.write_text(json.dumps({"key": key, "counts": counts}))
    os.replace(tmp, COUNTS)
    return counts


# ------------------------------------------------------------------------- one submission
def grade_one(folder, counts, timeout=TIMEOUT, numbers=None, kind=None):
    """(problem, {n: (passed, message)}): the teacher's tests of exercises `numbers` (all if
    None) run on the exercise source files of `folder` alone, in sandbox `kind`; problem is a
    one-line reason when nothing could be graded. A file that does not import fails the
    exercises in it only. Whatever goes wrong is this submission's problem, never the class's."""
    try:
        return _grade_one(Path(folder), counts, timeout, numbers, kind)
    except Exception as e:  # the grade's own failure on this submission: its line, not a crash
        return f"could not be graded: {type(e).__name__}: {str(e)[:300]}", {}


def _grade_one(folder, counts, timeout, numbers, kind):
    numbers = list(counts) if numbers is None else list(numbers)
    if not folder.is_dir():
        return f"not a folder: {folder}", {}
    files = {}
    for name in SOURCES:
        data, refused = submitted(folder, name)
        if refused:
            return refused, {}
        if data is not None:
            files[name] = data
    if not files:
        return f"no exercise file ({', '.join(SOURCES)}) in {folder}", {}
    places = all_exercises()
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp, \
            tempfile.TemporaryDirectory(prefix="results-") as private:  # fmt: skip
        Path(tmp).chmod(0o755)  # the sandbox's user reads the submission's folder, nothing else
        work = workshop(folder, files, Path(tmp) / "submission")
        problems = broken_files(work, kind, timeout)
        runs = grading_run(numbers, timeout, Path(private) / "results.json", work, kind)
    results = {}
    for n in numbers:
        where = {f for f, _, _, _ in places[n]}
        blame = [problems[f] for f in sorted(where) if f in problems]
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


def grade(folders, timeout=TIMEOUT, jobs=None, numbers=None, kind=None):
    """[(folder, problem, results)] for every submission folder, graded in parallel."""
    counts = expected_counts()
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        graded = list(pool.map(lambda f: grade_one(f, counts, timeout, numbers, kind), folders))
    return [(folder, *g) for folder, g in zip(folders, graded)]


# ------------------------------------------------------------------------- what is written
def printable(text):
    """`text` with what a terminal would read as a command (escapes, control characters) made
    harmless."""
    return "".join(c if c.isprintable() or c == "\n" else "?" for c in str(text))


def cell(text):
    """A CSV cell that a spreadsheet reads as text, never as a formula."""
    text = printable(text)
    return f"'{text}" if text[:1] in ("=", "+", "-", "@") else text


def grade_lines(graded):
    """One line per submission and exercise (a failure's first line), then the total."""
    for folder, problem, results in graded:
        if problem:
            yield printable(f"{folder}: {problem}")
            continue
        for n, (passed, message) in results.items():
            first = message.splitlines()[0] if message else ""
            yield printable(f"{folder}: exercise {n}: " + ("passed" if passed else f"FAILED  {first}"))
        done = sum(p for p, _ in results.values())
        yield f"{folder}: {done}/{len(results)} exercises pass"


def feedback(folder, problem, results):
    """What is sent back to the student of `folder`: every exercise's result and the first
    failure of each that failed, as the grade kept it (capped: never a file's content)."""
    lines = [f"Grade of {folder}", ""]
    if problem:
        return printable("\n".join(lines + [problem, ""]))
    for n, (passed, message) in results.items():
        lines += [f"Exercise {n}: " + ("passed" if passed else "FAILED")]
        lines += [f"    {x}" for x in message.splitlines()] + [""] * (not passed)
    done = sum(p for p, _ in results.values())
    lines += ["", f"{done}/{len(results)} exercises pass. The grade ran the teacher's tests, "
              "some of which your copy does not hold.", ""]  # fmt: skip
    return printable("\n".join(lines))


def ready(path, what):
    """Make the folder that `path` goes in (or `path` itself, for a folder) before grading;
    ValueError, in one line, if it cannot be written there."""
    folder = Path(path) if what == "folder" else Path(path).parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-")
        probe.close()
    except OSError as e:
        raise ValueError(f"cannot write the {what} in {folder}: {e.strerror}") from None
    if what == "file" and Path(path).is_dir():
        raise ValueError(f"{path} is a folder; give a file name for the CSV")


def write_atomic(path, text):
    tmp = Path(f"{path}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_feedback(graded, folder):
    """One text file per submission in `folder`, named after the submission."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    used = set()
    for sub, problem, results in graded:
        name = "".join(c if c.isalnum() or c in "-_." else "_" for c in Path(sub).name)
        name = name.strip(".") or "submission"
        while name in used:
            name += "_"
        used.add(name)
        write_atomic(folder / f"{name}.txt", feedback(sub, problem, results))


def write_csv(graded, path, numbers=None):
    """One row per submission: a column per exercise (passed, failed, or empty for a problem)
    and one with its first failure, the number passed, the problem."""
    numbers = list(all_exercises()) if numbers is None else list(numbers)
    tmp = Path(f"{path}.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        out = csv.writer(f)
        head = [c for n in numbers for c in (f"ex{n}", f"ex{n} message")]
        out.writerow(["submission", *head, "passed", "problem"])
        for folder, problem, results in graded:
            cells = []
            for n in numbers:
                passed, message = results.get(n, (None, ""))
                cells += ["" if passed is None else "passed" if passed else "failed",
                          cell(message)]  # fmt: skip
            out.writerow([cell(folder), *cells, sum(p for p, _ in results.values()),
                          cell(problem or "")])  # fmt: skip
    os.replace(tmp, path)
