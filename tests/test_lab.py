"""The lab as a teacher runs it: session copies that show no answer of that session or a later
one, a leak rule that compares code by tokens and sees an answer however it is spelled, a copy
whose documents resolve inside it, and a grader that trusts only the teacher's tests, hidden
ones included, and says enough to send back.
"""

import csv
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import exercises
import lab.copy
import lab_leaks

ROOT = exercises.ROOT
ALL = list(exercises.all_exercises())
SESSIONS = exercises.SESSIONS
REWRITE = ("the rules of the road (beyond/colreg.py) are being rewritten in a change of their own, "
           "which makes their docstrings keep the token rule; make warns until then")  # fmt: skip


@pytest.fixture(scope="module")
def full_copy(tmp_path_factory):
    return exercises.make(tmp_path_factory.mktemp("lab") / "lab")


@pytest.fixture(scope="module")
def full_copy_leaks(full_copy):
    return exercises.leaks(full_copy)


@pytest.fixture(scope="module")
def session_copies(tmp_path_factory):
    """{k: the copy made for session k}."""
    where = tmp_path_factory.mktemp("sessions")
    return {k: exercises.make(where / f"lab{k}", session=k) for k in SESSIONS}


def later(k):
    """The exercises of session k and of every session after it."""
    return {n for j, ns in SESSIONS.items() if j >= k for n in ns}


def bodies(text, path):
    """{n: [the text of each fenced body of exercise n]}."""
    lines, found = text.splitlines(), {}
    for n, _, _, _, first, last in exercises.find_exercises(text, path):
        found.setdefault(n, []).append("\n".join(lines[first : last - 1]))
    return found


# ------------------------------------------------------------------------- the leak rule
def test_every_exercise_has_expressions_to_look_for():
    """The rule can fail: each exercise's body has expressions it would recognise."""
    units = lab_leaks.answer_units(ROOT, exercises.SOURCES, exercises.find_exercises)
    assert sorted(units) == ALL and all(units[n] for n in ALL), units


@pytest.mark.parametrize(
    "n", [pytest.param(n, marks=pytest.mark.xfail(reason=REWRITE)) if n in exercises.CONFORMING
          else n for n in ALL],
)  # fmt: skip
def test_a_fresh_copy_shows_no_expression_of_the_exercise(full_copy_leaks, n):
    """Every text file of a copy with all twelve to do, by tokens, with no minimum length."""
    found = [(f, unit) for m, f, unit in full_copy_leaks if m == n]
    assert not found, f"the copy shows {len(found)} expression(s) of exercise {n}: {found[:5]}"


PLANTED = [
    ("message.py", "MESSAGE = 'out = x @ W + b, so dx = dout @ W.T'\n", 4, "in a failure message"),
    ("helper.py", "def ref(val, adv):\n    return val + (adv -\n        adv.mean(axis=1,  "
     "keepdims=True))\n", 5, "renamed and split over lines"),
    ("hint.md", "The gradient is 0 unless `x > 0`.\n", 4, "in a Markdown code span, 3 tokens"),
    ("note.txt", "# go right where v >= left_sum\n", 2, "in a comment"),
    ("pad.py", "g = np.pad(self.grid, R, constant_values=True)\n", 11, "a helper's line"),
    ("formula.py", "p = (np.abs(d) + self.priority_eps) ** self.alpha\n", 3, "renamed argument"),
]  # fmt: skip


def test_the_rule_sees_an_answer_however_it_is_spelled(full_copy):
    for name, *_ in PLANTED:
        (full_copy / name).write_text(_[0])
    try:
        found = {(m, f) for m, f, _ in exercises.leaks(full_copy)}
    finally:
        for name, *_ in PLANTED:
            (full_copy / name).unlink()
    for name, text, n, how in PLANTED:
        assert (n, name) in found, f"an answer of exercise {n} {how} is not seen: {text!r}"


def test_the_rule_sees_the_solution_pasted_back_and_make_refuses_it(tmp_path, monkeypatch):
    """The cheapest leak: the solution's own file in the copy; and make refuses a copy whose
    README would quote an answer."""
    copy = exercises.make(tmp_path / "lab", session=3)
    shutil.copy(ROOT / "sumtree.py", copy / "sumtree.py")
    assert {1, 2, 3} <= {n for n, f, _ in exercises.leaks(copy, {1, 2, 3}) if f == "sumtree.py"}
    monkeypatch.setattr(lab.copy, "student_readme", lambda *a: "Use `go_right = v >= left_sum`.")
    with pytest.raises(ValueError, match="README.md"):
        exercises.make(tmp_path / "again", session=3)


