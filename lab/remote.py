"""The trusted side's end of the grade: the student's process, started, asked and ended.

A Worker is lab/worker.py in a submission's folder, in the sandbox (lab/sandbox.py), with two
pipes to it. It is asked a request and answers plain data (lab/wire.py); an answer that is
late, not plain data or never comes ends the process, and with it every process it started.

    w = Worker(submission, "bubblewrap 0.8.0", cpu_seconds=600)
    w.ask({"call": "drivers.ex9_move", "inputs": {...}}, deadline=time.monotonic() + 60)
    w.kill()
"""

import os
import subprocess
import sys
import threading
from pathlib import Path

from lab import sandbox, wire


class StudentError(Exception):
    """The student's code raised, ended or answered what is not plain data, in its process."""

    file = line = None
    reason = ""


class TimedOut(BaseException):
    """No answer before the deadline; a BaseException, so that no `except Exception` takes it."""


class Worker:
    """lab/worker.py in the submission's folder `work`, in the sandbox `kind` (None: none)."""

    def __init__(self, work, kind, cpu_seconds, slot=0):
        requests, self.requests = os.pipe()
        self.answers, answers = os.pipe()
        command = [sys.executable, "-I", "lab/worker.py", str(requests), str(answers)]
        self.proc = sandbox.start(work, kind, command, (requests, answers), cpu_seconds, slot)
        os.close(requests)
        os.close(answers)
        self.tail = b""  # the end of what the student's process printed, read as bytes
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self):
        for chunk in iter(lambda: self.proc.stdout.read1(65536), b""):
            self.tail = (self.tail + chunk)[-2000:]

    def ask(self, request, deadline=None):
        """The answer's value; raises what the student's code raised (raised()), StudentError
        if the process ended or answered wrong, TimedOut past `deadline` (the process then
        ended too)."""
        try:
            wire.send(self.requests, request)
            reply = wire.receive(self.answers, deadline=deadline)
        except TimeoutError:
            self.kill()
            raise TimedOut("timed out") from None
        except (EOFError, BrokenPipeError):
            status = self.kill(grace=1.0)  # it ended by itself: its own exit status
            said = self.tail.decode("utf-8", "replace").strip().splitlines()
            last = f": {said[-1][:200]}" if said else ""
            raise StudentError(f"the submission's process ended (status {status}){last}") from None
        except ValueError as e:
            self.kill()
            raise StudentError(f"the submission's process answered {e}") from None
        if not isinstance(reply, dict) or not ({"ok", "error"} & set(reply)):
            self.kill()
            raise StudentError("the submission's process answered out of turn")
        if "ok" in reply:
            return reply["ok"]
        raise raised(reply["error"])

    def kill(self, grace=0.0):
        """End the process and every process in its sandbox, after `grace` seconds for it to
        end by itself; its exit status."""
        try:
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass
        if self.proc.poll() is None:
            # Every process below it first: the first of them is the init of the sandbox's PID
            # namespace, whose end ends all the others, even one that left the process group
            # and cleared its parent-death signal.
            for pid in descendants(self.proc.pid):
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
            try:
                os.killpg(self.proc.pid, 9)
            except ProcessLookupError:
                pass
        status = self.proc.wait()
        for fd in (self.requests, self.answers):
            try:
                os.close(fd)
            except OSError:
                pass
        return status


def descendants(pid):
    """The processes below `pid`, nearest first, as /proc lists them now (Linux; none elsewhere)."""
    found, todo = [], [pid]
    while todo:
        parent = todo.pop(0)
        for children in Path(f"/proc/{parent}/task").glob("*/children"):
            try:
                kids = [int(k) for k in children.read_text().split()]
            except (OSError, ValueError):
                continue
            found += kids
            todo += kids
    return found


def raised(error):
    """The exception to raise here for what the student's code raised there: its name and
    message, cut short; NotImplementedError as itself (an exercise not done)."""
    try:
        kind, message, file, line = (str(error[0])[:60], str(error[1])[:300], error[2], error[3])
    except (TypeError, IndexError, KeyError):
        return StudentError("the submission's process answered an error without its parts")
    where = f" ({file[:200]}:{line})" if isinstance(file, str) and isinstance(line, int) else ""
    if kind == "NotImplementedError":
        return NotImplementedError(message)
    kind = kind if kind.isidentifier() else "Error"
    error = type(kind, (StudentError,), {})(f"{message}{where}")
    error.file, error.line = (file[:200], line) if where else (None, None)
    error.reason = f"{kind}: {message}"
    return error
