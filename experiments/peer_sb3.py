"""A peer baseline: Stable-Baselines3's DQN on our maps, measured the way train.py --compare is.

Not part of the project's dependencies: it runs only in a virtual environment of its own with
stable-baselines3 installed (docs/results.md, "A peer baseline", says how). A small Gymnasium
adapter gives SB3 our GridWorld; every 250 env steps a callback follows SB3's greedy route from
S with env.greedy_route; the convergence step is loop.converged_at and training stops early
after 8 optimal evaluations in a row, as in train.py and experiments/sweep.py.

    python experiments/peer_sb3.py --maps 1 2 3 4 --seeds 10 --csv peer.csv
    python experiments/peer_sb3.py --obs xy --start fixed --gamma 0.9 --lr 1e-3 --memory-size 3000
"""

import argparse
import csv
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from agent import Config
from env import EDGE_MODES
from loop import EVAL_EVERY, PATIENCE, converged_at
from study.recipe import build_run
from study.recipe import load_env


class USVGym(gym.Env):
    """Our GridWorld behind the Gymnasium interface (observation: the env's location encoding)."""

    def __init__(self, grid):
        self.grid = grid
        self.observation_space = gym.spaces.Box(0.0, 1.0, (grid.obs_dim,), np.float32)
        self.action_space = gym.spaces.Discrete(grid.n_actions)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        obs, info = self.grid.reset(seed=seed)
        return obs.astype(np.float32), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.grid.step(int(action))
        return obs.astype(np.float32), float(reward), terminated, truncated, info


class GreedyRoute(BaseCallback):
    """Every EVAL_EVERY env steps: is SB3's greedy route from S the BFS optimum? With early_stop,
    training ends after PATIENCE optimal evaluations in a row, as train.py's does."""

    def __init__(self, grid, early_stop):
        super().__init__()
        self.grid, self.early_stop, self.evals, self.streak = grid, early_stop, [], 0
        self.optimal_length = grid.shortest_path_length()

    def q_values(self, obs_batch):  # what env.greedy_route asks of an agent
        with torch.no_grad():
            return self.model.q_net(torch.as_tensor(obs_batch, dtype=torch.float32)).numpy()

    def _on_step(self):
        if self.num_timesteps % EVAL_EVERY == 0:
            route, reached = self.grid.greedy_route(self)
            optimal = reached and len(route) - 1 == self.optimal_length
            self.evals.append((self.num_timesteps, optimal))
            self.streak = self.streak + 1 if optimal else 0
        return not (self.early_stop and self.streak >= PATIENCE)


def run_one(task):
    """Train SB3's DQN on one (map, seed) for the whole budget; return its outcome."""
    spec, seed, args = task
    torch.set_num_threads(1)
    grid = load_env(spec, obs=args.obs, start=args.start, edge=args.edge)
    cfg = build_run(spec, {}, seed=seed).agent.config  # our defaults and the map's rules
    eval_grid = load_env(spec, obs=args.obs, edge=args.edge)  # a copy: evaluating never moves it
    model = DQN(
        "MlpPolicy",
        USVGym(grid),
        learning_rate=args.lr,
        buffer_size=args.memory_size,
        learning_starts=cfg.learn_start,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=args.gamma,
        train_freq=1,  # one learning step per env step, as ours
        gradient_steps=1,
        target_update_interval=1,  # with tau < 1: a soft update every step, as ours
        exploration_initial_eps=cfg.epsilon_start,
        exploration_final_eps=cfg.epsilon_end,
        exploration_fraction=cfg.epsilon_decay_steps / args.steps,
        max_grad_norm=args.max_grad_norm,
        policy_kwargs={
            "net_arch": list(cfg.hidden),
            "optimizer_class": torch.optim.RMSprop,
            "optimizer_kwargs": {"alpha": cfg.rms_rho, "eps": cfg.rms_eps},
        },
        seed=seed,
        device="cpu",
    )
    callback = GreedyRoute(eval_grid, not args.no_early_stop)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=callback)
    wall = time.perf_counter() - t0
    final_optimal = bool(callback.evals and callback.evals[-1][1])
    return spec, seed, final_optimal, converged_at(callback.evals, PATIENCE), wall


def main():
    defaults = Config()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--maps", nargs="+", default=["1", "2", "3", "4"])
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=80_000, help="env steps per run (budget)")
    p.add_argument("--no-early-stop", action="store_true", help="train the whole budget")
    p.add_argument("--obs", default="rowcol")
    p.add_argument("--start", choices=["fixed", "random"], default="random")
    p.add_argument("--edge", choices=EDGE_MODES, default="collide")
    p.add_argument("--gamma", type=float, default=defaults.gamma)
    p.add_argument("--lr", type=float, default=defaults.lr)
    p.add_argument("--memory-size", type=int, default=defaults.memory_size)
    p.add_argument("--max-grad-norm", type=float, default=10.0, help="SB3's default: 10")
    p.add_argument("--jobs", type=int, default=os.cpu_count())
    p.add_argument("--csv", help="also write one row per run to this file")
    args = p.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    tasks = [(m, s, args) for m in args.maps for s in seeds]
    with mp.Pool(args.jobs) as pool:
        rows = sorted(pool.imap_unordered(run_one, tasks), key=lambda r: (r[0], r[1]))
    versions = (
        f"stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__}, "
        f"gymnasium {gym.__version__}, numpy {np.__version__}"
    )
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["map", "seed", "optimal", "converged_at", "wall_s", "versions"])
            writer.writerows([*r[:4], f"{r[4]:.2f}", versions] for r in rows)
    print(versions)
    print(f"{args.steps} steps, seeds {list(seeds)}, {vars(args)}")
    print("map | final route optimal | converged | median convergence step | mean wall s")
    for m in args.maps:
        mine = [r for r in rows if r[0] == m]
        convs = [r[3] for r in mine if r[3] is not None]
        median = f"{np.median(convs):,.0f}" if convs else "-"
        print(
            f"{m} | {sum(r[2] for r in mine)}/{len(mine)} | {len(convs)}/{len(mine)} | {median} | "
            f"{np.mean([r[4] for r in mine]):.1f}"
        )


if __name__ == "__main__":
    main()
