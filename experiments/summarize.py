"""Per-map markdown table from the --csv files of experiments/sweep.py runs (one file per algo).

    python experiments/summarize.py results/val_dueling.csv results/val_dqn.csv
    python experiments/summarize.py --budget 50000,80000 results/long.csv

For each map: its size and BFS route, then per file the runs ending on the optimal route, the
runs that reached a stable optimum (8 optimal evaluations in a row: a run that ends optimal
without one was flickering), the median env step of the first stable optimum (over the runs
that reached one) and the mean wall time per run. With --budget, per file and budget B instead:
the runs whose stable optimum was complete (`--patience` optimal evaluations in a row,
`--eval-every` steps apart) within B steps, which, with early stopping, are the runs that a
budget of B would have ended converged.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from loop import EVAL_EVERY, PATIENCE
from study.recipe import load_env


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
        return "- | - | - | -"  # this file has no runs on the map
    convs = [c for _, c, _ in runs if c is not None]
    median = f"{np.median(convs):,.0f}" if convs else "-"
    optimal, n = sum(o for o, _, _ in runs), len(runs)
    return f"{optimal}/{n} | {len(convs)}/{n} | {median} | {np.mean([w for *_, w in runs]):.1f} s"


def budget_cells(runs, budgets, stable_after):
    """'n/N' per budget: runs whose stable optimum was complete within that many steps."""
    done = [c + stable_after for _, c, _ in runs if c is not None]
    return " | ".join(f"{sum(d <= b for d in done)}/{len(runs)}" for b in budgets)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", nargs="+", help="files written by experiments/sweep.py --csv")
    p.add_argument("--budget", help="comma-separated step budgets, e.g. 50000,80000")
    p.add_argument(
        "--patience", type=int, default=PATIENCE, help="as in the sweep (default %(default)s)"
    )
    p.add_argument(
        "--eval-every", type=int, default=EVAL_EVERY, help="as in the sweep (default %(default)s)"
    )
    args = p.parse_args()
    tables = [read(path) for path in args.csv]
    budgets = [int(b) for b in args.budget.split(",")] if args.budget else None
    stable_after = (args.patience - 1) * args.eval_every  # from the streak's first evaluation
    maps = list(tables[0][0])
    order = sorted(maps, key=lambda m: (not m.isdigit(), load_env(m).height, m))
    if budgets:
        head = " | ".join(f"{algo}: within {b:,}" for _, algo in tables for b in budgets)
        n_cols = len(tables) * len(budgets)
    else:
        head = " | ".join(
            f"{algo}: optimal at end | stable | median first stable optimum | wall"
            for _, algo in tables
        )
        n_cols = 4 * len(tables)
    print(f"| map | size | BFS moves | {head} |")
    print("|---|---|---|" + "---|" * n_cols)
    for m in order:
        env = load_env(m)
        name = m if m.isdigit() else Path(m).stem
        if budgets:
            cells = " | ".join(budget_cells(t.get(m, []), budgets, stable_after) for t, _ in tables)
        else:
            cells = " | ".join(cell(t.get(m, [])) for t, _ in tables)
        print(f"| {name} | {env.height}x{env.width} | {env.shortest_path_length()} | {cells} |")


if __name__ == "__main__":
    main()
