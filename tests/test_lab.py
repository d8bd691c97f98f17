"""The lab as a teacher runs it: a student copy that shows no answer, a lean copy, and a grader
that trusts only the teacher's tests.

The leak check here is written again from the rule's words, apart from exercises.leaks: every
code line of an exercise's fenced body (12 or more characters once its comment and spaces are
stripped, and found nowhere outside the fences in the solution's modules) must not appear in any
file of a fresh copy: as a line, inside a string literal, or inside a Markdown code span.
"""

import ast
import csv
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import exercises

ROOT = exercises.ROOT
ALL = list(exercises.all_exercises())


def bare(text):
    return re.sub(r"\s+", "", text)


def answer_lines():
    """{n: {line}}: the rule's solution lines, read from the fences of the solution's files."""
    inside, outside = {}, set()
    for name in exercises.SOURCES:
        lines = (ROOT / name).read_text().splitlines()
        fenced = set()
        for n, _, _, _, first, last in exercises.find_exercises("\n".join(lines), name):
            fenced |= set(range(first, last - 1))
            for line in lines[first : last - 1]:
                inside.setdefault(n, set()).add(bare(line.split("#")[0]))
        outside |= {bare(x.split("#")[0]) for i, x in enumerate(lines) if i not in fenced}
    return {n: {x for x in v if len(x) >= 12 and x not in outside} for n, v in inside.items()}


def places(path):
    """The pieces of a file in which a line would show: its lines, its string literals (a .py
    file) and its Markdown code spans and code blocks (a .md file), each with spaces removed."""
    text = path.read_text()
    found = [bare(line.split("#")[0]) for line in text.splitlines()]
    if path.suffix == ".py":
        found += [bare(node.value) for node in ast.walk(ast.parse(text))
                  if isinstance(node, ast.Constant) and isinstance(node.value, str)]  # fmt: skip
    if path.suffix == ".md":
        found += [bare(m) for m in re.findall(r"```.*?```|`[^`]+`", text, flags=re.S)]
    return found


def shown_answers(copy):
    """[(exercise, file, line)] of every answer line that shows in the copy."""
    answers = answer_lines()
    hits = []
    for path in sorted(Path(copy).rglob("*")):
        if not path.is_file() or path.suffix not in (".py", ".md", ".txt", ".ini", ""):
            continue
        pieces = places(path)
        hits += [(n, path.name, line) for n, lines in answers.items() for line in lines
                 if any(line == p or line in p for p in pieces)]  # fmt: skip
    return hits


def test_every_exercise_has_answer_lines_to_look_for():
    """The check can fail: each exercise's body has lines it would recognise."""
    answers = answer_lines()
    assert sorted(answers) == ALL and all(answers[n] for n in ALL), answers


def test_a_fresh_student_copy_shows_no_line_of_any_answer(tmp_path):
    copy = exercises.make(tmp_path / "lab")
    hits = shown_answers(copy)
    assert not hits, f"the student copy shows {len(hits)} solution line(s): {hits[:5]}"


def test_the_check_sees_a_line_pasted_into_a_hint_a_string_or_a_code_span(tmp_path):
    """A planted answer is found, in each of the three forms; and make refuses such a copy."""
    copy = exercises.make(tmp_path / "lab")
    line = "go_right = v >= left_sum"
    for name, text in (("hint.md", f"Try `{line}`."), ("s.py", f"HINT = '{line}'\n"),
                       ("t.txt", f"    {line}\n")):  # fmt: skip
        (copy / name).write_text(text)
        assert (2, name, bare(line)) in shown_answers(copy), name
        (copy / name).unlink()
    assert exercises.leaks(copy) == []
    (copy / "EXERCISES.md").write_text(f"`{line}`")
    assert exercises.leaks(copy) == [(2, "EXERCISES.md", bare(line))]


def test_the_copy_is_lean_and_brings_beyond_only_with_its_exercise(tmp_path):
    """Only the paper's modules, what train.py needs, the lab's tests and data, EXERCISES.md and
    the maps it uses; the sea with exercise 10, many charts with exercise 11, the rules of the
    road (and the sea they need) with exercise 12; never the
    catalogue of mistakes, the research scripts or the docs of results."""
    lean = exercises.make(tmp_path / "lean", only=[1, 2, 3])
    names = {p.relative_to(lean).as_posix() for p in lean.rglob("*") if p.is_file()}
    for absent in ("beyond/sea.py", "beyond/plan.py", "beyond/charts.py", "tests/mistakes.py",
                   "tests/test_mistakes.py", "README.md", "docs/results.md",
                   "maps/seas/harbour_12.txt", "experiments/sweep.py", "benchmarks/speed.py"):
        assert absent not in names, f"{absent} is in a copy with exercises 1-3 to do"
    for present in ("sumtree.py", "train.py", "study/recipe.py", "tests/test_exercises.py",
                    "tests/golden/ex1.npz", "EXERCISES.md", "maps/harbour_12.txt"):
        assert present in names, f"{present} is missing from the copy"
    sea = exercises.make(tmp_path / "sea", only=[10])
    assert (sea / "beyond/sea.py").exists() and (sea / "beyond/plan.py").exists()
    assert not (sea / "beyond/charts.py").exists()
    charts = exercises.make(tmp_path / "charts", only=[11])
    assert (charts / "beyond/charts.py").exists() and not (charts / "beyond/sea.py").exists()
    road = exercises.make(tmp_path / "colreg", only=[12])
    assert (road / "beyond/colreg.py").exists() and (road / "beyond/sea.py").exists()
    assert (road / "maps/seas/imazu/01_head-on.txt").exists(), "the sea EXERCISES.md runs"
    assert "NotImplementedError" in (road / "beyond/colreg.py").read_text()


