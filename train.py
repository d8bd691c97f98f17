"""Train a USV to plan a route with DQN or the paper's Dueling DQN with tree sampling.

    python train.py --map 2 --algo dueling      # the paper's method: dueling network + PER
    python train.py --map 3 --algo dqn          # its baseline: plain network, uniform replay

Reads top to bottom: command line, outputs, main. The training loop itself is in loop.py.
"""

import os

# The matrices here are tiny (batch 64): BLAS threads only add contention. Must precede numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from agent import Config, DQNAgent  # noqa: E402
from env import MAPS, GridWorld  # noqa: E402
from loop import (
    Progress,
    converged_at,
    greedy_route,
    train,
)  # noqa: E402  # noqa: E402, F401 (also for importers)

DEFAULT_STEPS = 50_000  # the paper reports convergence after 12k-27k steps (section IV)


# ------------------------------------------------------------------------- command line
class _Parser(argparse.ArgumentParser):
    def error(self, message):
        """One line on stderr and exit status 2, instead of usage plus error."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(kind, low, high=math.inf, low_open=False, what="positive"):
    """An argparse type: a finite `kind` (int or float) in [low, high], or (low, high] if low_open."""

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            noun = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
        above_low = value > low if low_open else value >= low
        if not (math.isfinite(value) and above_low and value <= high):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value

    return parse


_positive_int = _number(int, 0, low_open=True)
_positive_float = _number(float, 0.0, low_open=True)
_fraction = _number(float, 0.0, 1.0, what="between 0 and 1")
_rate = _number(float, 0.0, 1.0, low_open=True, what="above 0 and at most 1")
_seed = _number(int, 0, what="0 or more")


# Flags that set a Config field of the same name: (flag, type, help).
HYPERPARAMETER_FLAGS = [
    ("--lr", _positive_float, "RMSprop learning rate"),
    ("--gamma", _fraction, "discount factor"),
    ("--batch-size", _positive_int, "transitions per learning step"),
    ("--memory-size", _positive_int, "replay memory capacity"),
    ("--epsilon-start", _fraction, "initial probability of a random action"),
    ("--epsilon-end", _fraction, "final probability of a random action"),
    ("--epsilon-decay-steps", _positive_int, "env steps of the linear epsilon decay"),
    ("--tau", _rate, "soft target update rate"),
    ("--learn-start", _positive_int, "transitions stored before learning begins"),
    ("--learn-every", _positive_int, "env steps per learning step"),
]


def build_parser():
    d = Config()
    p = _Parser(
        description="Train DQN or Dueling DQN with tree (prioritized) sampling on a USV grid map.",
        epilog="Checkpoints (--save/--load) hold the network, optimizer state, config and counters, "
        "not the replay memory: a continued run refills it before learning again. With --load the "
        "checkpoint's algorithm and hyperparameters are used and the flags for them are ignored.",
    )
    p.add_argument("--map", default="2", help="map number 1-4 or a map file (default 2)")
    p.add_argument(
        "--algo",
        choices=["dueling", "dqn"],
        default="dueling",
        help="dueling: dueling network + prioritized replay (the paper); dqn: plain + uniform",
    )
    p.add_argument(
        "--per",
        dest="per",
        action="store_true",
        default=None,
        help="prioritized replay (default: on for dueling, off for dqn)",
    )
    p.add_argument("--no-per", dest="per", action="store_false", help="uniform replay")
    p.add_argument(
        "--double", action="store_true", help="double-DQN target (van Hasselt et al. 2016)"
    )
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help=f"budget of env steps (default {DEFAULT_STEPS}; with --load: train this many more)",
    )
    p.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    p.add_argument(
        "--out",
        default=None,
        help="output directory (default results/map<N>-<algo>-seed<S>/; --compare: results/compare/)",
    )
    p.add_argument("--save", default=None, metavar="FILE.npz", help="write a checkpoint at the end")
    p.add_argument(
        "--load",
        default=None,
        metavar="FILE.npz",
        help="start from a checkpoint: evaluate it, or continue training with --steps",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument(
        "--plot-values",
        action="store_true",
        help="values.png: V(s) (dueling) or max Q (plain) and greedy arrows; works with --load",
    )
    p.add_argument(
        "--animate",
        action="store_true",
        help="route.gif: the greedy route at checkpoints during training",
    )
    p.add_argument("--no-early-stop", action="store_true", help="train the whole budget")
    p.add_argument(
        "--eval-every",
        type=_positive_int,
        default=250,
        help="env steps between greedy evaluations (default 250)",
    )
    p.add_argument(
        "--patience",
        type=_positive_int,
        default=8,
        help="stop once the greedy route is optimal this many evaluations in a row (default 8)",
    )
    p.add_argument(
        "--max-steps", type=_positive_int, default=None, help="episode length (default 4*H*W)"
    )
    p.add_argument(
        "--collision",
        choices=["stay", "end"],
        default="stay",
        help="stay: bounce back and go on (default); end: a collision ends the episode",
    )
    for flag, kind, text in HYPERPARAMETER_FLAGS:
        key = flag[2:].replace("-", "_")
        p.add_argument(
            flag, type=kind, default=getattr(d, key), help=f"{text} (default %(default)s)"
        )
    p.add_argument(
        "--target-update",
        type=_positive_int,
        default=None,
        help="hard target copy every N learning steps instead of the soft update",
    )
    g = p.add_argument_group(
        "comparison", "python train.py --compare: DQN vs the paper's method over seeds (compare.py)"
    )
    g.add_argument("--compare", action="store_true", help="run the paper's comparison")
    g.add_argument("--seeds", type=_positive_int, default=10, help="seeds 0..K-1 (default 10)")
    g.add_argument(
        "--maps", nargs="+", default=["1", "2", "3", "4"], help="map numbers or files (default 1-4)"
    )
    g.add_argument(
        "--jobs",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help="worker processes (default: the number of CPU cores)",
    )
    g.add_argument(
        "--ablation", action="store_true", help="add dqn+per, dueling+uniform, dueling+double"
    )
    return p


def load_env(spec, **env_kwargs):
    """A GridWorld from a map number ('1'-'4') or a map file path."""
    if spec.strip().lstrip("-").isdigit():
        number = int(spec)
        if number not in MAPS:
            raise ValueError(
                f"unknown map {spec}: built-in maps are {sorted(MAPS)}, or give a map file"
            )
        return GridWorld(number, **env_kwargs)
    if not os.path.exists(spec):
        raise ValueError(f"map file {spec}: no such file (or give a map number {sorted(MAPS)})")
    return GridWorld.from_file(spec, **env_kwargs)


def map_label(spec):
    """'3' -> '3'; 'maps/heldout_a.txt' -> 'heldout_a' (for file and directory names)."""
    spec = str(spec)
    return spec if spec.isdigit() else Path(spec).stem


def make_output_dir(out):
    """Create the directory `out` (with parents); ValueError naming the problem if it cannot be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"cannot create output directory {out} ({e.strerror or e})") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"output directory {out} is not writable")
    return out


