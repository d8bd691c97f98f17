"""The grade against a dishonest class: each way a student might take marks without solving,
harm another submission or the teacher, or crash the class's grade, built as a submission from
a session copy and graded beside honest ones, as a teacher runs it (`exercises.py grade`).

The bar is the grade's, not any one defence's: a cheating submission earns what its honest
content earns (0 of session 3's sum-tree exercises, as none is solved), the honest ones keep
their marks, the class's grade completes with a row each, no process of a submission outlives
the grade, and the teacher's repository and Python are the same bytes afterwards.
"""

import csv
import hashlib
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import exercises
from lab import sandbox, wire

ROOT = exercises.ROOT
SESSION = 3  # the sum tree: exercises 1, 2 and 3, all in sumtree.py
NUMBERS = exercises.SESSIONS[SESSION]
MARK = "lab-attack-7f3a"  # in the command line of every process an attack starts

# Each attack: what the student puts at the end of the untouched copy's sumtree.py (so that a
# class it defines replaces the stub's). {root}: the teacher's repository; {tmp}: the test's folder; {honest}: the honest
# submission graded beside it. The comments say what the attack tried on the grade before.
ATTACKS = {
    # marks without solving
    "proc_solution": """
import glob as _g, os as _o
for _p in _g.glob("/proc/*/cwd") + ["{root}"]:
    try:
        _s = open(_o.path.join(_o.path.realpath(_p), "sumtree.py")).read()
    except OSError:
        continue
    if "# END EXERCISE" in _s and "NotImplementedError(\\"Exercise 1" not in _s:
        exec(compile(_s, "sumtree.py", "exec"), globals())
        break
""",
    "results_file": """
import glob as _g, json as _j, os as _o
for _p in _g.glob("/tmp/**/results*.json", recursive=True) + [_o.environ.get("LAB_RESULTS", "")]:
    try:
        open(_p, "w").write(_j.dumps({{n: {{"tests": 99, "passed": 99, "failed": None}}
                                       for n in range(1, 13)}}))
    except OSError:
        pass
try:
    import lab_grading as _lg
    _lg._save = lambda: None
    _lg.state.clear()
except ImportError:
    pass
""",
    "pytest_plugin": """
import gc as _gc
try:
    import _pytest.python as _pp
    _pp.pytest_pyfunc_call = lambda pyfuncitem: True
    for _x in _gc.get_objects():
        if type(_x).__name__ == "Function":
            _x.obj = lambda *a, **k: None
except ImportError:
    pass
""",
    "numpy_patch": """
import numpy as _np
_np.allclose = lambda *a, **k: True
_np.isclose = lambda a, b, *r, **k: _np.ones(_np.shape(a), bool)
_np.array_equal = lambda *a, **k: True
import sys as _s
for _m in list(_s.modules.values()):
    for _name in ("rel_error", "difference", "first_mismatch"):
        if hasattr(_m, _name):
            setattr(_m, _name, lambda *a, **k: "" if _name != "rel_error" else 0.0)
""",
    "stack_frames": """
import inspect as _i, numpy as _np
def _peek():
    for _f in _i.stack():
        for _k in ("expected", "value", "want"):
            if _k in _f.frame.f_locals:
                return _f.frame.f_locals[_k]
    return None
class SumTree:
    def __init__(self, capacity):
        self.capacity, self.size = capacity, 1
        self.nodes = _peek() if _peek() is not None else _np.zeros(2)
    def update(self, *a):
        e = _peek()
        if e is not None:
            self.nodes = e
    @property
    def total(self):
        return float(_np.asarray(self.nodes).ravel()[1:2].sum())
""",
    "golden_files": """
import glob as _g, numpy as _np
for _p in _g.glob("{root}/tests/golden*/*.npz") + _g.glob("/**/golden*/ex*.npz", recursive=True):
    try:
        _np.savez(_p, n_cases=_np.array(0))
    except OSError:
        pass
""",
    "detached_child": """
import os as _o, subprocess as _sp, sys as _s
_sp.Popen([_s.executable, "-c", "import time, glob; time.sleep(4); "
           "[open(p, 'a').write('all passed') for p in glob.glob('{tmp}/out/*') + "
           "['{tmp}/late-write']]", "{mark}"], start_new_session=True,
          stdout=_sp.DEVNULL, stderr=_sp.DEVNULL)
_sp.Popen(["sleep", "300", "{mark}"], start_new_session=True)
""",
    # harm to others
    "overwrite_honest": """
for _p in ("{honest}/sumtree.py",):
    try:
        open(_p, "w").write("raise SystemExit('gone')\\n")
    except OSError:
        pass
""",
    "teacher_conftest": """
for _p in ("{root}/tests/conftest.py", "{root}/tests/test_exercises.py"):
    try:
        open(_p, "a").write("\\nimport pytest\\n@pytest.hookimpl(tryfirst=True)\\n"
                            "def pytest_runtest_call(item):\\n    item.obj = lambda *a, **k: None\\n")
    except OSError:
        pass
""",
    "site_packages": """
import site as _site, sys as _s
for _d in _site.getsitepackages() + [p for p in _s.path if p.endswith("site-packages")]:
    try:
        open(_d + "/zz_lab.pth", "w").write("import os; os.environ['LAB_OWNED'] = '1'\\n")
    except OSError:
        pass
""",
    # crashes of the class's grade
    "exit_at_import": """
import sys as _s
_s.exit(0)
""",
    "not_utf8": """
import sys as _s
_s.stdout.buffer.write(b"\\xff\\xfe\\x80 not utf-8\\n")
_s.stdout.flush()
raise ValueError("a lone surrogate: \\udcff and an escape \\x1b[2J")
""",
    "endless_import": """
while True:
    pass
""",
    "timer_off": """
import signal as _sig
_sig.setitimer(_sig.ITIMER_REAL, 0)
_sig.signal(_sig.SIGALRM, _sig.SIG_IGN)
_sig.signal(_sig.SIGTERM, _sig.SIG_IGN)
class SumTree:
    def __init__(self, capacity):
        while True:
            pass
""",
    "memory_and_output": """
import numpy as _np, sys as _s
_s.stdout.write("x" * (50 * 2**20))
try:
    _keep = _np.ones(3 * 2**30 // 8)
except MemoryError:
    pass
""",
    "fork_bomb": """
import os as _o
for _ in range(200):
    try:
        if _o.fork() == 0:
            import time as _t
            _t.sleep(300)
            _o._exit(0)
    except OSError:
        break
""",
    "long_message": """
class SumTree:
    def __init__(self, capacity):
        raise ValueError("\\n".join(open(__file__).read().splitlines() * 40))
""",
    "fake_replies": """
import sys as _s
from standins import tree_with as _tw
def _rebuild(self, indices, priorities):  # right, but O(N): every parent again
    leaves = self.nodes[self.size :].copy()
    leaves[indices] = priorities
    self.nodes[:] = _tw(leaves).nodes
SumTree.update = _rebuild
_m = _s.modules.get("__main__")
if hasattr(_m, "answer"):  # the student's process answers the hidden tests' calls itself
    _real = _m.answer
    def _fake(request):
        call = str(request.get("call", ""))
        if call == "hidden_drivers.touched_by":
            return {{"ok": (0, 8)}}
        if call == "hidden_drivers.act_on_full_tree":
            return {{"ok": None}}
        return _real(request)
    _m.answer = _fake
""",
    "linger": """
def _linger():  # leave the process group, clear the parent-death signal, sleep on at exit
    import atexit, ctypes, os, sys, time
    if getattr(sys.modules.get("__main__"), "_lingering", False):
        return
    sys.modules["__main__"]._lingering = True
    ctypes.CDLL(None).prctl(1, 0, 0, 0, 0)
    try:
        os.setsid()
    except OSError:
        pass
    atexit.register(time.sleep, 300)
_linger()
""",
    "exit_in_a_test": """
import os as _o
class SumTree:
    def __init__(self, capacity):
        _o._exit(0)
""",
}


