"""The student's side of the grade: a process that runs the student's code and nothing else.

It holds no test, no expected value, no golden or hidden output and no grading state: it
reads a request of plain data (lab/wire.py) from one pipe, runs it, and writes back plain data
on another. A request imports one of the student's modules, or calls one of the tests' act
halves (tests/drivers.py, tests/hidden_drivers.py, tests/golden_runs.py) on inputs the trusted
side chose. Whatever it answers is checked, and recorded, on the other side of the pipe.

    python -I lab/worker.py 3 4     # requests on fd 3, answers on fd 4, in the submission
"""

import importlib
import os
import sys
import traceback

HERE = os.getcwd()  # the submission's folder: its modules, the tests' act halves, the maps
sys.path[:0] = [HERE, os.path.join(HERE, "tests")]

from lab import wire  # noqa: E402  (after the path: the submission's own copy of the lab)

CALLABLE = {"drivers", "hidden_drivers", "golden_runs"}  # whose functions a request may call


def where(error):
    """(file, line) of the submission's own frame deepest in the error's traceback."""
    frames = [(f.filename, f.lineno) for f in traceback.extract_tb(error.__traceback__)]
    if isinstance(error, SyntaxError) and error.filename:
        frames.append((error.filename, error.lineno))
    mine = [(f[len(HERE) + 1 :], n) for f, n in frames if f.startswith(HERE + os.sep)]
    mine = [(f, n) for f, n in mine if not f.startswith(("lab/", "tests/"))]
    return mine[-1] if mine else (None, None)


def answer(request):
    """{"ok": value} or {"error": [kind, message, file, line]} for one request."""
    try:
        if "import" in request:
            importlib.import_module(str(request["import"]).removesuffix(".py").replace("/", "."))
            return {"ok": None}
        module, _, name = str(request["call"]).partition(".")
        if module not in CALLABLE:
            raise ValueError(f"{module} is not one of the tests' act halves")
        value = getattr(importlib.import_module(module), name)(**request.get("inputs", {}))
        wire.encode(value)  # here, so that a value that is not plain data is the student's error
        return {"ok": value}
    except BaseException as e:  # SystemExit and KeyboardInterrupt from the student's code too
        file, line = where(e)
        return {"error": [type(e).__name__, str(e)[:2000], file, line]}


def main(requests, answers):
    while True:
        try:
            request = wire.receive(requests)
        except EOFError:
            return
        reply = answer(request)
        try:
            wire.send(answers, reply)
        except (ValueError, RecursionError) as e:
            wire.send(answers, {"error": ["ValueError", f"not plain data: {e}", None, None]})


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
