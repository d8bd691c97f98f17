"""The lab's command line: a student copy without the answers, a student's check, a teacher's grade.

The lab's parts live in lab/: fences.py (where each exercise sits, its stub), copy.py (the
student's copy and check), grade.py (the teacher's grade). `make` writes a copy of the repo with the core pieces cut out; `grade` grades a class with the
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

`grade` trusts nothing of a submission but its exercise source files. The teacher's tests
(tests/test_hidden.py among them, which no copy holds) run in the teacher's repository, and the
student's code in a process of its own in a sandbox (bubblewrap), answering plain data; its
first line names the sandbox, and without one it refuses unless given --unsafe (lab/grade.py,
lab/sandbox.py).
"""

import settings  # noqa: F401  first: an older Python stops here with one line

import argparse
import os
import sys
from pathlib import Path

# The lab's parts (lab/), under the names its tests use: exercises.make, exercises.grade_one.
from lab.copy import check, child_env, first_failure, leaks, make, plan
from lab.fences import (
    CONFORMING, EXERCISE_TESTS, HIDDEN_TESTS, MARKER, ROOT, SESSIONS, SOURCES, TEACHER_PART,
    TIMEOUT, all_exercises, find_exercises,
)  # fmt: skip
from lab.grade import expected_counts, grade, grade_lines, grade_one, ready, teacher_copy
from lab.grade import write_csv, write_feedback
from lab.sandbox import KINDS, available, describe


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
    g.add_argument("--sandbox", choices=KINDS, help="this sandbox rather than the strongest "
                   "that runs here (bubblewrap, else unshare's namespaces)")  # fmt: skip
    g.add_argument("--unsafe", action="store_true", help="grade without a sandbox where none "
                   "can be had: the students' code then runs as this user and can read what "
                   "this user can (each in a process of its own, with limits)")  # fmt: skip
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
            if args.csv:
                ready(args.csv, "file")
            if args.feedback:
                ready(args.feedback, "folder")
        except ValueError as e:
            p.exit(2, f"{p.prog}: error: {e}\n")
        kind = available(args.sandbox)
        if kind is None and args.sandbox:
            p.exit(2, f"{p.prog}: error: --sandbox {args.sandbox} does not run here "
                   "(docs/teaching.md says how to install it)\n")  # fmt: skip
        if kind is None and not args.unsafe:
            p.exit(2, f"{p.prog}: error: no sandbox for the students' code (neither bubblewrap "
                   "nor unshare's namespaces run here): install bubblewrap (Debian, Ubuntu: apt "
                   "install bubblewrap; Fedora: dnf install bubblewrap), or pass --unsafe to run "
                   "it as this user (docs/teaching.md)\n")  # fmt: skip
        print(describe(kind), flush=True)
        graded = grade(args.dirs, args.timeout, args.jobs, numbers, kind)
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
