"""How far from G does an agent know the way? Greedy moves and values against the optimum, by distance.

For every open cell of a static map: its BFS distance d to the target point G, whether the greedy
action moves one cell closer (a BFS-optimal move), and the error of its value max_a Q against the
optimal V* = 10 gamma^(d - 1) (the reward at G, discounted over the d - 1 moves before it; every
other reward on a shortest route is 0). Printed in bands of distance, so that a long route's
failure shows where the learned values stop carrying the way, and whether they are too high
(overestimation, van Hasselt et al. 2016) or too low; and the mean |Bellman residual| of the
greedy move, |r + gamma V(s') - V(s)| by the network itself: where V is too high by b over a whole
region, that residual is only about (1 - gamma) b, so the TD errors that would correct it are small.

Of a saved agent, or along a run (--train: the defaults, or --set as in sweep.py, a line every
--every env steps):

    python train.py --map maps/long/tuning/hard/serpentine_32_seed107.txt --seed 100 --save run.npz
    python experiments/horizon.py maps/long/tuning/hard/serpentine_32_seed107.txt run.npz
    python experiments/horizon.py maps/long/tuning/hard/serpentine_32_seed107.txt --train --seed 100 --band 20
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as in sweep.py: the same numbers as its runs

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the teaching modules
sys.path.insert(0, str(ROOT / "maps"))  # generate.distances, the BFS distance map

from generate import distances
from loop import EVAL_EVERY, train
from study import checkpoint
from study.recipe import load_env
from sweep import build, parse_setting  # (experiments/ is on the path)


def by_distance(env, agent, band, gamma):
    """[(first distance, last distance, cells, share whose greedy move is optimal, mean of
    V - V*, mean |Bellman residual|)] per band of `band` distances, over the cells from which G
    is reachable; V = max_a Q, and the residual of the greedy move is r + gamma V(s') - V(s)."""
    dist = distances(env.grid, env.goal)  # (H, W) moves to G, -1 where unreachable
    rows, cols = env.free_cells()
    q = agent.q_values(env.encode(rows, cols))  # (n_cells, n_actions)
    greedy, value = np.argmax(q, axis=1), q.max(axis=1)
    v_of = np.zeros(env.grid.shape)  # (H, W) V of every open cell, 0 at G (nothing follows)
    v_of[rows, cols] = value
    v_of[env.goal] = 0.0
    d = dist[rows, cols]
    moves = [env.move((r, c), a) for r, c, a in zip(rows, cols, greedy)]  # a bump stays put
    ok = np.array([dist[cell] for cell, _, _ in moves]) == d - 1
    target = np.array([r + (0.0 if done else gamma * v_of[cell]) for cell, r, done in moves])
    residual = np.abs(target - value)
    bias = value - 10.0 * gamma ** (d - 1.0)  # V - V*
    away = d > 0  # every reachable cell but G
    out = []
    for first in range(1, d.max() + 1, band):
        in_band = away & (d >= first) & (d < first + band)
        if in_band.any():
            cells = int(in_band.sum())
            out.append((first, first + band - 1, cells, float(ok[in_band].mean()),
                        float(bias[in_band].mean()), float(residual[in_band].mean())))  # fmt: skip
    return out


def trace(env, agent, steps, band, every):
    """Train `agent` for `steps` env steps, printing by_distance's bands every `every` steps:
    the share of optimal greedy moves, the mean V - V* and the mean |residual| of each band."""
    optimal_length = env.shortest_path_length()
    print(f"env step | route from S (O optimal, r longer, . G not reached) | per band of {band}: "
          "first distance: greedy optimal, mean V - V*, mean |residual|")  # fmt: skip

    def on_eval(step, route, reached):
        if step % every:
            return
        optimal = reached and len(route) - 1 == optimal_length
        letter = "O" if optimal else "r" if reached else "."
        bands = by_distance(env, agent, band, agent.config.gamma)
        cells = "  ".join(f"{first}: {share:.0%} {bias:+.2f} {res:.3f}"
                          for first, _, _, share, bias, res in bands)  # fmt: skip
        print(f"{step:>8,} {letter} | {cells}", flush=True)

    train(env, agent, steps, EVAL_EVERY, early_stop=False, on_eval=on_eval)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="map number 1-4 or a static map file")
    p.add_argument("checkpoint", nargs="?", help="an agent saved by train.py --save on that map")
    p.add_argument("--band", type=int, default=10, help="distances per line (default 10)")
    p.add_argument("--train", action="store_true", help="train one run and trace it instead")
    p.add_argument("--seed", type=int, default=0, help="of the --train run")
    p.add_argument("--algo", choices=["dueling", "dqn"], default="dueling", help="of the run")
    p.add_argument("--steps", type=int, help="of the run (default: the map's, study/recipe.py)")
    p.add_argument("--every", type=int, default=20_000, help="env steps between lines of --train")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a setting of the run, as in sweep.py (repeatable)")  # fmt: skip
    args = p.parse_args(argv)
    if args.band < 1 or args.every < 1 or (args.steps is not None and args.steps < 1):
        p.exit(2, f"{p.prog}: error: --band, --every and --steps must be 1 or more\n")
    if args.train == (args.checkpoint is not None):
        p.exit(2, f"{p.prog}: error: give a checkpoint or --train, not both or neither\n")
    try:
        if args.train:
            env, agent, steps = build(parse_setting(args.set), args.map, args.algo, args.seed,
                                      args.steps)  # fmt: skip
        else:
            agent, record = checkpoint.load(args.checkpoint)
            settings = {k: v for k, v in record.items() if k not in ("kind", "height", "width")}
            env = load_env(args.map, **settings)  # the env the agent was trained in
        if env.kind == "sea":
            raise ValueError(f"{args.map}: a dynamic sea; this measures static maps only")
        if not args.train:
            checkpoint.check_fits(record, agent, env, args.checkpoint)
    except (ValueError, TypeError, OSError) as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    gamma = agent.config.gamma
    print(f"{args.map}: BFS optimum {env.shortest_path_length()} moves from S; gamma {gamma}")
    if args.train:
        trace(env, agent, steps, args.band, args.every)
        return
    print("distance to G | cells | greedy move optimal | mean V - V* | mean |residual|")
    for first, last, cells, share, bias, res in by_distance(env, agent, args.band, gamma):
        print(f"{first:3d}-{last:<3d} | {cells:5d} | {share:.0%} | {bias:+.3f} | {res:.3f}")


if __name__ == "__main__":
    main()
