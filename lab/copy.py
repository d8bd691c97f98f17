"""The student's part of the lab: a copy without the answers, and the student's check of it.

`make` writes a copy of the repository with every fenced piece to do replaced by its stub
(lab/fences.py), keeping the signature, the docstring and the shape comments, and refuses to
finish a copy in which an expression of an exercise to do still shows, by its tokens
(tests/lab_leaks.py). `check` runs a copy's own tests of each exercise, one line each.

    make("../lab", session=1)   # session 1's copy (docs/teaching.md)
    check("../lab")             # [(n, passed, first failure), ...]
"""

import functools
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from lab.fences import (
    BEYOND,
    CONFORMING,
    COPY,
    COPY_FORMS,
    EXERCISE_TESTS,
    IGNORE,
    MAP_FILE,
    MARKER,
    ROOT,
    SESSIONS,
    SOURCES,
    STUDENT_README,
    TEACHER_PART,
    all_exercises,
    find_exercises,
    stub,
)


# ------------------------------------------------------------------------- the student copy
def copy_item(item, target):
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
        copy_item(ROOT / name, dest / name)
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
    ran = re.search(r"^(\d+) passed", last_line(out))
    passed = proc.returncode == 0 and ran is not None
    if passed and expected is not None and int(ran.group(1)) != expected:
        return False, f"{ran.group(1)} of the teacher's {expected} tests ran"
    return passed, "" if passed else (first_failure(out) or last_line(out))


def last_line(output):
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
