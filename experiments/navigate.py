"""Side by side on held-out charts: one agent for every chart (greedy, and under the rule's
mask), the paper's per-map agent, the hand-written rule, the free-space planner with the agent's
window, and BFS, from the same seeded (S, G) pairs (beyond/navigate.py).

    python train.py --train-maps islands:12-24:density=0.10-0.25 --save charts.npz --out results/charts
    python train.py --map maps/charts/heldout/islands_16_d15_seed702.txt --save one.npz
    python experiments/navigate.py --agent charts.npz --per-map one.npz --csv navigate.csv

The per-map agent knows its one chart by its location encoding, so it is judged only on the
charts of its chart's size (elsewhere its input does not fit: "-"). Prints one markdown table
(per chart: reached and SPL of each policy) and the means per family of charts.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from env import GridWorld
from beyond import navigate
from study import checkpoint

FAMILIES = ("islands", "archipelago", "harbour")


def figure(paths, agent, memory, settings, out, seed):
    """The first (S, G) pair of one chart of each family and one more: the agent's greedy route,
    the rule's route and the free-space planner's, side by side, with BFS."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from plots import draw_map

    picked = [next(p for p in paths if Path(p).stem.startswith(f)) for f in FAMILIES]
    picked.append(next(p for p in paths if p not in picked))
    followers = (("agent", navigate.greedy(agent, memory)), ("rule", navigate.rule),
                 ("free-space", navigate.free_space))  # fmt: skip
    fig, axes = plt.subplots(len(followers), 4, figsize=(16, 4.3 * len(followers)))
    for i, path in enumerate(picked):
        grid = GridWorld.from_file(path).grid
        start, goal = navigate.pairs(grid, 1, np.random.default_rng([seed, i]))[0]
        for row, (name, follow) in enumerate(followers):
            task = navigate.world(grid, start, goal, settings)
            route, outcome = follow(task)
            ax = axes[row, i]
            draw_map(ax, task, route, task.shortest_path(), outcome == "reached")
            ax.set_title(f"{Path(path).stem}: {name}, {outcome}", fontsize=9)
            ax.legend(loc="lower left", fontsize=6)
    fig.suptitle("Held-out charts, one (S, G) pair each: the agent of many charts (top), the "
                 "hand-written rule, the free-space planner (bottom); green: BFS")  # fmt: skip
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(f"wrote {out}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", required=True, help="a checkpoint trained with --train-maps")
    p.add_argument("--per-map", help="a checkpoint of the paper's method trained on one chart")
    p.add_argument("--maps", default="maps/charts/heldout/*.txt", help="charts (a glob)")
    p.add_argument("--pairs", type=int, default=navigate.PAIRS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--csv", help="also write every row here")
    p.add_argument("--figure", help="also draw the agent's, the rule's and the free-space "
                   "planner's routes on four charts")  # fmt: skip
    args = p.parse_args()
    paths = navigate.expand([args.maps])
    agent, record = checkpoint.load(args.agent)
    memory = record.get("memory", "none")  # what an agent of many charts remembers
    policies = {"agent": navigate.greedy(agent, memory),
                "agent+mask": navigate.masked(agent, memory),
                "free-space": navigate.free_space}  # the agent's window  # fmt: skip
    settings = dict.fromkeys(policies, navigate.task_settings(record))
    rows = navigate.evaluate(paths, policies, settings, args.pairs, args.seed)
    if args.per_map:
        one, one_record = checkpoint.load(args.per_map)
        size = (one_record["height"], one_record["width"])
        fits = [path for path in paths if GridWorld.from_file(path).grid.shape == size]
        rows += navigate.evaluate(fits, {"per-map": navigate.greedy(one)},
                                  {"per-map": navigate.task_settings(one_record)}, args.pairs, args.seed)  # fmt: skip
    rows += navigate.evaluate(paths, {"rule": navigate.rule, "BFS": navigate.bfs}, None,
                              args.pairs, args.seed)  # fmt: skip
    names = ["agent", "agent+mask"] + (["per-map"] if args.per_map else [])
    names += ["rule", "free-space", "BFS"]
    print(f"| chart | size | {' | '.join(f'{n}: reached, SPL' for n in names)} |")
    print("|---|---|" + "---|" * len(names))
    for path in paths:
        cells = []
        for n in names:
            row = next((r for r in rows if r["chart"] == path and r["policy"] == n), None)
            cells.append("-" if row is None else f"{row['success']:.0%}, {row['spl']:.2f}")
        size = next(r["size"] for r in rows if r["chart"] == path)
        print(f"| {Path(path).stem} | {size} | {' | '.join(cells)} |")
    print()
    print(f"| family | charts | {' | '.join(f'{n}: reached, SPL' for n in names)} |")
    print("|---|---|" + "---|" * len(names))
    for family in FAMILIES:
        cells, count = [], 0
        for n in names:
            got = [r for r in rows if Path(r["chart"]).stem.startswith(family) and r["policy"] == n]
            count = max(count, len(got))
            cells.append("-" if not got else f"{np.mean([r['success'] for r in got]):.0%}, "
                         f"{np.mean([r['spl'] for r in got]):.2f}")  # fmt: skip
        print(f"| {family} | {count} | {' | '.join(cells)} |")
    if args.figure:
        figure(paths, agent, memory, settings["agent"], args.figure, args.seed)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
