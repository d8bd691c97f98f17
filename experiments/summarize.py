"""Per-map markdown table from the --csv files of experiments/sweep.py runs (one file per algo).

    python experiments/summarize.py results/val_dueling.csv results/val_dqn.csv

For each map: its size and BFS route, then per file the runs ending on the optimal route, the
median env step of the first stable optimum (over the runs that reached one) and the mean wall
time per run.
"""

import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from runs import load_env  # noqa: E402


def read(path):
    """{map: [(optimal, converged_at or None, wall seconds), ...]} and the file's algo."""
    per_map, algos = {}, set()
    with open(path) as f:
        for row in csv.DictReader(f):
            conv = int(row["converged_at"]) if row["converged_at"] else None
            per_map.setdefault(row["map"], []).append(
                (row["optimal"] == "True", conv, float(row["wall_s"]))
            )
            algos.add(row["algo"])
    return per_map, "/".join(sorted(algos))


def cell(runs):
    if not runs:
        return "- | - | -"  # this file has no runs on the map
    convs = [c for _, c, _ in runs if c is not None]
    median = f"{np.median(convs):,.0f}" if convs else "-"
    optimal = sum(o for o, _, _ in runs)
    return f"{optimal}/{len(runs)} | {median} | {np.mean([w for *_, w in runs]):.1f} s"


def main():
    tables = [read(p) for p in sys.argv[1:]]
    maps = list(tables[0][0])
    order = sorted(maps, key=lambda m: (not m.isdigit(), load_env(m).height, m))
    head = " | ".join(f"{algo}: optimal | median first stable optimum | wall" for _, algo in tables)
    print(f"| map | size | BFS moves | {head} |")
    print("|---|---|---|" + "---|---|---|" * len(tables))
    for m in order:
        env = load_env(m)
        name = m if m.isdigit() else Path(m).stem
        cells = " | ".join(cell(t.get(m, [])) for t, _ in tables)
        print(f"| {name} | {env.height}x{env.width} | {env.shortest_path_length()} | {cells} |")


if __name__ == "__main__":
    main()
