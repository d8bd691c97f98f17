"""How often does a random walk from S reach the target point within one episode?

The question behind exploring starts (docs/deviations.md): the reward of +10 is the only signal
that says where the target point is, and an agent that starts every episode at S only learns it
once its (at first random) moves get there. For each map: the median number of random moves
from S to G and the fraction of episodes (max_steps = 4 * H * W moves) in which a walk gets there.

    python experiments/reach.py 1 2 3 4 maps/*_16.txt
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from study.recipe import load_env


def hitting_times(env, walks, rng, limit):
    """Moves until a uniformly random walk from S first reaches G, per walk (limit if never)."""
    times = np.full(walks, limit)
    for w in range(walks):
        position = env.start
        for t in range(1, limit + 1):
            position, _, _ = env.move(position, int(rng.integers(env.n_actions)))
            if position == env.goal:
                times[w] = t
                break
    return times


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("maps", nargs="+", help="map numbers or files")
    p.add_argument("--walks", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    print("map | size | BFS moves | episode length | median moves to G | P(reach G in an episode)")
    for spec in args.maps:
        env = load_env(spec)
        times = hitting_times(env, args.walks, rng, limit=16 * env.max_steps)
        print(
            f"{spec} | {env.height}x{env.width} | {env.shortest_path_length()} | {env.max_steps} | "
            f"{np.median(times):.0f} | {np.mean(times <= env.max_steps):.2f}"
        )


if __name__ == "__main__":
    main()