def algo_name(dueling, prioritized, double):
    """'dueling' (with PER) and 'dqn' (uniform) are the paper's two; other cells get suffixes."""
    name = "dueling" if dueling else "dqn"
    if prioritized != dueling:
        name += "+per" if prioritized else "+uniform"
    return name + ("+double" if double else "")


# ------------------------------------------------------------------------- outputs
HISTORY_FIELDS = [
    "episode",
    "env_steps",
    "return",
    "length",
    "loss",
    "td_mse",
    "epsilon",
    "beta",
    "seconds",
    "reached_goal",
]


def write_outputs(out, history, summary):
    """history.csv and summary.json, each written to a temporary name and then renamed."""
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "history.csv.tmp"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=HISTORY_FIELDS)
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in h.items()} for h in history)
    os.replace(tmp, out / "history.csv")
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(tmp, out / "summary.json")


def summarize_run(spec, seed, env, agent, history, evals, route, reached, wall_seconds, patience):
    """The summary.json of one run (the keys other tools read)."""
    return {
        "map": int(spec) if str(spec).isdigit() else str(spec),
        "algo": algo_name(agent.dueling, agent.prioritized, agent.double),
        "seed": seed,
        "env_steps": agent.env_steps,
        "episodes": len(history),
        "converged_at_step": converged_at(evals, patience),
        "greedy_path_length": len(route) - 1 if reached else None,
        "optimal_path_length": env.shortest_path_length(),
        "reached_goal": reached,
        "mean_episode_steps": float(np.mean([h["length"] for h in history])) if history else None,
        "mean_episode_seconds": (
            float(np.mean([h["seconds"] for h in history])) if history else None
        ),
        "wall_seconds": wall_seconds,
    }


