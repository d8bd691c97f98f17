"""Make the flat modules at the repository root importable from the tests."""

import os
import sys
from pathlib import Path

# As train.py does: single-threaded BLAS for the tiny matrices here (set before numpy loads).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
