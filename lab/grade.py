"""The teacher's part of the lab: a class graded with the teacher's own tests.

`grade` trusts nothing of a submission but its exercise source files: it copies those into a
fresh copy of the teacher's repository and runs the teacher's tests there (tests/test_hidden.py
among them, which no copy holds), each exercise within a time limit, all in one pytest run. It
runs the students' code: grade untrusted submissions in a container or a throwaway account.

    graded = grade(["subs/ada", "subs/bo"], numbers=[1, 2, 3])
    print("\n".join(grade_lines(graded)))
"""

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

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
from lab.copy import child_env, copy_item, last_line


# ------------------------------------------------------------------------- grading a class
def teacher_copy(dest):
    """A fresh copy of the teacher's repository in `dest` (the solution, every test and golden
    file, the maps): where grade puts a submission's source files, and the mistake catalogue
    its mistakes."""
    dest = Path(dest)
    for item in sorted(ROOT.glob("*.py")) + [ROOT / name for name in TEACHER]:
        copy_item(item, dest / item.name)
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
        raise RuntimeError(f"the teacher's tests did not run: {last_line(out)}")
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
        return {name: f"does not import: {last_line(proc.stderr)}" for name in SOURCES}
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