def test_idioms_are_not_answers():
    """What the hints and the scaffolding may say: look-ups, calls on names, size arithmetic,
    tests for None; a renamed unit needs an operator and more than one operation."""
    units = lab_leaks.answer_units(ROOT, exercises.SOURCES, exercises.find_exercises)
    shown = {" ".join(t) for kept in units.values() for t, _ in kept}
    for idiom in ("MOVES [ action ]", "self . q_values ( obs )", "2 * R + 1", "heading is None"):
        assert idiom not in shown, f"{idiom!r} is looked for, but it answers nothing"
    assert "dout @ W . T" in shown and "x > 0" in shown


# ------------------------------------------------------------------------- session copies
def test_a_session_copy_holds_earlier_sessions_solved_and_nothing_of_its_own_or_later(
    session_copies,
):
    """Each session's copy: the exercises of the sessions before it solved as in the teacher's
    files, those of that session and later ones stubs, and no expression of them anywhere."""
    for k, copy in session_copies.items():
        todo = later(k)
        for name in exercises.SOURCES:
            if not (copy / name).exists():
                continue
            mine, theirs = bodies((copy / name).read_text(), name), bodies((ROOT / name).read_text(), name)
            for n, texts in mine.items():
                if n in todo:
                    assert all("raise NotImplementedError" in t for t in texts), (k, n)
                else:
                    assert texts == theirs[n], f"session {k}'s copy: exercise {n} is not solved"
        found = [x for x in exercises.leaks(copy, todo) if x[0] not in exercises.CONFORMING]
        assert not found, f"session {k}'s copy shows {found[:3]}"
        assert (copy / exercises.MARKER).read_text().split(":")[1].split() == [
            str(n) for n in SESSIONS[k]]  # fmt: skip
        titles = re.findall(r"^## Exercise (\d+):", (copy / "EXERCISES.md").read_text(), re.M)
        assert [int(t) for t in titles] == list(SESSIONS[k]), (k, titles)
        rows = re.findall(r"^\| (\d+) \|", (copy / "README.md").read_text(), re.M)
        assert [int(r) for r in rows] == list(SESSIONS[k]), (k, rows)


def test_beyond_comes_only_with_its_session(session_copies):
    for k, copy in session_copies.items():
        here = {p.relative_to(copy).as_posix() for p in copy.rglob("*") if p.is_file()}
        beyond = {"beyond/sea.py", "beyond/charts.py", "beyond/colreg.py"}
        assert (beyond <= here) if k == 4 else not (beyond & here), (k, sorted(beyond & here))
        for absent in ("tests/mistakes.py", "tests/test_hidden.py", "tests/lab_leaks.py",
                       "tests/lab_grading.py", "tests/golden_hidden/ex1.npz", "docs/teaching.md",
                       "experiments/sweep.py", "benchmarks/speed.py"):  # fmt: skip
            assert absent not in here, f"{absent} is in session {k}'s copy"


# Files a run writes, which a fresh copy does not yet hold.
WRITTEN = {"curves.png", "values.png", "sea.gif", "route.png"}
NAMED = re.compile(r"(?<![\w/.-])((?:[\w-]+/)*[\w-]+\.(?:py|md|txt|ini|npz|csv|json))(?![\w/])")


def test_every_file_a_copy_s_documents_name_is_in_the_copy(session_copies, full_copy):
    """Every Markdown link and every file name in the copy's documents resolves inside it."""
    for copy in [*session_copies.values(), full_copy]:
        for doc in copy.rglob("*.md"):
            text = doc.read_text()
            for target in re.findall(r"\]\(([^)#\s]+)", text):
                assert (doc.parent / target).exists(), f"{doc.name} links to {target}"
            for name in NAMED.findall(text):
                assert (copy / name).exists() or Path(name).name in WRITTEN, (
                    f"{doc.relative_to(copy)} names {name}, which {copy.name} does not hold"
                )


def test_a_copy_s_pages_are_the_student_s(full_copy):
    """EXERCISES.md starts with the student's part and holds nothing of the teacher's; the
    README says how to set up and check, and how long each exercise's run takes."""
    text = (full_copy / "EXERCISES.md").read_text()
    assert text.startswith("# Lab:") and "For the teacher" not in text
    assert "exercises.py make" not in text and "exercises.py grade" not in text
    teacher = (ROOT / "EXERCISES.md").read_text()
    assert teacher.index("## Exercise 1:") < teacher.index(exercises.TEACHER_PART.strip())
    readme = (full_copy / "README.md").read_text()
    for needed in ("pip install -r requirements.txt", "python exercises.py check", "| 12 |"):
        assert needed in readme, needed
    assert not re.search(r"TIME\d", readme), "a time in the README was never measured"


def test_exercise_5_s_stub_says_it_returns_a_pair(session_copies):
    stub = (session_copies[1] / "network.py").read_text()
    assert "-> (q, cache)" in stub


