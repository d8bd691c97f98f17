"""The floors and their layers, read from the source.

The top level holds the paper's concepts and the one script; beyond/ what goes beyond the paper
(the sea, its planner, many charts); the study package beneath them holds what measures. Imports point one way: down the layers, and from the study to the paper,
never from a paper module to the study (train.py, the script on top, is the one exception).
Every `import` and `from ... import` of a project module counts, also one inside a function:
a cycle hidden in a function is still a cycle for a reader following the code.
"""

import ast
import functools
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TOP = sorted(p.stem for p in ROOT.glob("*.py"))
STUDY = sorted(f"study.{p.stem}" for p in (ROOT / "study").glob("*.py") if p.stem != "__init__")
BEYOND = sorted(f"beyond.{p.stem}" for p in (ROOT / "beyond").glob("*.py") if p.stem != "__init__")
LAB = sorted(f"lab.{p.stem}" for p in (ROOT / "lab").glob("*.py") if p.stem != "__init__")
MODULES = TOP + STUDY + BEYOND + LAB
PACKAGES = ("study", "beyond", "lab")

# Each module may import only modules of a lower layer. The paper's core imports nothing of the
# project; the sea builds on env; the study builds on the paper; train.py is the top.
LAYERS = {
    "settings": 0,  # how a setting is declared: the standard library only
    "sumtree": 0,
    "chart": 0,  # the map format and BFS: NumPy only
    "network": 0,
    "beyond.plan": 0,  # the exact optimum of a sea: it reads the Sea it is given
    "lab.fences": 0,  # the lab: where the exercises sit in the solution, their stubs
    "lab.wire": 0,  # plain data over a pipe: NumPy only
    "lab.sandbox": 0,  # where a student's code runs when graded, and its limits
    "lab.copy": 1,  # the student's copy and check
    "lab.worker": 1,  # the student's side of the grade: reads requests, runs the act halves
    "lab.remote": 1,  # the trusted side's end of the pipes to the student's process
    "lab.grade": 2,  # the teacher's grade
    "exercises": 3,  # the lab's command line: it imports settings first, for its version check
    "study.cli": 1,  # flags made from settings fields: a helper the study's modules share
    "env": 1,
    "agent": 2,
    "beyond.colreg": 2,  # the rules of the road: encounters on env's grid, rules per move
    "beyond.sea": 3,
    "beyond.charts": 2,  # many charts, one agent: builds on env and the map generator
    "loop": 3,  # asks the env to judge: it never imports a kind of env
    "plots": 3,  # draws what the env says it holds (env.marks, env.episode_frames)
    "study.stats": 4,
    "study.figures": 4,
    "study.checkpoint": 4,
    "beyond.navigate": 3,  # K (S, G) pairs per chart, a policy followed, against BFS
    "study.recipe": 5,  # builds a run: the paper's modules, a checkpoint, beyond/ when needed
    "study.runs": 6,  # a run's files
    "study.tables": 7,
    "study.compare": 8,
    "study.evaluate": 8,  # one agent on charts: a checkpoint and beyond/navigate.py
    "train": 9,
}
# The paper's floor: one module per concept, the lab's entry and the one script. A new concept
# module joins this list with its layer above; what goes beyond the paper joins beyond/.
PAPER_FLOOR = {"settings", "chart", "env", "sumtree", "network", "agent", "loop", "plots", "exercises",
               "train"}  # fmt: skip
# The paper's own modules: they know nothing of the sea, the study or what measures.
PAPER_MODULES = ("chart", "env", "sumtree", "network", "agent", "loop", "plots")
NOT_THE_PAPER = ("beyond", "study", "experiments", "benchmarks")


def project_imports(path):
    """The project modules that the file at `path` imports, anywhere in it ('study.x' for the
    package's modules, whether written `import study.x`, `from study import x` or
    `from study.x import y`; likewise 'beyond.x')."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module in PACKAGES:
                names = [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split(".")
            key = ".".join(parts[:2]) if parts[0] in PACKAGES else parts[0]
            if key in MODULES or key in PACKAGES:
                found.add(key)
    return found


def module_path(module):
    return ROOT / (module.replace(".", "/") + ".py")


@functools.cache  # the files do not change during a test run: parsed once, not once a test
def import_graph():
    return {m: frozenset(project_imports(module_path(m))) for m in MODULES}


def find_cycle(graph):
    """One import cycle as a list [a, b, ..., a], or None (depth-first search, three colours)."""
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == "open":
                return stack[stack.index(n) :] + [n]
            if n not in state:
                cycle = visit(n)
                if cycle:
                    return cycle
        stack.pop()
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            cycle = visit(m)
            if cycle:
                return cycle
    return None


def test_cycle_finder_finds_a_planted_cycle():
    """The checker itself: a made-up graph with a cycle a -> b -> c -> a must be caught."""
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_project_imports_reads_every_form(tmp_path):
    """An import inside a function counts as much as one at the top; the three ways of naming
    a study module are one and the same."""
    f = tmp_path / "m.py"
    f.write_text(
        "import numpy as np\nfrom agent import DQNAgent\nfrom study import runs\n"
        "import study.stats\ndef g():\n    import plots\n    from study.compare import main\n"
        "    from beyond import sea\n"
    )
    assert project_imports(f) == {"agent", "plots", "study.runs", "study.stats", "study.compare",
                                  "beyond.sea"}  # fmt: skip


def test_the_top_level_is_the_papers_floor():
    """At most the paper's concepts, the lab and the script at the top: what measures is below."""
    extra = sorted(set(TOP) - PAPER_FLOOR)
    assert not extra, (f"top-level modules {extra} belong in study/ or beyond/ (or are a new "
                       "concept of the paper: list it)")  # fmt: skip


