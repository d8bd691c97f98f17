"""Per-sea markdown table from the --csv files of experiments/sweep.py runs on dynamic seas.

    python experiments/sea_table.py results/seas_dueling.csv results/seas_phase_none.csv

For each sea: its size, period and T* from S (beyond/plan.py), then per file: the runs whose final
greedy policy is solved (plan.judge: on a deterministic sea every start phase succeeds, time-SPL
>= 0.95 and T = T* on >= 80% of the phases; with random currents success >= 98% and return >=
0.95 V*), the runs that converged (solved 8 evaluations in a row), the median env step of
convergence, the means of the final success rate, share of phases with T = T*, time-SPL and
return / V*, and the mean wall time per run.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from study.recipe import load_env


def read(path):
    """{map: [row dict, ...]} and the file's setting labels."""
    per_map, labels = {}, set()
    with open(path) as f:
        for row in csv.DictReader(f):
            per_map.setdefault(row["map"], []).append(row)
            labels.add(f"{row['algo']} {row['setting']}")
    return per_map, ", ".join(sorted(labels))


def mean(rows, key):
    values = [float(r[key]) for r in rows if r[key] != ""]
    return f"{np.mean(values):.3f}" if values else "-"


def cell(rows):
    if not rows:
        return "- | - | - | - | - | - | - | -"
    n = len(rows)
    solved = sum(r["optimal"] == "True" for r in rows)
    convs = [int(r["converged_at"]) for r in rows if r["converged_at"]]
    median = f"{np.median(convs):,.0f}" if convs else "-"
    ratio = [float(r["return"]) / float(r["v_star"]) for r in rows if float(r["v_star"]) > 0]
    wall = np.mean([float(r["wall_s"]) for r in rows])
    return (
        f"{solved}/{n} | {len(convs)}/{n} | {median} | {mean(rows, 'success')} | "
        f"{mean(rows, 'optimal_share')} | {mean(rows, 'time_spl')} | {np.mean(ratio):.3f} | "
        f"{wall:.0f} s"
    )


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", nargs="+", help="files written by experiments/sweep.py --csv")
    args = p.parse_args()
    tables = [read(path) for path in args.csv]
    head = " | ".join(
        f"{label}: solved | converged | median converged | success | T = T* | time-SPL | "
        "return / V* | wall"
        for _, label in tables
    )
    print(f"| sea | size | period | T* from S | {head} |")
    print("|---|---|---|---|" + "---|" * (8 * len(tables)))
    for m in sorted(tables[0][0], key=lambda m: (load_env(m).height, m)):
        sea = load_env(m)
        t = sea.reference().t_star_from_s[sea.reference().s_phases]
        times = f"{t.min():.0f}-{t.max():.0f}" if np.isfinite(t).all() else "random currents"
        cells = " | ".join(cell(tab.get(m, [])) for tab, _ in tables)
        print(f"| {Path(m).stem} | {sea.height}x{sea.width} | {sea.period} | {times} | {cells} |")


if __name__ == "__main__":
    main()