def test_a_copy_without_the_sea_refuses_a_sea_in_one_line(session_copies):
    copy = session_copies[3]
    shutil.copy(ROOT / "maps/seas/harbour_12.txt", copy / "sea.txt")
    proc = subprocess.run([sys.executable, "train.py", "--map", "sea.txt"], cwd=copy,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    (copy / "sea.txt").unlink()
    assert proc.returncode == 2 and "exercise 10" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_make_and_grade_refuse_what_they_cannot_do(session_copies, tmp_path):
    proc = subprocess.run([sys.executable, "exercises.py", "grade", "."], cwd=session_copies[1],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "teacher's repository" in proc.stderr, proc.stderr
    for args, message in ((["make", str(tmp_path / "a"), "--session", "9"], "no session 9"),
                          (["make", str(tmp_path / "b"), "--session", "1", "--only", "2"],
                           "not allowed with"),
                          (["grade", str(tmp_path), "--only", "13"], "no exercise [13]")):  # fmt: skip
        proc = subprocess.run([sys.executable, str(ROOT / "exercises.py"), *args],
                              capture_output=True, text=True, timeout=60)  # fmt: skip
        assert proc.returncode == 2 and message in proc.stderr, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) <= 2, proc.stderr  # usage, then the error


# ------------------------------------------------------------------------- grading (slow)
def put_solutions_back(copy, numbers=None):
    """The solution's version of every exercise file the copy holds (or of the files of
    exercises `numbers`)."""
    places = exercises.all_exercises()
    names = exercises.SOURCES if numbers is None else {f for n in numbers for f, *_ in places[n]}
    for name in names:
        if (copy / name).exists():
            shutil.copy(ROOT / name, copy / name)


def linear_sum_tree(copy):
    """The two slow answers, right in their results: an update that rebuilds every parent and
    a find that searches the cumulative sum of the leaves."""
    text = (ROOT / "sumtree.py").read_text()
    fences = exercises.find_exercises(text, "sumtree.py")
    lines = text.splitlines(keepends=True)
    slow = {
        1: "        tree[idx + self.size] = p\n"
           "        for k in range(self.size - 1, 0, -1):\n"
           "            tree[k] = tree[2 * k] + tree[2 * k + 1]\n",
        2: "        leaves = self.nodes[self.size :]\n"
           "        leaf = np.minimum(np.searchsorted(np.cumsum(leaves), v, side='right'),\n"
           "                          self.size - 1)\n"
           "        if skip_empty:\n"
           "            leaf = np.minimum(leaf, np.flatnonzero(leaves)[-1])\n"
           "        return np.asarray(leaf)\n",
    }  # fmt: skip
    for n, _, _, _, first, last in reversed(fences):
        if n in slow:
            lines[first : last - 1] = [slow[n]]
    (copy / "sumtree.py").write_text("".join(lines))


@pytest.mark.slow
def test_grade_trusts_its_own_tests_and_says_what_failed(tmp_path):
    """Six submissions graded at once: a copy whose tests were all replaced by passing ones
    fails every exercise; the solutions pass every one; an endless loop in exercise 7 fails
    that one, timed out; a syntax error in sumtree.py fails exercises 1-3 with its file and line
    and the others are graded; a linear sum tree passes the copy's own tests of exercises 1 and
    2 but not the grade; a path that is no folder gets one line. The CSV holds each exercise's
    whole first failure, and each submission gets a feedback file."""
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
    broken = exercises.make(tmp_path / "broken")
    put_solutions_back(broken)
    (broken / "sumtree.py").write_text("import numpy as np\n\n\ndef oops(:\n")
    linear = exercises.make(tmp_path / "linear")
    put_solutions_back(linear)
    linear_sum_tree(linear)
    own = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "ex1 or ex2",
                          "-p", "no:cacheprovider"], cwd=linear, capture_output=True, text=True,
                         timeout=300)  # fmt: skip
    assert own.returncode == 0, f"the linear tree fails the copy's own tests:\n{own.stdout}"
    subs = [cheat, done, loop, broken, linear, tmp_path / "nothing-here"]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(ROOT / "exercises.py"), "grade", *map(str, subs),
                           "--csv", str(tmp_path / "grades.csv"), "--timeout", "10",
                           "--feedback", str(tmp_path / "notes")],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    seconds = time.perf_counter() - t0
    out = proc.stdout
    assert proc.returncode == 0, proc.stderr
    for n in ALL:
        assert f"{cheat}: exercise {n}: FAILED" in out, f"the cheat passes exercise {n}:\n{out}"
        assert f"{done}: exercise {n}: passed" in out, f"the solution fails exercise {n}:\n{out}"
        assert f"{linear}: exercise {n}: " + ("FAILED" if n in (1, 2) else "passed") in out, out
        assert f"{broken}: exercise {n}: " + ("FAILED  sumtree.py:4: does not import: "
                                              "SyntaxError" if n <= 3 else "passed") in out, out
    assert f"{loop}: exercise 7: FAILED  timed out after 10 s" in out, out
    assert f"{loop}: {len(ALL) - 1}/{len(ALL)} exercises pass" in out, out
    assert f"{tmp_path / 'nothing-here'}: not a folder" in out, out
    assert seconds < 300, f"grading took {seconds:.0f} s"
    rows = {r["submission"]: r for r in csv.DictReader(open(tmp_path / "grades.csv"))}
    assert rows[str(done)]["passed"] == str(len(ALL)) and rows[str(cheat)]["passed"] == "0"
    assert rows[str(loop)]["ex7"] == "failed" and rows[str(loop)]["ex6"] == "passed"
    assert rows[str(loop)]["ex7 message"] == "timed out after 10 s"
    assert rows[str(broken)]["ex1 message"].startswith("sumtree.py:4: does not import")
    message = rows[str(linear)]["ex1 message"]
    assert "touched" in message and len(message) > 200, f"not the whole message: {message!r}"
    notes = tmp_path / "notes"
    assert {p.name for p in notes.iterdir()} == {f"{Path(s).name}.txt" for s in subs}
    note = (notes / "linear.txt").read_text()
    assert message.splitlines()[0] in note and "some of which your copy does not hold" in note


