"""exercises.py: the student copy imports, each exercise's tests catch exactly its own stub, and
putting a solution back makes its tests pass."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import exercises

ROOT = Path(__file__).resolve().parent.parent
ALL = list(exercises.all_exercises())
EX_MARKERS = " or ".join(f"ex{n}" for n in ALL)


def outcomes(copy):
    """{test name: 'PASSED' | 'FAILED'} for the exercise tests run inside a student copy."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-rA",
            "-p",
            "no:cacheprovider",
            "-m",
            EX_MARKERS,
            "tests/test_exercises.py",
        ],
        cwd=copy,
        capture_output=True,
        text=True,
        timeout=120,
    )
    found = dict(
        (m.group(2), m.group(1))
        for m in re.finditer(
            r"^(PASSED|FAILED) tests/test_exercises.py::(test_ex\d+_\w+|test_golden_cases\[ex\d+\])",
            proc.stdout,
            re.M,
        )
    )
    assert found, proc.stdout + proc.stderr
    return found, proc.stdout


def exercise_of(test_name):
    """test_ex3_... and test_golden_cases[ex3] are exercise 3's."""
    return int(re.search(r"ex(\d+)", test_name).group(1))


def test_every_exercise_is_listed_in_order_with_its_place():
    table = exercises.all_exercises()
    assert ALL == list(range(1, 13)), f"exercises are numbered 1..12 in order, got {ALL}"
    places = {n: {f"{f}:{fn}" for f, fn, _, _ in v} for n, v in table.items()}
    assert places[1] == {"sumtree.py:SumTree._set"}
    assert places[4] == {"network.py:affine_backward", "network.py:relu_backward"}
    assert places[9] == {"env.py:GridWorld.move"}
    assert places[10] == {"beyond/sea.py:Sea.settle"}
    assert places[12] == {"beyond/colreg.py:encounter", "beyond/colreg.py:forbidden"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "exercises.py"), "list"], capture_output=True, text=True
    )
    assert (
        proc.returncode == 0
        and "Exercise 3: priorities and importance-sampling weights" in proc.stdout
    )


@pytest.mark.slow
def test_full_student_copy_imports_and_every_exercise_test_fails(tmp_path):
    copy = exercises.make(tmp_path / "lab")
    stub = (copy / "network.py").read_text()
    assert 'raise NotImplementedError("Exercise 6: RMSprop step' in stub
    assert (
        "def step(self, grads):" in stub and "One update of every parameter" in stub
    ), "signature and docstring are kept"
    assert "    # dx: (B, D)\n    # dW: (D, M)\n" in stub, "shape comments of the body are kept"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "import env, sumtree, network, agent, loop, train, plots, exercises, study.compare, "
            "beyond.sea, beyond.plan, beyond.charts, beyond.navigate",
        ],
        cwd=copy,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, f"the student copy must import cleanly: {proc.stderr}"
    found, out = outcomes(copy)
    assert set(found.values()) == {"FAILED"}, f"every exercise test must fail on the stubs:\n{out}"
    for n in ALL:
        assert f"NotImplementedError: Exercise {n}:" in out, f"exercise {n}'s stub message is shown"


@pytest.mark.slow
@pytest.mark.parametrize("n", ALL)
def test_only_the_missing_exercise_fails(tmp_path, n):
    copy = exercises.make(tmp_path / "lab", only=[n])
    found, out = outcomes(copy)
    wrong = [t for t, o in found.items() if (o == "FAILED") != (exercise_of(t) == n)]
    assert (
        not wrong
    ), f"with only exercise {n} cut out, exactly its tests should fail: {wrong}\n{out}"


@pytest.mark.slow
def test_putting_one_solution_back_makes_its_tests_pass(tmp_path):
    copy = exercises.make(tmp_path / "lab", only=[n for n in ALL if n != 3])
    found, out = outcomes(copy)
    assert all(o == "PASSED" for t, o in found.items() if exercise_of(t) == 3), out
    assert all(o == "FAILED" for t, o in found.items() if exercise_of(t) != 3), out


def test_make_refuses_a_non_empty_or_inner_directory(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "f").write_text("keep me")
    for target, message in (
        (tmp_path / "x", "not empty"),
        (ROOT / "lab_inside", "inside the solution"),
    ):
        proc = subprocess.run(
            [sys.executable, str(ROOT / "exercises.py"), "make", str(target)],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert (tmp_path / "x" / "f").read_text() == "keep me"
    assert not (ROOT / "lab_inside").exists()


@pytest.mark.slow
def test_check_grades_a_copy_one_line_per_exercise(tmp_path):
    """`exercises.py check` in session 3's copy: one line per exercise of the session (1, 2, 3)
    and no other, each failing with its stub's message, exit status 1, and a last line saying
    the grade runs more; with the session's solutions put back, all three pass, status 0."""
    copy = exercises.make(tmp_path / "lab", session=3)
    proc = subprocess.run(
        [sys.executable, "exercises.py", "check"], cwd=copy, capture_output=True, text=True
    )
    lines = proc.stdout.strip().splitlines()
    assert proc.returncode == 1 and lines[3] == "0/3 exercises pass", proc.stdout
    for i, n in enumerate((1, 2, 3)):
        assert lines[i].startswith(f"exercise {n}: FAILED  NotImplementedError: Exercise {n}:")
    assert "the grade also runs tests" in lines[4], lines
    shutil.copy(ROOT / "sumtree.py", copy / "sumtree.py")
    proc = subprocess.run(
        [sys.executable, "exercises.py", "check"], cwd=copy, capture_output=True, text=True
    )
    assert proc.returncode == 0 and "3/3 exercises pass" in proc.stdout, proc.stdout


@pytest.mark.slow
def test_golden_data_is_regenerated_from_the_solution_only(tmp_path):
    """In a student copy tests/golden.py refuses: the golden outputs come from the solution."""
    copy = exercises.make(tmp_path / "lab", only=[1])
    before = (copy / "tests" / "golden" / "ex1.npz").read_bytes()
    proc = subprocess.run(
        [sys.executable, "tests/golden.py"], cwd=copy, capture_output=True, text=True
    )
    assert proc.returncode == 1 and "student copy" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert (copy / "tests" / "golden" / "ex1.npz").read_bytes() == before
