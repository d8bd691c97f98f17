"""A pytest plugin for `exercises.py grade`: the teacher's tests of one submission, one run.

Loaded with `-p lab_grading` by the grade, in the teacher's repository: this process holds the
tests, the expected values and the results, and runs none of the student's code; the tests'
act halves run in the student's own process in a sandbox (tests/student.py), which is ended
when the run ends. Each exercise has its own time budget (LAB_TIMEOUT seconds for all its
tests, the deadline of every answer the student's process gives), so an endless loop in one
exercise costs that exercise only; after an exercise's first failure its other tests are
skipped, as `-x` would. After every test the results so far are written to LAB_RESULTS as
JSON, {n: {"tests": collected, "passed": count, "failed": first failure or null}}.

    LAB_SUBMISSION=work LAB_SANDBOX=bubblewrap LAB_RESULTS=out.json \\
        python -m pytest -p lab_grading -m "ex1 or ex2" tests/test_exercises.py
"""

import json
import os
import re
import time

import pytest

import student

BUDGET = float(os.environ.get("LAB_TIMEOUT", "60"))
RESULTS = os.environ.get("LAB_RESULTS", "")
MESSAGE = 1500  # characters of a failure kept for the grade and the feedback
state = {}


def exercise(item):
    for mark in item.iter_markers():
        m = re.fullmatch(r"ex(\d+)", mark.name)
        if m:
            return int(m.group(1))
    return None


def _of(item):
    n = exercise(item)
    if n is None:
        return None
    return state.setdefault(n, {"tests": 0, "passed": 0, "failed": None, "spent": 0.0})


def _save():
    if RESULTS:
        text = json.dumps({n: {k: s[k] for k in ("tests", "passed", "failed")} for n, s in state.items()})
        with open(f"{RESULTS}.tmp", "w") as f:
            f.write(text)
        os.replace(f"{RESULTS}.tmp", RESULTS)


def short(text):
    """A failure's message as the grade keeps it: printable, at most MESSAGE characters."""
    text = "".join(c if c.isprintable() or c == "\n" else "?" for c in text)
    lines = text.strip().splitlines()[:12]
    text = "\n".join(line[:400] for line in lines)
    return text if len(text) <= MESSAGE else text[: MESSAGE - 3] + "..."


def pytest_runtest_setup(item):
    s = _of(item)
    if s is None:
        return
    if s["failed"]:
        pytest.skip("an earlier test of this exercise failed")
    if s["spent"] >= BUDGET:
        s["failed"] = f"timed out after {BUDGET:g} s"
        pytest.skip("this exercise's time is up")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    s = _of(item)
    if s is None:
        yield
        return
    start = time.perf_counter()
    student.deadline = time.monotonic() + max(BUDGET - s["spent"], 0.01)
    try:
        yield
    finally:
        student.deadline = None
        s["spent"] += time.perf_counter() - start


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report, s = outcome.get_result(), _of(item)
    if s is None:
        return
    if report.failed and not s["failed"]:
        error = call.excinfo.value if call.excinfo is not None else None
        if isinstance(error, student.TimedOut):
            s["failed"] = f"timed out after {BUDGET:g} s"
            student.stop()  # already ended; the next test starts a fresh one
        elif isinstance(error, student.StudentError):
            s["failed"] = short(f"{type(error).__name__}: {error}")
        elif call.excinfo is not None:
            s["failed"] = short(call.excinfo.exconly())
        else:
            s["failed"] = short(str(report.longrepr).strip().splitlines()[-1])
    elif report.when == "call" and report.passed:
        s["passed"] += 1
    if report.when == "teardown" or report.failed:
        _save()


def pytest_collection_finish(session):
    for item in session.items:
        s = _of(item)
        if s is not None:
            s["tests"] += 1
    _save()


def pytest_sessionfinish(session):
    student.stop()
