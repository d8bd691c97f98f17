"""Make the flat modules at the repository root importable from the tests, and the two tiers.

`python -m pytest -q` runs the fast tier: every module, every exercise's hand tests, every bad
input, in under a minute. `python -m pytest -q --slow` adds the tests marked `slow` (training
runs, the mistake catalogue, the golden-data regeneration, the lab's own grading runs).
"""

import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import settings  # noqa: F401  first: an older Python stops here with one line

# As train.py does: single-threaded BLAS for the tiny matrices here (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")


ROOT = Path(__file__).resolve().parent.parent
# A student copy (exercises.py make) holds no experiments/ or benchmarks/: their tests stay out.
collect_ignore = [] if (ROOT / "benchmarks").exists() else ["test_benchmark.py"]


def pytest_addoption(parser):
    parser.addoption("--slow", action="store_true", help="also run the tests marked slow")


def pytest_collection_modifyitems(config, items):
    """Without --slow, the tests marked slow are skipped, and the summary says how to run them;
    without experiments/ (a student copy), the tests marked research; without beyond/sea.py (a
    copy made without exercise 10), exercise 10's; without beyond/colreg.py, exercise 12's."""
    skip_slow = pytest.mark.skip(reason="slow tier: python -m pytest -q --slow")
    skip_research = pytest.mark.skip(reason="experiments/ is not in this copy")
    skip_sea = pytest.mark.skip(reason="exercise 10 is not in this copy (no beyond/sea.py)")
    skip_colreg = pytest.mark.skip(reason="exercise 12 is not in this copy (no beyond/colreg.py)")
    for item in items:
        if "ex10" in item.keywords and not (ROOT / "beyond" / "sea.py").exists():
            item.add_marker(skip_sea)
        if "ex12" in item.keywords and not (ROOT / "beyond" / "colreg.py").exists():
            item.add_marker(skip_colreg)
        if "slow" in item.keywords and not config.getoption("--slow"):
            item.add_marker(skip_slow)
        if "research" in item.keywords and not (ROOT / "experiments").exists():
            item.add_marker(skip_research)


def refuse_constant(name):
    raise ValueError(f"{name} is not JSON: a metric must never be NaN or infinite")


@pytest.fixture(autouse=True)
def summaries_are_valid_json(request):
    """After every test that had a tmp_path: each summary.json written there parses as strict
    JSON, with no NaN or Infinity (Python's json would write them, and others cannot read
    them)."""
    yield
    tmp = request.node.funcargs.get("tmp_path")
    if tmp is None:
        return
    for path in Path(tmp).rglob("summary.json"):
        try:
            json.loads(path.read_text(), parse_constant=refuse_constant)
        except ValueError as e:
            pytest.fail(f"{path.relative_to(tmp)}: {e}")


def pytest_terminal_summary(terminalreporter):
    """The mutation score of tests/test_mistakes.py, when it ran."""
    reports = [
        r
        for key in ("passed", "failed")
        for r in terminalreporter.stats.get(key, [])
        if "test_mistake_is_caught" in r.nodeid and r.when == "call"
    ]
    if reports:
        caught = sum(r.passed for r in reports)
        terminalreporter.write_line(
            f"mutation score: {caught}/{len(reports)} classic mistakes caught by the exercise tests"
        )