def test_a_copy_without_the_sea_refuses_a_sea_in_one_line(tmp_path):
    copy = exercises.make(tmp_path / "lab", only=[1])
    shutil.copy(ROOT / "maps/seas/harbour_12.txt", copy / "sea.txt")
    proc = subprocess.run([sys.executable, "train.py", "--map", "sea.txt"], cwd=copy,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "exercise 10" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_grade_refuses_in_a_student_copy(tmp_path):
    copy = exercises.make(tmp_path / "lab", only=[1])
    proc = subprocess.run([sys.executable, "exercises.py", "grade", "."], cwd=copy,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "teacher's repository" in proc.stderr, proc.stderr


# ------------------------------------------------------------------------- grading (slow)
def put_solutions_back(copy):
    """The solution's version of every exercise file the copy holds."""
    for name in exercises.SOURCES:
        if (copy / name).exists():
            shutil.copy(ROOT / name, copy / name)


@pytest.mark.slow
def test_grade_trusts_its_own_tests_and_bounds_an_endless_loop(tmp_path):
    """Four submissions graded at once: a copy with nothing done whose tests were all replaced
    by passing ones fails every exercise; a copy with the solutions put back passes every one;
    a copy with an endless loop in exercise 7 fails that one, timed out, in bounded time; a
    folder with a file that does not import, and a path that is no folder, get one line each.
    The CSV has a row per submission and a column per exercise."""
    cheat = exercises.make(tmp_path / "cheat")
    for test in (cheat / "tests").glob("test_*.py"):
        test.write_text("def test_ok():\n    assert True\n")
    (cheat / "pytest.ini").write_text("[pytest]\naddopts = -p no:cacheprovider\n")
    done = exercises.make(tmp_path / "done")
    put_solutions_back(done)
    loop = exercises.make(tmp_path / "loop")
    put_solutions_back(loop)
    agent = (loop / "agent.py").read_text()
    agent = re.sub(r"^(\s*)(# EXERCISE 7:.*\n)", r"\1\2\1while True:  # a student's endless loop\n"
                   r"\1    pass\n", agent, count=1, flags=re.M)  # fmt: skip
    (loop / "agent.py").write_text(agent)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "sumtree.py").write_text("def oops(:\n")
    subs = [cheat, done, loop, broken, tmp_path / "nothing-here"]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(ROOT / "exercises.py"), "grade", *map(str, subs),
                           "--csv", str(tmp_path / "grades.csv"), "--timeout", "10"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    seconds = time.perf_counter() - t0
    out = proc.stdout
    assert proc.returncode == 0, proc.stderr
    for n in ALL:
        assert f"{cheat}: exercise {n}: FAILED" in out, f"the cheat passes exercise {n}:\n{out}"
        assert f"{done}: exercise {n}: passed" in out, f"the solution fails exercise {n}:\n{out}"
    assert f"{loop}: exercise 7: FAILED  timed out after 10 s" in out, out
    assert f"{loop}: {len(ALL) - 1}/{len(ALL)} exercises pass" in out, out
    assert len([x for x in out.splitlines() if x.startswith(f"{broken}:")]) == 1, out
    assert f"{broken}: does not import: SyntaxError" in out, out
    assert f"{tmp_path / 'nothing-here'}: not a folder" in out, out
    assert seconds < 300, f"grading took {seconds:.0f} s"
    rows = {r["submission"]: r for r in csv.DictReader(open(tmp_path / "grades.csv"))}
    assert rows[str(done)]["passed"] == str(len(ALL)) and rows[str(cheat)]["passed"] == "0"
    assert rows[str(loop)]["ex7"] == "failed" and rows[str(loop)]["ex6"] == "passed"
    assert rows[str(broken)]["problem"].startswith("does not import")


@pytest.mark.slow
def test_a_copy_with_the_solutions_put_back_trains_map_2(tmp_path):
    """train.py --map 2 --algo dueling in a student copy whose exercises are done: the optimal
    route, and a first line that names what differs from section III-C."""
    copy = exercises.make(tmp_path / "lab", only=[1, 2, 3, 4, 5, 6, 7, 8, 9])
    put_solutions_back(copy)
    proc = subprocess.run([sys.executable, "train.py", "--map", "2", "--algo", "dueling",
                           "--quiet"], cwd=copy, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert "unlike the paper's section III-C" in first and "hidden 128 128 (50 20)" in first, first
    assert "greedy route: 18 moves; BFS optimum: 18 moves" in proc.stdout, proc.stdout
