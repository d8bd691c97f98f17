"""The lab: write a student copy of the repo with the core pieces cut out, list the exercises, or
grade a copy.

    python exercises.py list                # the exercises, in order, with file, function, paper
    python exercises.py make ../lab         # a student copy: every exercise to do
    python exercises.py make ../lab --only 3 5   # only exercises 3 and 5 cut out
    python exercises.py check ../lab        # for a teacher: one line per exercise, pass or fail

In the solution code each piece is fenced by a pair of comments:

    # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
    ...the solution...
    # END EXERCISE

`make` replaces every fenced body by `raise NotImplementedError("Exercise N: ... — run pytest
-m exN")`, keeping the signature, the docstring and the shape comments of the body, so the copy
imports cleanly and only a call of an unfinished piece fails. EXERCISES.md explains each one.
"""

import settings  # noqa: F401  first: an older Python stops here with one line

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SOURCES = ["env.py", "sumtree.py", "network.py", "agent.py", "beyond/sea.py"]  # where the fences are
START = re.compile(r"^(?P<indent>\s*)# EXERCISE (?P<n>\d+): (?P<what>.*?)(?: \((?P<ref>.*)\))?$")
END = re.compile(r"^\s*# END EXERCISE\s*$")
DEF = re.compile(r"^\s*(?:def|class) (\w+)")
COPY = [
    "README.md",
    "EXERCISES.md",
    "requirements.txt",
    "pytest.ini",
    "maps",
    "study",  # train.py builds its run and writes its files with it (EXERCISES.md)
    "tests",
    "docs",
    ".ci",
    ".gitignore",
]  # plus every *.py at the top level


MARKER = ".student-copy"  # in a copy's root: tests written against the solution's text skip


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
        for n, what, ref, function, _, _ in find_exercises((ROOT / name).read_text(), name):
            table.setdefault(n, []).append((name, function, what, ref))
    return dict(sorted(table.items()))


def make(dest, only=None):
    """Write the student copy into `dest` (which must not exist or be empty)."""
    dest = Path(dest)
    if dest.exists() and any(dest.iterdir()):
        raise ValueError(f"{dest} exists and is not empty; give a new directory")
    if dest.resolve() == ROOT or ROOT in dest.resolve().parents:
        raise ValueError(f"{dest} is inside the solution repo; give a directory outside it")
    known = all_exercises()
    if only is not None and not set(only) <= set(known):
        raise ValueError(f"no exercise {sorted(set(only) - set(known))}; there are {sorted(known)}")
    dest.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", "results.json")
    for item in sorted(ROOT.glob("*.py")) + [ROOT / c for c in COPY]:
        target = dest / item.name
        if item.is_dir():
            shutil.copytree(item, target, ignore=ignore)
        elif item.exists():
            text = item.read_text()
            target.write_text(stub(text, only, item.name) if item.name in SOURCES else text)
    (dest / MARKER).write_text("a student copy written by exercises.py make\n")
    return dest


def first_failure(output):
    """The first failure's message in pytest's output ('E   AssertionError: ...'), or ''."""
    m = re.search(r"^E\s+(\w*Error|Failed): (.+)$", output, flags=re.M)
    return f"{m.group(1)}: {m.group(2).strip()}" if m else ""


def check(dest):
    """Run each exercise's tests in the copy at `dest`: [(n, passed, first failure message)]."""
    results = []
    for n in all_exercises():
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-m", f"ex{n}", "-q", "-x", "-p", "no:cacheprovider"],
            cwd=dest,
            capture_output=True,
            text=True,
        )
        results.append((n, proc.returncode == 0, first_failure(proc.stdout)))
    return results


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="print the exercises in order")
    m = sub.add_parser("make", help="write a student copy of the repo")
    m.add_argument("dir", help="new directory for the student copy")
    m.add_argument("--only", type=int, nargs="+", metavar="N", help="cut out only these exercises")
    c = sub.add_parser("check", help="run each exercise's tests in a copy: one line each")
    c.add_argument("dir", nargs="?", default=".", help="the student copy (default: here)")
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
    sys.exit(main())
