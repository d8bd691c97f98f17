"""Trace one run: where does the greedy route from S end, at every evaluation?

A failed run fails in one of three ways (docs/results.md): it finds the optimal route and loses
it again (flicker), it settles on a longer route and never finds the optimal one, or its greedy
route from S never reaches G. This trains with the defaults for the whole budget and prints one
letter per evaluation (every loop.EVAL_EVERY env steps): O = the BFS-optimal route,
r = G reached by a longer route, . = G not reached; then how often each route length reached G,
and the final route on the map.

    python experiments/trace.py maps/archipelago_20.txt --seed 0 --epsilon-decay-steps 20000
"""

import argparse
import os
import sys
from collections import Counter
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as in sweep.py: the same numbers as its runs

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from env import EDGE_MODES
from loop import EVAL_EVERY, train
from sweep import build  # (experiments/ is on the path: this script's folder)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="map number 1-4 or a map file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--algo", choices=["dueling", "dqn"], default="dueling")
    p.add_argument("--steps", type=int, help="env steps (default: the map's, study/recipe.py)")
    p.add_argument("--epsilon-decay-steps", type=int, help="default: the map's (study/recipe.py)")
    p.add_argument("--edge", choices=EDGE_MODES, help="default: the env's")
    args = p.parse_args()
    setting = {"epsilon_decay_steps": args.epsilon_decay_steps, "edge": args.edge}
    setting = {k: v for k, v in setting.items() if v is not None}
    try:
        env, agent, steps = build(setting, args.map, args.algo, args.seed, args.steps)
    except ValueError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    optimal_length = env.shortest_path_length()
    letters, lengths = [], Counter()

    def on_eval(step, route, reached):
        optimal = reached and len(route) - 1 == optimal_length
        letters.append("O" if optimal else "r" if reached else ".")
        if reached:
            lengths[len(route) - 1] += 1

    train(env, agent, steps, EVAL_EVERY, early_stop=False, on_eval=on_eval)
    print(f"{args.map}, {args.algo}, seed {args.seed}: BFS optimum {optimal_length} moves")
    for i in range(0, len(letters), 80):
        print(f"{(i + 1) * EVAL_EVERY:>7,} {''.join(letters[i:i + 80])}")
    by_length = ", ".join(f"{n} moves {k} times" for n, k in sorted(lengths.items()))
    print(f"G reached at {sum(lengths.values())} of {len(letters)} evaluations"
          + (f": {by_length}" if lengths else ""))  # fmt: skip
    route, _ = env.greedy_route(agent)
    print(env.render(route))


if __name__ == "__main__":
    main()