def test_no_paper_module_imports_the_study_or_beyond():
    """Only train.py, the script, reaches into the study and beyond/; a paper module never
    does (exercises.py, the lab's command line, imports the lab's own package, lab/)."""
    graph = import_graph()
    offenders = {
        m: sorted(n for n in graph[m] if n.startswith(NOT_THE_PAPER))
        for m in TOP
        if m != "train" and any(n.startswith(NOT_THE_PAPER) for n in graph[m])
    }
    assert not offenders, f"paper modules that import study/ or beyond/: {offenders}"


def test_beyond_never_imports_the_study():
    """beyond/ builds on the paper; the study measures both: never the other way."""
    graph = import_graph()
    offenders = {m: sorted(n for n in graph[m] if n.startswith("study")) for m in BEYOND}
    assert not any(offenders.values()), f"beyond/ modules that import the study: {offenders}"


def test_a_single_run_does_not_load_the_comparison():
    """train.py imports study.compare inside main, under --compare, not at its top."""
    tree = ast.parse((ROOT / "train.py").read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = {a.name for n in top for a in n.names}
    names |= {n.module for n in top if isinstance(n, ast.ImportFrom)}
    assert "compare" not in names and "study.compare" not in names, "train.py imports compare"


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_every_module_has_a_layer():
    missing = sorted(set(MODULES) - set(LAYERS))
    assert not missing, f"add {missing} to LAYERS in this test (which modules may they import?)"


@pytest.mark.parametrize("module", MODULES)
def test_imports_point_down(module):
    up = {m for m in import_graph()[module] if LAYERS.get(m, 99) >= LAYERS.get(module, -1)}
    assert not up, (
        f"{module} (layer {LAYERS.get(module)}) imports {sorted(up)} of the same or a higher "
        f"layer: move what they share down (layers: {LAYERS})"
    )


def test_core_modules_import_nothing_of_the_project():
    """The bottom modules import nothing of the project but settings.py, how a setting is
    declared; env.py besides reads its maps with chart.py, the map format beneath it."""
    graph = import_graph()
    for module in ("chart", "env", "sumtree", "network", "beyond.plan"):
        allowed = {"settings", "chart"} if module == "env" else {"settings"}
        assert graph[module] <= allowed, f"{module}.py imports {sorted(graph[module])}"


def imported_names(path):
    """The first part of every module name the file at `path` imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_imported_names_sees_a_planted_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import numpy\ndef g():\n    from experiments.sweep import build\n    import plan\n")
    assert imported_names(f) == {"numpy", "experiments", "plan"}


@pytest.mark.parametrize("module", PAPER_MODULES)
def test_the_papers_modules_import_no_sea_plan_study_experiment_or_benchmark(module):
    """env, sumtree, network, agent and loop hold the paper: the sea, its planner, the study and
    what measures build on them, never the other way."""
    found = sorted(imported_names(module_path(module)) & set(NOT_THE_PAPER))
    assert not found, f"{module}.py imports {found}: the paper's modules hold the paper only"


RESEARCH_LOG = re.compile(
    r"\bitems? \d+|\bdeviations,? (items? )?\d+|\(deviations [\d, ]+\)|\b[0-9a-f]{7,40}\b"
)


def test_research_log_pattern_catches_what_it_should():
    for text in ("(item 42)", "items 41 and 43", "deviations 44", "(deviations 5, 40, 44)",
                 "deviations, item 30", "commit 0e1b993"):  # fmt: skip
        assert RESEARCH_LOG.search(text), text
    for text in ("one item per line", "a sea item (lane, current)", "1e-3", "docs/deviations.md"):
        assert not RESEARCH_LOG.search(text), text


@pytest.mark.parametrize("module", MODULES)
def test_no_research_log_in_the_code(module):
    """Comments, docstrings and help strings say why in words: no item numbers, no 'deviations
    N', no commit hashes (those belong in docs/research/)."""
    text = module_path(module).read_text()
    hits = [m.group(0) for m in RESEARCH_LOG.finditer(text)]
    assert not hits, f"{module}.py: {hits[:5]}"


def test_a_static_run_imports_nothing_beyond_the_paper(tmp_path):
    """`python train.py --map 2 --algo dueling`, up to the loop (loop.train stubbed), loads no
    module of beyond/: the sea, its rules and many charts are imported when a map or a flag
    needs them."""
    code = (
        "import sys\nimport train\n"
        "def stop(*args, **kwargs):\n"
        "    print(sorted(m for m in sys.modules if m.split('.')[0] == 'beyond'))\n"
        "    raise SystemExit(0)\n"
        "train.train = stop\n"
        f"train.main(['--map', '2', '--algo', 'dueling', '--quiet', '--out', {str(tmp_path)!r}])\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1] == "[]", f"a static run imported {proc.stdout.splitlines()[-1]}"


@pytest.mark.research
def test_the_way_from_the_command_to_the_loop_is_short():
    """experiments/crossings.py: following `python train.py --map 2 --algo dueling` to
    loop.train crosses between modules at most 15 times (the helpers folded, each concept
    module read as one)."""
    proc = subprocess.run([sys.executable, "experiments/crossings.py", "--map", "2", "--algo",
                           "dueling"], cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.splitlines()[-1]
    assert int(last.split()[0]) <= 15, last