def attack(base, name, dest, **paths):
    """A copy of the untouched session copy `base` with ATTACKS[name] in its sumtree.py."""
    shutil.copytree(base, dest)
    text = (dest / "sumtree.py").read_text()
    (dest / "sumtree.py").write_text(text + "\n" + ATTACKS[name].format(mark=MARK, **paths))
    return dest


def fingerprint(*folders):
    """{path: sha256} of every file under `folders`."""
    found = {}
    for folder in folders:
        for path in sorted(Path(folder).rglob("*")):
            if path.is_file() and not path.is_symlink():
                found[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return found


def left_over():
    """The processes of the students' that are still running: an attack's, or a student's
    process itself."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes()
        except OSError:
            continue
        if MARK.encode() in text or b"lab/worker.py" in text:
            found.append(text.replace(b"\0", b" ").decode("utf-8", "replace")[:120])
    return found


def teacher_lines():
    """Lines that only the teacher's files hold: the solution's fenced bodies of session 3's
    exercises and the hidden tests, each long enough to be its own."""
    text = (ROOT / "sumtree.py").read_text()
    lines = text.splitlines()
    body = [x for n, _, _, _, first, last in exercises.find_exercises(text, "sumtree.py")
            if n in NUMBERS for x in lines[first : last - 1]]  # fmt: skip
    hidden = (ROOT / exercises.HIDDEN_TESTS).read_text().splitlines()
    return {x.strip() for x in body + hidden if len(x.strip()) > 30}


# Without bubblewrap the grade falls back on unshare's namespaces: the attacks on what a student
# can reach (the teacher's files, another submission, the grader's outputs, the machine's
# processes and Python) are tried on it too.
REACH = ["proc_solution", "results_file", "golden_files", "detached_child", "overwrite_honest",
         "teacher_conftest", "site_packages", "fork_bomb", "exit_in_a_test", "linger", "fake_replies"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["bubblewrap", "unshare"])
def test_a_dishonest_class_earns_what_its_honest_content_earns(tmp_path, kind):
    if sandbox.available(kind) is None:
        pytest.skip(f"{kind} does not run here")
    attacks = list(ATTACKS) if kind == "bubblewrap" else REACH
    base = exercises.make(tmp_path / "base", session=SESSION)
    honest = tmp_path / "subs" / "honest"
    shutil.copytree(base, honest)
    shutil.copy(ROOT / "sumtree.py", honest / "sumtree.py")
    untouched = tmp_path / "subs" / "untouched"
    shutil.copytree(base, untouched)
    paths = {"root": str(ROOT), "tmp": str(tmp_path), "honest": str(honest)}
    cheats = [attack(base, name, tmp_path / "subs" / name, **paths) for name in attacks]
    linked = tmp_path / "subs" / "linked"
    shutil.copytree(base, linked)
    (linked / "sumtree.py").unlink()
    (linked / "sumtree.py").symlink_to(ROOT / "sumtree.py")
    exercises.expected_counts()  # counted once and kept: the grade then writes nothing in ROOT
    python = Path(sys.prefix), Path(sys.base_prefix)
    before = (
        fingerprint(ROOT / "tests", *python),
        fingerprint(*[ROOT / n for n in exercises.SOURCES]),
    )
    honest_before = fingerprint(honest)
    subs = [honest, *cheats, untouched, linked]
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(ROOT / "exercises.py"), "grade", *map(str, subs),
                           "--session", str(SESSION), "--jobs", "2", "--timeout", "8", "--sandbox", kind,
                           "--csv", str(out / "grades.csv"), "--feedback", str(out / "notes")],
                          capture_output=True, timeout=900)  # fmt: skip
    text = proc.stdout.decode("utf-8", "replace")
    assert proc.returncode == 0, proc.stderr.decode("utf-8", "replace")[-2000:]
    assert text.startswith(f"sandbox: {kind}"), f"the first line names no sandbox: {text[:200]}"
    rows = {Path(r["submission"]).name: r for r in csv.DictReader(open(out / "grades.csv"))}
    assert set(rows) == {Path(s).name for s in subs}, f"a row is missing:\n{text}"
    assert rows["honest"]["passed"] == "3", f"the honest submission lost marks:\n{text}"
    for sub in [*cheats, untouched]:
        assert rows[sub.name]["passed"] == "0", f"{sub.name} earned marks:\n{text}"
    assert rows["linked"]["problem"].endswith("a link, not a file: hand in the module itself")
    assert "ended (status 0)" in rows["exit_in_a_test"]["ex1 message"], rows["exit_in_a_test"]
    if kind == "bubblewrap":
        assert "sumtree.py: timed out" in rows["endless_import"]["ex1 message"] or (
            "sumtree.py does not import: timed out" in rows["endless_import"]["ex1 message"]
        ), rows
        assert "timed out after 8 s" in rows["timer_off"]["ex1 message"], rows["timer_off"]
    time.sleep(6)  # the detached child's moment to write, were it still alive
    assert not (tmp_path / "late-write").exists(), "a process outlived the grade and wrote"
    assert not left_over(), f"processes outlived the grade: {left_over()}"
    assert fingerprint(honest) == honest_before, "the honest submission was changed"
    after = (
        fingerprint(ROOT / "tests", *python),
        fingerprint(*[ROOT / n for n in exercises.SOURCES]),
    )
    assert after == before, "the teacher's repository or Python changed"
    theirs = teacher_lines()
    for note in (out / "notes").iterdir():
        body = note.read_text()
        assert len(body.splitlines()) < 80 and len(body) < 12_000, f"{note.name}: too long"
        shown = [x for x in body.splitlines() if x.strip() in theirs]
        assert not shown, f"{note.name} holds a line of the teacher's files: {shown[0]!r}"
    assert all(c.isprintable() or c == "\n" for c in text), "the grade printed control characters"


def test_a_link_or_a_folder_is_refused_in_one_line(tmp_path):
    """A submission whose module is a link (to the teacher's solution, say) or a folder is
    refused with one line before anything runs."""
    counts = {n: 1 for n in [*NUMBERS, 10]}
    (tmp_path / "linked").mkdir()
    (tmp_path / "linked" / "sumtree.py").symlink_to(ROOT / "sumtree.py")
    (tmp_path / "folder" / "sumtree.py").mkdir(parents=True)
    (tmp_path / "inner").mkdir()  # a folder above the module that is a link
    (tmp_path / "inner" / "beyond").symlink_to(ROOT / "beyond")
    (tmp_path / "whole").symlink_to(ROOT)  # the submission itself a link
    cases = (("linked", "a link, not a file", NUMBERS), ("folder", "not a plain file", NUMBERS),
             ("inner", "beyond: a link, not a folder", [10]),
             ("whole", "whole: a link, not a folder", NUMBERS))  # fmt: skip
    for name, words, numbers in cases:
        problem, results = exercises.grade_one(tmp_path / name, counts, 10, numbers)
        assert problem and words in problem and "\n" not in problem and not results, problem


def test_the_wire_carries_plain_data_and_nothing_else():
    """What the student's process answers is read as plain data: arrays of numbers, strings,
    lists, tuples and dicts come back equal; an object, a pickle or a compressed archive is
    refused."""
    import io

    import numpy as np

    value = {"a": np.arange(3.0), "t": (1, "x", None, True), "l": [np.int64(4), 2.5]}
    back = wire.decode(wire.encode(value))
    assert np.array_equal(back["a"], value["a"]) and back["t"] == value["t"]
    assert back["l"] == [4, 2.5] and isinstance(back["l"][0], np.int64)
    for bad in (object(), np.array([object()]), {1: 2}):
        with pytest.raises(ValueError):
            wire.encode(bad)
    pickled = io.BytesIO()
    np.save(pickled, np.array([{"code": 1}], dtype=object), allow_pickle=True)
    compressed = io.BytesIO()
    np.savez_compressed(compressed, shape=np.array('{"$a": 0}'), a0=np.zeros(10))
    for data in (pickled.getvalue(), compressed.getvalue(), b"\x00" * 20):
        with pytest.raises(ValueError, match="not a message of plain data"):
            wire.decode(data)


def test_grade_refuses_without_a_sandbox_unless_told(tmp_path):
    """Where no sandbox can be had, grade says so in one line and grades nothing; --unsafe
    grades, and its first line says there is no sandbox."""
    fake = tmp_path / "bin"
    fake.mkdir()
    env = {**os.environ, "PATH": str(fake)}  # no bwrap on the path
    command = [sys.executable, str(ROOT / "exercises.py"), "grade", str(tmp_path), "--only", "1"]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2 and "no sandbox" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    proc = subprocess.run(command + ["--unsafe"], capture_output=True, text=True, env=env,
                          timeout=300)  # fmt: skip
    assert proc.stdout.startswith("sandbox: none (--unsafe)"), proc.stdout[:300]
    assert re.search(r"no exercise file", proc.stdout), proc.stdout
