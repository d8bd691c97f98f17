"""Check one run against the exact Q*: where does the learned greedy policy go wrong, and by how much?

Value iteration gives Q*(s, a) of the map (experiments/fit_qstar.py). Every `--every` env steps
this prints the share of open cells whose greedy action is optimal under Q*, the mean |Q - Q*|,
the greedy route from S, and at its first wrong cell the learned Q beside Q* (actions: up, down,
left, right); at the end the map, x marking the cells with a wrong greedy action, o the route.
This is how the free move off the map was found out (docs/deviations.md, the edge of the map):

    python experiments/qstar_check.py maps/tuning/islands_20_seed104.txt --seed 101 --edge stay
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as in sweep.py: the same numbers as its runs

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from env import EDGE_MODES
from fit_qstar import q_star  # (experiments/ is on the path: this script's folder)
from loop import train
from sweep import build


def report(env, agent, cells, qs, step):
    """One evaluation's line(s); returns the set of cells whose greedy action is not optimal."""
    rows, cols = (np.array(k) for k in zip(*cells))
    q = agent.q_values(env.encode(rows, cols))  # (n_cells, 4)
    greedy = q.argmax(axis=1)
    ok = qs[np.arange(len(cells)), greedy] >= qs.max(axis=1) - 1e-6
    goal = cells.index(env.goal)
    ok[goal] = True  # no action is taken at the goal
    error = np.abs(q - qs)
    error[goal] = 0.0
    route, reached = env.greedy_route(agent)
    route = [(int(r), int(c)) for r, c in route]
    optimal = reached and len(route) - 1 == env.shortest_path_length()
    print(f"{step:>7,}  greedy action optimal in {ok.mean():.1%} of cells ({(~ok).sum()} not)"
          f"  mean |Q - Q*| {error.mean():.3f}  route {len(route) - 1} moves"
          f"{', optimal' if optimal else ', reaches G' if reached else ', does not reach G'}")  # fmt: skip
    wrong = [c for c in route if c != env.goal and not ok[cells.index(c)]]
    if wrong:
        i = cells.index(wrong[0])
        print(f"         first wrong cell of the route {wrong[0]}, {route.index(wrong[0])} moves "
              f"from S: Q* {np.round(qs[i], 3)}, Q {np.round(q[i], 3)}")  # fmt: skip
    return {c for c, good in zip(cells, ok) if not good}, route


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="map number 1-4 or a map file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--edge", choices=EDGE_MODES, help="default: the env's")
    p.add_argument("--steps", type=int, help="env steps (default: the map's, study/recipe.py)")
    p.add_argument("--every", type=int, default=10_000, help="env steps between reports")
    args = p.parse_args()
    setting = {} if args.edge is None else {"edge": args.edge}
    try:
        env, agent, steps = build(setting, args.map, "dueling", args.seed, args.steps)
    except ValueError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    cells, qs = q_star(env, agent.config.gamma)

    def on_eval(step, route, reached):
        if step % args.every == 0 and step < steps:
            report(env, agent, cells, qs, step)

    print(f"{args.map}, seed {args.seed}, edge={env.edge}: BFS optimum "
          f"{env.shortest_path_length()} moves")  # fmt: skip
    train(env, agent, steps, 250, early_stop=False, on_eval=on_eval)
    wrong, route = report(env, agent, cells, qs, steps)
    marks = {env.start: "S", env.goal: "G"}
    for r in range(env.height):
        print("".join(marks.get((r, c)) or ("#" if env.grid[r, c] else "x" if (r, c) in wrong
                      else "o" if (r, c) in route else ".") for c in range(env.width)))  # fmt: skip


if __name__ == "__main__":
    main()
