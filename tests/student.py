"""How the lab's tests reach the student's code: each test in two halves.

The act half of a test (tests/drivers.py) builds the inputs, calls the student's code and
returns what came out, as plain data; the check half (the test itself) compares it with what
is expected. In a student's copy both halves run in this process. When the teacher grades
(`exercises.py grade`), the act halves run in a process of the student's own, in a sandbox
(lab/worker.py, lab/sandbox.py): this process, which holds the expected values, the hidden
cases and the grade, never runs a line of the student's code and reads back only plain data
(lab/wire.py).

    got = student.run("ex9_move", text=TINY, position=(0, 0), action=3)
"""

import importlib
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from lab import wire  # noqa: E402
from lab.remote import StudentError, TimedOut, Worker  # noqa: E402,F401  (the tests name them)

SUBMISSION = os.environ.get("LAB_SUBMISSION")  # set by the grade: the submission's folder
SANDBOX = os.environ.get("LAB_SANDBOX")  # the sandbox's name, or "none" (--unsafe)
CPU_SECONDS = int(os.environ.get("LAB_CPU", "600"))  # the student's process's CPU time in all
deadline = None  # time.monotonic() by which the running test's answer must come (the grade's)


def run(name, **inputs):
    """drivers.<name>(**inputs): the act half of a test, on the student's code."""
    return call(f"drivers.{name}", inputs)


def call(target, inputs):
    """module.function(**inputs) of the tests' act halves, in the student's process when the
    grade runs, else here; its result, as plain data in both."""
    if SUBMISSION is None:
        module, _, name = target.partition(".")
        value = getattr(importlib.import_module(module), name)(**inputs)
        return wire.decode(wire.encode(value))  # the same plain data as the grade reads back
    return worker().ask({"call": target, "inputs": inputs}, deadline)


# ------------------------------------------------------------------ the student's process
_worker = None
_started = 0


def worker():
    """The student's process, started when first needed and again after it was ended."""
    global _worker, _started
    if _worker is None or _worker.proc.poll() is not None:
        _started += 1
        _worker = Worker(SUBMISSION, None if SANDBOX == "none" else SANDBOX, CPU_SECONDS, _started)
    return _worker


def stop():
    """End the student's process and every process it started."""
    global _worker
    if _worker is not None:
        _worker.kill()
        _worker = None
