"""STAY against the four moves on the dynamic suite: a markdown table from experiments/sweep.py
--csv files, with T* from S computed under each action set.

    python experiments/sweep.py --maps maps/seas/crosscurrent_12.txt ... --first-seed 0 --seeds 5 --set stay=yes --csv stay_yes.csv
    python experiments/stay_table.py four_moves.csv stay_yes.csv

Rows of the first file without a stay= setting are the four moves (the default). Per sea and
action set: T* from S (the range over start phases), runs solved, runs converged, the median
env step of convergence, the mean final time-SPL and the mean wall time per run.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from study.recipe import load_env


def rows_of(paths):
    """{(sea, stay): [row, ...]} of every file's rows (stay from the setting label)."""
    out = {}
    for path in paths:
        with open(path) as f:
            for row in csv.DictReader(f):
                stay = "yes" if "stay=yes" in row["setting"] else "no"
                out.setdefault((row["map"], stay), []).append(row)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", nargs="+", help="files written by experiments/sweep.py --csv")
    args = p.parse_args()
    table = rows_of(args.csv)
    print("| sea | actions | T\\* from S | solved | converged | median converged | time-SPL | wall |")
    print("|---|---|---|---|---|---|---|---|")
    for sea in sorted({m for m, _ in table}, key=lambda m: (load_env(m).height, m)):
        for stay in ("no", "yes"):
            rows = table.get((sea, stay))
            if not rows:
                continue
            if not all(r["time_spl"] for r in rows):
                continue  # a sea where chance decides has no T*: the deterministic suite only
            ref = load_env(sea, stay=stay).reference()
            t = ref.t_star_from_s[ref.s_phases]
            convs = [int(r["converged_at"]) for r in rows if r["converged_at"]]
            n = len(rows)
            print(f"| {Path(sea).stem} | {'five (STAY)' if stay == 'yes' else 'four'} | "
                  f"{t.min():.0f}-{t.max():.0f} | {sum(r['optimal'] == 'True' for r in rows)}/{n} | "
                  f"{len(convs)}/{n} | {f'{np.median(convs):,.0f}' if convs else '-'} | "
                  f"{np.mean([float(r['time_spl']) for r in rows]):.3f} | "
                  f"{np.mean([float(r['wall_s']) for r in rows]):.0f} s |")  # fmt: skip


if __name__ == "__main__":
    main()
