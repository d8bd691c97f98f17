"""How far from G does a trained agent know the way? Greedy moves that are optimal, by distance.

For every open cell of a static map: its BFS distance to the target point G, and whether the
greedy action of a saved agent moves one cell closer (a BFS-optimal move). Printed in bands of
distance, so that a long route's failure shows where the learned values stop carrying the way.

    python train.py --map maps/long/tuning/hard/serpentine_32_seed107.txt --seed 100 --save run.npz
    python experiments/horizon.py maps/long/tuning/hard/serpentine_32_seed107.txt run.npz
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the teaching modules
sys.path.insert(0, str(ROOT / "maps"))  # generate.distances, the BFS distance map

from generate import distances  # noqa: E402
from study import checkpoint  # noqa: E402
from study.runs import load_env  # noqa: E402


def optimal_share_by_distance(env, agent, band):
    """[(first distance, last distance, cells, share whose greedy move is optimal)] per band."""
    dist = distances(env.grid, env.goal)  # (H, W) moves to G, -1 where unreachable
    rows, cols = env.free_cells()
    greedy = np.argmax(agent.q_values(env.encode(rows, cols)), axis=1)  # (n_cells,)
    d = dist[rows, cols]
    after = [env.move((r, c), a)[0] for r, c, a in zip(rows, cols, greedy)]  # a bump stays put
    ok = np.array([dist[cell] for cell in after]) == d - 1
    away = d > 0  # every reachable cell but G
    out = []
    for first in range(1, d.max() + 1, band):
        in_band = away & (d >= first) & (d < first + band)
        if in_band.any():
            out.append((first, first + band - 1, int(in_band.sum()), float(ok[in_band].mean())))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="map number 1-4 or a static map file")
    p.add_argument("checkpoint", help="an agent saved by train.py --save on that map")
    p.add_argument("--band", type=int, default=10, help="distances per line (default 10)")
    args = p.parse_args(argv)
    try:
        agent, record = checkpoint.load(args.checkpoint)
        settings = {k: v for k, v in record.items() if k not in ("height", "width")}
        env = load_env(args.map, **settings)  # the env the agent was trained in
        if getattr(env, "dynamic", False):
            raise ValueError(f"{args.map}: a dynamic sea; this measures static maps only")
        checkpoint.check_fits(record, agent, env, args.checkpoint)
    except (ValueError, OSError) as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    print(f"{args.map}: BFS optimum {env.shortest_path_length()} moves from S")
    print("distance to G | cells | greedy move optimal")
    for first, last, cells, share in optimal_share_by_distance(env, agent, args.band):
        print(f"{first:3d}-{last:<3d} | {cells:5d} | {share:.0%}")


if __name__ == "__main__":
    main()
