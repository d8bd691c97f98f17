"""A pytest plugin for `exercises.py grade`: every exercise of a submission in one pytest run.

Loaded with `-p lab_grading` in the teacher's copy that grade makes (never in a student copy).
Each exercise has its own time budget (LAB_TIMEOUT seconds for all its tests, enforced with an
alarm, so an endless loop in one exercise costs that exercise only); after an exercise's first
failure its other tests are skipped, as `-x` would. After every test the results so far are
written to LAB_RESULTS as JSON, {n: {"tests": collected, "passed": count, "failed": first
failure or null}}, so that
a run killed from outside still says what it had graded.

    LAB_TIMEOUT=60 LAB_RESULTS=out.json python -m pytest -p lab_grading -m "ex1 or ex2" ...
"""

import json
import os
import re
import signal
import time

import pytest

BUDGET = float(os.environ.get("LAB_TIMEOUT", "60"))
RESULTS = os.environ.get("LAB_RESULTS", "")
state = {}


class TimedOut(BaseException):
    """Raised by the alarm; a BaseException, so that a test's `except Exception` lets it by."""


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


def _alarm(signum, frame):
    raise TimedOut(f"timed out after {BUDGET:g} s")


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
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, max(BUDGET - s["spent"], 0.01))
    start = time.perf_counter()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        s["spent"] += time.perf_counter() - start


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report, s = outcome.get_result(), _of(item)
    if s is None:
        return
    if report.failed and not s["failed"]:
        if call.excinfo is not None and call.excinfo.errisinstance(TimedOut):
            s["failed"] = f"timed out after {BUDGET:g} s"
        elif call.excinfo is not None:
            s["failed"] = call.excinfo.exconly().strip()
        else:
            s["failed"] = str(report.longrepr).strip().splitlines()[-1]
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