# ------------------------------------------------------------------------- main
def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.compare:
        import compare

        try:
            checked = compare.check_args(args)
        except (ValueError, OSError) as e:
            parser.exit(2, f"{parser.prog}: error: {e}\n")
        return compare.main(args, *checked)
    try:
        env = load_env(args.map, max_steps=args.max_steps, collision=args.collision)
        if args.load:
            agent = DQNAgent.load(args.load)
            if (agent.obs_dim, agent.n_actions) != (env.obs_dim, env.n_actions):
                raise ValueError(
                    f"{args.load}: checkpoint is for obs_dim={agent.obs_dim}, "
                    f"n_actions={agent.n_actions}; this map needs 2 and 4"
                )
        else:
            keys = [flag[2:].replace("-", "_") for flag, _, _ in HYPERPARAMETER_FLAGS]
            config = Config(target_update=args.target_update, **{k: getattr(args, k) for k in keys})
            dueling = args.algo == "dueling"
            per = dueling if args.per is None else args.per
            agent = DQNAgent(
                env.obs_dim,
                env.n_actions,
                config,
                dueling=dueling,
                prioritized=per,
                double=args.double,
                seed=args.seed,
            )
        name = algo_name(agent.dueling, agent.prioritized, agent.double)
        default_out = f"results/map{map_label(args.map)}-{name}-seed{args.seed}"
        out = make_output_dir(Path(args.out or default_out))
        if args.save and not os.access(Path(args.save).resolve().parent, os.W_OK):
            raise ValueError(f"--save {args.save}: its directory does not exist or is not writable")
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")

    steps = args.steps if args.steps is not None else (0 if args.load else DEFAULT_STEPS)
    t0 = time.perf_counter()
    history, evals, interrupted = [], [], False
    snapshots = []  # (env step, greedy route, reached) at every evaluation, for --animate
    on_eval = (
        (lambda step, route, reached: snapshots.append((step, route, reached)))
        if (args.animate)
        else None
    )
    if steps:
        progress = Progress(args.quiet, every_steps=max(1000, steps // 20))
        try:
            with np.errstate(
                over="ignore", invalid="ignore"
            ):  # a diverging run ends below, by name
                history, evals, interrupted = train(
                    env,
                    agent,
                    steps,
                    args.eval_every,
                    args.patience,
                    not args.no_early_stop,
                    progress,
                    on_eval,
                )
        except FloatingPointError as e:
            progress.close()
            parser.exit(1, f"{parser.prog}: error: {e}\n")
        progress.close()
    wall = time.perf_counter() - t0
    route, reached = greedy_route(env, agent)
    summary = summarize_run(
        args.map, args.seed, env, agent, history, evals, route, reached, wall, args.patience
    )
    write_outputs(out, history, summary)
    written = [out / "history.csv", out / "summary.json"]
    if args.save:
        agent.save(args.save)
        written.append(Path(args.save))
    title = f"map {args.map}, {name}, seed {args.seed}"
    if history or args.plot_values:
        import plots  # matplotlib is imported only when there is something to draw
    if history:
        plots.plot_learning_curves(history, out / "curves.png", title)
        plots.plot_route(env, route, out / "route.png", title, reached)
        written += [out / "curves.png", out / "route.png"]
    if args.plot_values:
        plots.plot_values(env, agent, out / "values.png", title)
        written.append(out / "values.png")
    if args.animate and snapshots:
        keep = np.unique(np.linspace(0, len(snapshots) - 1, 12).round().astype(int))
        frames = [snapshots[i] for i in keep] + [(agent.env_steps, route, reached)]
        plots.animate_routes(env, frames, out / "route.gif", title)
        written.append(out / "route.gif")

    print(env.render(route))
    length = (
        f"{len(route) - 1} moves"
        if reached
        else f"goal not reached ({len(route) - 1} moves, then stuck)"
    )
    print(f"greedy route: {length}; BFS optimum: {env.shortest_path_length()} moves")
    conv = summary["converged_at_step"]
    print(
        f"converged at env step {conv}"
        if conv is not None
        else f"not converged within {agent.env_steps} env steps"
    )
    print(f"{agent.env_steps} env steps, {len(history)} episodes, {wall:.1f} s")
    print("wrote " + ", ".join(str(p) for p in written))
    if interrupted:
        print("interrupted: the files above hold the training so far", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