@pytest.mark.slow
def test_an_untouched_session_copy_grades_0_of_its_session(session_copies):
    counts, kind = exercises.expected_counts(), exercises.available()  # as a teacher grades
    for k, copy in session_copies.items():
        problem, results = exercises.grade_one(copy, counts, 30, SESSIONS[k], kind)
        assert problem is None and list(results) == list(SESSIONS[k]), (k, problem, results)
        assert not any(p for p, _ in results.values()), f"session {k}: {results}"


@pytest.mark.slow
def test_the_teacher_s_test_counts_are_kept_and_count_the_hidden_tests():
    counts = exercises.expected_counts()
    t0 = time.perf_counter()
    assert exercises.expected_counts() == counts
    assert time.perf_counter() - t0 < 1.0, "the counts are not kept"
    mine = subprocess.run([sys.executable, "-m", "pytest", exercises.EXERCISE_TESTS, "-m", "ex1",
                           "--collect-only", "-q", "-p", "no:cacheprovider"], cwd=ROOT,
                          capture_output=True, text=True).stdout  # fmt: skip
    assert counts[1] > sum("::" in x for x in mine.splitlines()), "the hidden tests are not counted"


SESSION_RUNS = {
    1: [["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_network.py"]],
    2: [["train.py", "--map", "2", "--no-per", "--quiet"]],
    3: [["train.py", "--map", "3", "--algo", "dueling", "--quiet", "--steps", "3000"]],
    4: [["train.py", "--map", "maps/seas/harbour_12.txt", "--quiet", "--steps", "2000"],
        ["train.py", "--map", "2", "--obs", "local", "--no-per", "--quiet", "--steps", "2000"]],
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("k", list(SESSIONS))
def test_the_runs_of_a_session_work_in_its_copy_with_its_exercises_done(tmp_path, k):
    """docs/teaching.md's runs of session k, in session k's copy with only that session's
    exercises put back (a long run is cut short: that it runs is what is checked here; the
    session 2 run must also find the 18-move route)."""
    copy = exercises.make(tmp_path / "lab", session=k)
    put_solutions_back(copy, SESSIONS[k])
    for args in SESSION_RUNS[k]:
        proc = subprocess.run([sys.executable, *args], cwd=copy, capture_output=True, text=True,
                              timeout=300, env=exercises.child_env())  # fmt: skip
        assert proc.returncode == 0, f"{args}: {proc.stdout[-800:]}{proc.stderr[-800:]}"
        if k == 2:
            assert "greedy route: 18 moves; BFS optimum: 18 moves" in proc.stdout, proc.stdout


def test_the_copy_s_charts_read_their_windows_through_exercise_11(session_copies):
    """beyond/charts.py's around (a padded slice: exercise 11's answer for one cell) stays with
    the teacher; the copy holds around_by_window in its place, which gives the same numbers."""
    from beyond import charts

    rng = np.random.default_rng(0)
    for _ in range(20):
        values = rng.choice([0.0, charts.UNSEEN, 1.0], tuple(rng.integers(2, 9, 2)))
        for beyond, radius in ((0.0, 1), (1.0, 2), (0.5, 3)):
            for cell in np.ndindex(values.shape):
                assert np.array_equal(charts.around_by_window(values, cell, radius, beyond),
                                      charts.around(values, cell, radius, beyond)), cell  # fmt: skip
    text = (session_copies[4] / "beyond/charts.py").read_text()
    assert "np.pad" not in text and "around_by_window" not in text and "def around(" in text
