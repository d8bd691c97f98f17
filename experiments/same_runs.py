"""Whether a change leaves runs as they were: the same train.py runs in this checkout and another.

    git worktree add ../before <commit> && python experiments/same_runs.py ../before

Each run's history.csv is compared but for its `seconds` column, and its summary.json but for
the times; a key that only one of the two summaries has is named, not counted as a difference.
"""

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
RUNS = [["--map", "2"], ["--map", "3"], ["--map", "maps/heldout_a.txt"], ["--map", "2", "--algo", "dqn"],
        ["--map", "maps/seas/separation_14.txt"], ["--map", "maps/seas/crosscurrent_12.txt"],
        ["--map", "maps/seas/harbour_12.txt", "--stay", "yes"]]  # fmt: skip
TIMES = {"wall_seconds", "seconds", "steps_per_second", "mean_episode_seconds"}


def run(tree, args, out):
    """(history rows without seconds, summary) of one run of train.py in the checkout `tree`."""
    subprocess.run([sys.executable, "train.py", *args, "--quiet", "--out", str(out)], cwd=tree,
                   check=True, capture_output=True)  # fmt: skip
    rows = list(csv.DictReader(open(out / "history.csv")))
    for row in rows:
        row.pop("seconds", None)
    return rows, json.loads((out / "summary.json").read_text())


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", help="a checkout of the commit to compare with (git worktree add)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for i, flags in enumerate(RUNS):
            old_rows, old = run(Path(args.before), flags, Path(tmp) / f"before{i}")
            new_rows, new = run(HERE, flags, Path(tmp) / f"now{i}")
            common = (set(old) & set(new)) - TIMES
            differ = sorted(k for k in common if old[k] != new[k])
            print(f"{' '.join(flags)}: history {'identical' if old_rows == new_rows else 'DIFFERS'}; "
                  f"summary differs in {differ or 'nothing'}; keys in one only: "
                  f"{sorted(set(old) ^ set(new)) or 'none'}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
