"""Make the flat modules at the repository root importable from the tests."""

import os
import sys
from pathlib import Path

# As train.py does: single-threaded BLAS for the tiny matrices here (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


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
