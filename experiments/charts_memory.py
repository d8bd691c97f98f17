"""The levers of memory, side by side on the held-out charts: agents of many charts trained with
each --memory, each judged greedy and under the rule's mask, beside the rule, the free-space
planner and BFS, from the same seeded (S, G) pairs (beyond/navigate.py).

    python train.py --train-maps islands:12-24:density=0.10-0.25 --memory track --seed 1 --save track_s1.npz
    python experiments/charts_memory.py plain_s*.npz track_s*.npz --csv memory.csv

Prints one markdown table: per setting (memory, mask) and family of charts, the share of pairs
reached and the SPL, as the mean over the checkpoints of that setting with their range, and the
seeds; then the references.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from beyond import navigate
from study import checkpoint

FAMILIES = ("islands", "archipelago", "harbour")


def family_means(rows, policy):
    """{family: (reached, SPL)} of one policy's rows: the means over the family's charts."""
    means = {}
    for family in FAMILIES:
        got = [r for r in rows if Path(r["chart"]).stem.startswith(family) and r["policy"] == policy]
        means[family] = (np.mean([r["success"] for r in got]), np.mean([r["spl"] for r in got]))
    return means


def cell(values):
    """'49% (42-55), 0.47' for [(reached, SPL), ...] over seeds: the mean reached with its range,
    the mean SPL."""
    reached, spl = np.array([v[0] for v in values]), np.array([v[1] for v in values])
    spread = f" ({reached.min():.0%}-{reached.max():.0%})" if len(values) > 1 else ""
    return f"{reached.mean():.0%}{spread}, {spl.mean():.2f}"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+", help="agents trained with --train-maps")
    p.add_argument("--maps", default="maps/charts/heldout/*.txt", help="charts (a glob)")
    p.add_argument("--pairs", type=int, default=navigate.PAIRS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--csv", help="also write every row here")
    args = p.parse_args()
    try:
        paths = navigate.expand([args.maps])
    except ValueError as e:
        p.error(str(e))
    settings, all_rows = {}, []
    for path in args.checkpoints:
        try:
            agent, record = checkpoint.load(path)
        except (ValueError, OSError) as e:
            p.error(str(e))
        memory, env = record.get("memory", "none"), navigate.task_settings(record)
        for mask in navigate.MASKS:
            follow = navigate.greedy(agent, memory) if mask == "none" else navigate.masked(agent, memory)
            rows = navigate.evaluate(paths, {"agent": follow}, {"agent": env}, args.pairs, args.seed)
            for r in rows:
                r.update(checkpoint=path, memory=memory, mask=mask, agent_seed=agent.seed)
            all_rows += rows
            key = (memory, mask)
            settings.setdefault(key, []).append((agent.seed, family_means(rows, "agent")))
    references = navigate.evaluate(paths, {"rule": navigate.rule, "free-space": navigate.free_space,
                                           "BFS": navigate.bfs}, dict.fromkeys(
        ("rule", "free-space", "BFS"), env), args.pairs, args.seed)  # fmt: skip
    all_rows += references
    print(f"| memory | mask | seeds | {' | '.join(f'{f}: reached, SPL' for f in FAMILIES)} |")
    print("|---|---|---|" + "---|" * len(FAMILIES))
    for (memory, mask), runs in settings.items():
        seeds = ", ".join(str(s) for s, _ in runs)
        cells = [cell([m[f] for _, m in runs]) for f in FAMILIES]
        print(f"| {memory} | {mask} | {seeds} | {' | '.join(cells)} |")
    for name in ("rule", "free-space", "BFS"):
        means = family_means(references, name)
        print(f"| {name} | | | {' | '.join(cell([means[f]]) for f in FAMILIES)} |")
    if args.csv:
        fields = list(dict.fromkeys(k for r in all_rows for k in r))
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(all_rows)


if __name__ == "__main__":
    main()
