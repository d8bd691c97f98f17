"""Can the Q network represent the optimal Q function at all? A supervised capacity check.

Value iteration gives the exact Q*(s, a) of a map (the paper's rewards, gamma). The network is
then trained by plain regression on it (random batches of (cell, action) pairs, RMSprop), with no
reinforcement learning in the way. If the greedy route of the fitted network is not the BFS
optimum, no RL setting can make it so: the network is too small for the map. This decided the
hidden sizes (docs/deviations.md). On a dynamic sea (beyond/sea.py) the targets are plan.Reference's
exact Q* over every viable (cell, phase) state, and the check is plan.judge's verdict.

    python experiments/fit_qstar.py --hidden 50 20 --maps 1 2 3 4 --seeds 3
    python experiments/fit_qstar.py --hidden 128 128 --obs rowcol --gamma 0.98 --lr 3e-4 --steps 60000 --lr-end 0 --maps maps/long/tuning/maze_24_seed101.txt
    python experiments/fit_qstar.py --hidden 128 128 --obs rowcol --gamma 0.95 --lr 1e-3 --steps 60000 --maps maps/seas/tuning/maze_15_traffic_seed100.txt
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from beyond import plan
from network import QNetwork, RMSprop
from study.recipe import load_env


def q_star(env, gamma, sweeps=300):
    """Q*(s, a) for every open cell by value iteration: (n_cells, 4); the goal row is 0."""
    rows, cols = env.free_cells()
    cells = list(zip(rows.tolist(), cols.tolist()))
    index = {c: i for i, c in enumerate(cells)}
    V = np.zeros(len(cells))
    for _ in range(sweeps):
        Q = np.zeros((len(cells), env.n_actions))
        for i, cell in enumerate(cells):
            if cell == env.goal:
                continue
            for a in range(env.n_actions):
                nxt, r, terminated = env.move(cell, a)
                Q[i, a] = r + (0.0 if terminated else gamma * V[index[nxt]])
        V = Q.max(axis=1)
    return cells, Q


def route_is_optimal(env, cells, q):
    """Follow argmax_a q from S; True if it reaches G in the BFS-optimal number of moves."""
    index = {c: i for i, c in enumerate(cells)}
    position, moves = env.start, 0
    while position != env.goal and moves <= len(cells):
        position, _, terminated = env.move(position, int(np.argmax(q[index[position]])))
        moves += 1
        if terminated and position != env.goal:
            return False
    return position == env.goal and moves == env.shortest_path_length()


class _Fitted:
    """What plan.judge asks of an agent: Q values for a batch of observations."""

    def __init__(self, net):
        self.net = net

    def q_values(self, obs):
        return self.net.forward(obs)


def sea_targets(sea, gamma):
    """(X, Q, not_goal, solved) of a Sea: the observation and exact Q* (plan.Reference) of every
    viable (cell, phase) state, and a check: whether plan.judge calls a network solved."""
    ref = sea.reference()
    _, Q = ref.value_iteration(gamma)
    states = np.flatnonzero(ref.viable)
    X = sea._state_obs.reshape(-1, sea.obs_dim)[states]
    not_goal = np.ones(len(states), dtype=bool)  # G is not a state of the reference

    def solved(net):
        return plan.judge(sea, _Fitted(net), gamma)["solved"]

    return X, Q[states], not_goal, solved


def fit(env, hidden, lr, gamma, seed, steps, batch_size=64, check_every=5000, lr_end=None):
    """Regress Q* with the dueling network; returns the optimality of the route at each check
    (on a Sea: whether plan.judge calls it solved from every start phase).
    lr_end: the rate falls linearly from lr to lr_end over the steps (None: constant)."""
    if env.kind == "sea":
        X, Q, not_goal, solved = sea_targets(env, gamma)
    else:
        cells, Q = q_star(env, gamma)
        X = env.encode(*np.array(cells).T)  # (n_cells, 2)
        not_goal = np.array([c != env.goal for c in cells])

        def solved(net):
            return route_is_optimal(env, cells, net.forward(X))

    rng = np.random.default_rng(seed)
    net = QNetwork(env.obs_dim, env.n_actions, hidden, dueling=True, rng=rng)
    n = len(X)
    opt = RMSprop(net.params, lr)
    checks = []
    for step in range(1, steps + 1):
        if lr_end is not None:
            opt.lr = lr + (step / steps) * (lr_end - lr)
        b = rng.integers(0, n, batch_size)
        err = (net.forward(X[b]) - Q[b]) * not_goal[b, None]  # the goal is terminal: no target
        opt.step(net.backward(2 * err / batch_size))
        if step % check_every == 0:
            checks.append(solved(net))
    return checks


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hidden", type=int, nargs=2, default=[50, 20])
    p.add_argument("--maps", nargs="+", default=["1", "2", "3", "4"])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.9)
    p.add_argument("--obs", default="xy", help="location encoding (default xy, the paper's)")
    p.add_argument("--lr-end", type=float, help="a linear decay of the rate to this (default none)")
    args = p.parse_args()
    total = 0
    for spec in args.maps:
        env = load_env(spec, obs=args.obs)
        for seed in range(args.seeds):
            checks = fit(
                env, tuple(args.hidden), args.lr, args.gamma, seed, args.steps, lr_end=args.lr_end
            )
            total += checks[-1]
            marks = "".join("+" if c else "." for c in checks)
            print(f"map {spec} seed {seed}: optimal route at each 5k-step check {marks}")
    print(
        f"hidden {tuple(args.hidden)}: optimal at the end in {total}/{len(args.maps) * args.seeds}"
    )


if __name__ == "__main__":
    main()
