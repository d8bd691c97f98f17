"""The modules form layers that point one way (STYLE.md, convention 13), read from the source.

Every `import` and `from ... import` of a project module counts, also one inside a function:
a cycle hidden in a function is still a cycle for a reader following the code.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MODULES = sorted(p.stem for p in ROOT.glob("*.py"))

# Each module may import only modules of a lower layer. The teaching core imports nothing of the
# project; plots draws what it is given; train.py is the top.
LAYERS = {
    "env": 0,
    "sumtree": 0,
    "network": 0,
    "cli": 0,
    "stats": 0,
    "plots": 0,
    "exercises": 0,
    "agent": 1,
    "loop": 2,
    "runs": 3,
    "tables": 4,
    "compare": 5,
    "train": 6,
}


def project_imports(path):
    """The project modules (repository root) that the file at `path` imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found.update(n.split(".")[0] for n in names if n.split(".")[0] in MODULES)
    return found


def import_graph():
    return {m: project_imports(ROOT / f"{m}.py") for m in MODULES}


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


def test_project_imports_reads_function_level_imports(tmp_path):
    """An import inside a function counts as much as one at the top."""
    f = tmp_path / "m.py"
    f.write_text("import numpy as np\nfrom agent import DQNAgent\ndef g():\n    import plots\n")
    assert project_imports(f) == {"agent", "plots"}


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
        f"{module}.py (layer {LAYERS.get(module)}) imports {sorted(up)} of the same or a higher "
        f"layer: move what they share down (layers: {LAYERS})"
    )


def test_core_modules_import_nothing_of_the_project():
    graph = import_graph()
    for module in ("env", "sumtree", "network", "plots"):
        assert graph[module] == set(), f"{module}.py imports {sorted(graph[module])}"
