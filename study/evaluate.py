"""The evaluation of one agent on charts (beyond the paper): its greedy policy from seeded pairs.

A checkpoint (train.py --save, most often of an agent trained over many charts with
--train-maps) is followed on --map or on every chart of --maps, from --pairs seeded (S, G)
pairs each, beside the hand-written rule, the free-space planner with the same window, and BFS
(beyond/navigate.py has each one and the SPL they are scored by): a table, summary.json and
evaluation.csv.

    python -m study.evaluate --load charts.npz --maps "maps/charts/heldout/*.txt"
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as train.py: tiny matrices, one thread

from env import EnvConfig
from study import checkpoint, recipe, runs
from study.cli import Parser, add_setting_flags, count, given_dests, seed

navigate = recipe.beyond("navigate")  # None in a student copy made without exercise 11


def build_parser():
    p = Parser(prog="python -m study.evaluate", description=__doc__.splitlines()[0])
    add = p.add_argument
    add("--load", metavar="FILE.npz", required=True, help="the checkpoint of the agent")
    add("--map", default="2", help="the one chart to plan on: a map number 1-4 or a map file "
        "(default 2)")  # fmt: skip
    add("--maps", nargs="+", metavar="CHART", help="the charts to plan on instead of --map "
        "(globs allowed, e.g. 'maps/charts/heldout/*.txt')")  # fmt: skip
    add("--pairs", type=count, default=navigate.PAIRS, help=f"(S, G) pairs per chart (default "
        f"{navigate.PAIRS})")  # fmt: skip
    add("--mask", choices=navigate.MASKS, default="none", help="none, or fresh-water: the "
        "agent's Q-values choose only among moves into water the window shows, never back "
        "onto a visited cell while another is free (the rule's memory lent to the agent)")
    add("--seed", type=seed, default=0, help="the seed of the pairs (default 0)")
    add("--out", help="output directory (default results/evaluate-<checkpoint's name>/)")
    add_setting_flags(p, EnvConfig, "env settings (env.EnvConfig; default: the checkpoint's)")
    return p


def main(argv=None):
    if navigate is None:
        sys.exit("python -m study.evaluate: the charts' evaluation needs beyond/navigate.py, "
                 "which is not in this student copy (exercises.py make brings it with exercise 11)")
    parser = build_parser()
    args = parser.parse_args(argv)
    given = given_dests(parser, argv)
    try:
        written, rows = evaluate(args, {k: getattr(args, k) for k in given & set(vars(args))
                                        if hasattr(EnvConfig, k)})  # fmt: skip
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")
    print(navigate.report(rows))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def evaluate(args, flags):
    """(files written, rows): every chart read once, its env checked against the checkpoint
    before any is planned on, and that env planned on. flags: the env settings given."""
    recipe.check_window(args.map, flags)
    agent, record = checkpoint.load(args.load)
    paths = navigate.expand(args.maps if args.maps is not None else [args.map])
    env_settings = {**navigate.task_settings(record), **flags}
    memory = record.get("memory", "none")  # what an agent of many charts remembers
    envs = {}
    for path in paths:  # every chart must fit the agent before any is planned on
        checkpoint.check_kind(record, recipe.map_kind(path), args.load, path)
        envs[path] = env = recipe.load_env(path, **env_settings)
        charts = recipe.beyond("charts") if memory != "none" else None
        dim = charts.Memory.obs_dim(env.settings.window, memory) if charts else None
        checkpoint.check_fits(record, agent, env, args.load, obs_dim=dim)
    policies = navigate.references(agent, args.mask, memory)
    rows = navigate.evaluate(envs, policies, dict.fromkeys(policies, env_settings), k=args.pairs,
                             seed=args.seed)  # fmt: skip
    out = runs.make_output_dir(Path(args.out or f"results/evaluate-{Path(args.load).stem}"))
    about = {"checkpoint": args.load, "pairs": args.pairs, "seed": args.seed, "mask": args.mask,
             "memory": memory, "env": env_settings}  # fmt: skip
    return navigate.write(rows, out, about), rows


if __name__ == "__main__":
    sys.exit(main())
