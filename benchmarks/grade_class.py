"""How long a class takes to grade: N full student copies, every exercise solved (the slowest
case: every test of every exercise runs), graded as a teacher does, two at a time.

    OPENBLAS_NUM_THREADS=1 python benchmarks/grade_class.py          # 50 copies
    OPENBLAS_NUM_THREADS=1 python benchmarks/grade_class.py --copies 4

Prints the grade's first line (the sandbox), the wall time of `exercises.py grade`, and how
many copies got every exercise; exits 1 if any did not.
"""

import argparse
import csv
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import exercises


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--copies", type=int, default=50)
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        solved = exercises.make(Path(tmp) / "solved")
        for name in exercises.SOURCES:  # the teacher's own solution in each exercise file
            shutil.copy(ROOT / name, Path(solved) / name)
        subs = []
        for i in range(args.copies):
            subs.append(Path(tmp) / "subs" / f"student{i:02d}")
            shutil.copytree(solved, subs[-1])
        exercises.expected_counts()  # counted once beforehand, as a teacher's repository keeps them
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(ROOT / "exercises.py"), "grade", *map(str, subs),
                               "--jobs", str(args.jobs), "--csv", f"{tmp}/grades.csv"],
                              capture_output=True, text=True)  # fmt: skip
        seconds = time.perf_counter() - t0
        if proc.returncode:
            sys.exit(f"grade failed: {proc.stderr.strip()[-500:]}")
        rows = list(csv.DictReader(open(f"{tmp}/grades.csv")))
        full = sum(int(r["passed"]) == len(exercises.all_exercises()) for r in rows)
        print(proc.stdout.splitlines()[0])
        print(f"{args.copies} solved copies graded in {seconds:.0f} s ({seconds / args.copies:.1f} s "
              f"a copy, {args.jobs} at a time); {full} of {len(rows)} got every exercise")  # fmt: skip
        return 0 if full == len(rows) == args.copies else 1


if __name__ == "__main__":
    sys.exit(main())
