"""Train a USV to plan a route with DQN or the paper's Dueling DQN with tree sampling.

    python train.py --map 2 --algo dueling      # the paper's method: dueling network + PER
    python train.py --map 2 --preset paper      # ... with section III-C's settings as written
    python train.py --compare                   # the paper's comparison over seeds
    python train.py --map maps/seas/separation_14.txt --animate  # a dynamic sea (beyond/sea.py)

Reads top to bottom: the flags (one per field of agent.Config, env.EnvConfig, sea.SeaConfig),
the run (study/recipe.py: the env, the agent, the budget, what the map changes), training
(loop.train), the outputs (study/runs.py, plots.py). Progress lines and warnings go to stderr,
the result to stdout.
"""

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import settings as setting_fields  # first: an older Python stops here with one line

# The matrices here are tiny (batch 64): BLAS threads only add contention. Must precede numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from agent import Config  # noqa: E402
from env import EnvConfig  # noqa: E402
from loop import EVAL_EVERY, PATIENCE, Progress, train  # noqa: E402
from study import checkpoint, recipe, runs  # noqa: E402
from study.cli import (  # noqa: E402
    Parser, add_setting_flags, count, flag, given_dests, refuse, seed, shown,
)  # fmt: skip

# --preset NAME: settings under the flags given beside it (the table of docs/deviations.md).
PRESETS = {
    "paper": dict(  # section III-C as written; where it is silent, its most literal reading
        lr=1e-4, gamma=0.9, tau=0.01, epsilon_start=0.5, batch_size=64, memory_size=3000,
        alpha=0.6, beta=0.4, beta_increment=0.001, hidden=(50, 20),
        obs="xy", start="fixed", edge="stay",  # the location as two coordinates, from S
    ),  # fmt: skip
    "standard": dict(loss="huber", rms_rho=0.99),  # a standard-strength DQN (Stable-Baselines3)
}
COMPARE_ONLY = {"seeds", "jobs", "ablation"}
EVALUATE_ONLY = {"pairs", "mask"}
KEPT_BY_LOAD = set(recipe.CONFIG_KEYS) | {"algo", "per", "double", "preset", "seed"}
SETTING_KEYS = set(recipe.CONFIG_KEYS) | set(recipe.ENV_KEYS)


# ------------------------------------------------------------------------- the flags
def build_parser():
    p = Parser(description="Train DQN or Dueling DQN with tree sampling on a USV grid map.")
    add = p.add_argument
    add("--map", default="2", help="map number 1-4 or a map file (default 2)")
    add("--algo", choices=["dueling", "dqn"], default="dueling", help="dueling + PER or plain DQN")
    add("--per", action="store_true", default=None, help="prioritized replay (default: dueling)")
    add("--no-per", dest="per", action="store_false", help="uniform replay (default: dqn)")
    add("--double", action=argparse.BooleanOptionalAction,
        help="double-DQN target (van Hasselt et al. 2016); default: off, or the map's rule")
    add("--preset", choices=sorted(PRESETS), help="named settings; flags beside it override them")
    add("--steps", type=count,
        help="env steps (default: 80,000, or the map's rule; --load: this many more)")
    add("--seed", type=seed, default=0, help="random seed (default 0)")
    add("--out", help="output directory (default results/map<N>-<algo>-seed<S>/)")
    add("--save", metavar="FILE.npz", help="write a checkpoint (study/checkpoint.py) at the end")
    add("--load", metavar="FILE.npz", help="start from a checkpoint, in its env settings")
    add("--quiet", action="store_true", help="no progress line")
    add("--plot-values", action="store_true", help="values.png: V(s) or max Q, greedy arrows")
    add("--animate", action="store_true", help="route.gif: the greedy route at evaluations; "
        "episode.gif (on a dynamic sea, sea.gif: the vessels moving): the final greedy episode, "
        "step by step")  # fmt: skip
    add("--no-early-stop", action="store_true", help="train the whole budget")
    add("--eval-every", type=count, default=EVAL_EVERY, help="env steps between greedy evaluations")
    add("--patience", type=count, default=PATIENCE, help="stop after this many optimal ones")
    rules = "; a map's rule, study/recipe.py, may change a default that is not given"
    add_setting_flags(p, EnvConfig, f"env settings (env.EnvConfig{rules})")
    if runs.sea:  # beyond the paper: a student copy has it only with its exercise
        add_setting_flags(p, runs.sea.SeaConfig, "dynamic sea (beyond/sea.py: SeaConfig)",
                          runs.SEA_SETTINGS)  # fmt: skip
    if runs.charts:
        add_charts_flags(p)
    else:
        p.set_defaults(train_maps=None, evaluate=False)
    add_setting_flags(p, Config, f"hyperparameters (agent.Config{rules})")
    g = p.add_argument_group("comparison (study/compare.py)")
    g.add_argument("--compare", action="store_true", help="DQN vs the paper's method over seeds")
    g.add_argument("--seeds", type=count, default=10, help="seeds 0..K-1 (default 10)")
    g.add_argument("--maps", nargs="+", default=["1", "2", "3", "4"],
                   help="maps (default 1-4); --evaluate: the charts (globs allowed)")
    g.add_argument("--jobs", type=count, default=os.cpu_count() or 1, help="worker processes")
    g.add_argument("--ablation", action="store_true", help="add dqn+per, dueling+uniform, +double")
    return p


def add_charts_flags(p):
    """The flags of one agent over many charts (beyond/charts.py) and of --evaluate."""
    from beyond import navigate

    g = p.add_argument_group("many charts, one agent (beyond/charts.py, beyond/navigate.py)")
    g.add_argument("--train-maps", metavar="SPEC", help="train over many charts: a glob of map "
                   "files or KIND:SIDES[:density=LOW-HIGH], e.g. islands:12-24:density=0.10-0.25 "
                   "(the USV senses a window of the chart: --obs local)")  # fmt: skip
    add_setting_flags(p, runs.charts.ChartsConfig, "over many charts (ChartsConfig)",
                      runs.CHARTS_SETTINGS)  # fmt: skip
    g.add_argument("--evaluate", action="store_true", help="no training: the --load "
                   "checkpoint's greedy policy on --map, or on every chart of --maps, from "
                   "seeded (S, G) pairs")  # fmt: skip
    g.add_argument("--pairs", type=count, default=navigate.PAIRS,
                   help=f"--evaluate: (S, G) pairs per chart (default {navigate.PAIRS})")
    g.add_argument("--mask", choices=navigate.MASKS, default="none",
                   help="--evaluate: none, or fresh-water: the agent's Q-values choose only "
                   "among moves into water the window shows, never back onto a visited cell "
                   "while another is free (the rule's memory lent to the agent)")  # fmt: skip


def settings(args, base=None):
    """{name: value} of every setting given: `base` (a checkpoint's env record), the preset, then
    the flags (a value the map's rules never change); ValueError (one line) if one is bad."""
    values = {**(base or {}), **PRESETS.get(args.preset, {}), **vars(args)}
    values = {k: v for k, v in values.items() if k in SETTING_KEYS}
    for settings_class in (Config, *runs.SETTINGS_CLASSES):
        setting_fields.check_values(settings_class, values)
    if args.double is not None:
        values["double"] = args.double
    return values


# ------------------------------------------------------------------------- the run
def trained_on(args):
    """The map a run trains on: --map, or runs.TRAIN_MAPS + the --train-maps SPEC."""
    return args.map if args.train_maps is None else runs.TRAIN_MAPS + args.train_maps


def build(args, given):
    """The run (study/recipe.Run: env, agent, budget, what the map changed; new, or from
    --load) and its output directory; ValueError if bad. With --load the budget is --steps more
    (none unless given)."""
    refuse(given & COMPARE_ONLY, "applies only with --compare")
    refuse(given & {"maps"}, "applies only with --compare or --evaluate")
    refuse(given & EVALUATE_ONLY, "applies only with --evaluate")
    if args.train_maps is not None:
        refuse(given & {"map"}, "with --train-maps the charts come from SPEC (to plan on one "
               "chart afterwards: --load with --evaluate)")  # fmt: skip
    spec = trained_on(args)
    if args.load:
        refuse(given & KEPT_BY_LOAD, "a loaded checkpoint keeps its algorithm, settings and seed")
        runs.check_window(spec, {k: getattr(args, k) for k in given & SETTING_KEYS})
        agent, record = checkpoint.load(args.load)
        checkpoint.check_kind(record, runs.map_kind(spec), args.load, args.map)
        values = settings(args, {k: v for k, v in record.items() if k in SETTING_KEYS})
        env, changes = recipe.map_env(spec, values)
        checkpoint.check_fits(record, agent, env, args.load)
        if args.steps and agent.learning_rate == 0:  # a decaying rate has reached its end of 0
            raise ValueError(f"{args.load}: its learning rate has decayed to 0 "
                             f"(lr_end 0 after {agent.config.lr_decay_steps} env steps): "
                             "more steps would not change it")  # fmt: skip
        print(checkpoint.describe(args.load, agent, record, env))
        run = recipe.Run(env, agent, args.steps or 0, changes, values, env.settings.as_dict())
    else:
        run = recipe.build_run(spec, settings(args), args.algo, args.seed, args.steps,
                               per=args.per)  # fmt: skip
    agent = run.agent
    name = runs.algo_name(agent.dueling, agent.prioritized, agent.double)
    name += f"-{args.preset}" if args.preset else ""  # a preset's run never overwrites another's
    out = Path(args.out or f"results/map{runs.map_label(spec)}-{name}-seed{agent.seed}")
    runs.make_output_dir(out)
    if args.save:
        checkpoint.check_writable(args.save)
    return run, out


def paper_differences(run):
    """{name: {"value": in force, "paper": section III-C's}} of the settings in force (the
    defaults, the map's rules, the flags) that differ from PRESETS["paper"]."""
    in_force = {**run.env.settings.as_dict(), **dataclasses.asdict(run.agent.config)}
    return {k: {"value": in_force[k], "paper": v} for k, v in PRESETS["paper"].items()
            if k in in_force and in_force[k] != v}  # fmt: skip


def unlike_the_paper(differences):
    """The run line's words for paper_differences: 'lr 0.0003 (0.0001), ...'."""
    if not differences:
        return "as the paper's section III-C"
    words = [f"{flag(k)[2:]} {shown(d['value'])} ({shown(d['paper'])})"
             for k, d in differences.items()]  # fmt: skip
    return ("unlike the paper's section III-C (its value in brackets): " + ", ".join(words)
            + "; --preset paper for the paper's own")  # fmt: skip


# ------------------------------------------------------------------------- evaluation
def evaluate(args, given):
    """--evaluate: the loaded agent's greedy policy (under --mask) on --map or every chart of
    --maps, from --pairs seeded (S, G) pairs each, beside the rule, the free-space planner with
    the same window, and BFS: a table, summary.json and evaluation.csv."""
    from beyond import navigate

    if not args.load:
        raise ValueError("--evaluate: needs --load FILE.npz (the agent to evaluate)")
    training = {"train_maps", "steps", "save", "animate", "plot_values", "eval_every", "patience",
                "no_early_stop"}
    refuse(given & (training | KEPT_BY_LOAD),
           "applies to training, not with --evaluate")  # fmt: skip
    runs.check_window(args.map, {k: getattr(args, k) for k in given & SETTING_KEYS})
    agent, record = checkpoint.load(args.load)
    paths = navigate.expand(args.maps if "maps" in given else [args.map])
    values = settings(args, {k: v for k, v in record.items() if k in SETTING_KEYS})
    env_settings = {k: v for k, v in values.items() if k in setting_fields.names(EnvConfig)}
    memory = record.get("memory", "none")  # what an agent of many charts remembers
    for path in paths:  # every chart must fit the agent before any is planned on
        checkpoint.check_kind(record, runs.map_kind(path), args.load, path)
        env = runs.load_env(path, **env_settings)
        dim = None if memory == "none" else runs.charts.Memory.obs_dim(env.settings.window, memory)
        checkpoint.check_fits(record, agent, env, args.load, obs_dim=dim)
    policies = navigate.references(agent, args.mask, memory)
    rows = navigate.evaluate(paths, policies, dict.fromkeys(policies, env_settings), k=args.pairs,
                             seed=args.seed)  # fmt: skip
    out = Path(args.out or f"results/evaluate-{Path(args.load).stem}")
    runs.make_output_dir(out)
    written = navigate.write(rows, out, {"checkpoint": args.load, "pairs": args.pairs,
                                         "seed": args.seed, "mask": args.mask, "memory": memory,
                                         "env": env_settings})  # fmt: skip
    print(navigate.report(rows))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    given = given_dests(parser, argv)
    try:
        if args.compare:
            from study import compare  # the comparison machinery, only when asked for

            plan = compare.check_args(args, given, settings(args))
        elif args.evaluate:
            return evaluate(args, given)
        else:
            run, out = build(args, given)
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")
    if args.compare:
        return compare.main(args, *plan)

    # --------------------------------------------------------------------- training
    env, agent, steps = run.env, run.agent, run.steps
    differences = paper_differences(run)
    if not args.load:
        print(f"{run.describe('no setting changed by the map')}; {unlike_the_paper(differences)}")
    warning = recipe.beyond_measured(env)
    if warning:
        print(warning, file=sys.stderr)
    snapshots = []  # (env step, greedy route, reached) at every evaluation, for --animate
    on_eval = (lambda *snapshot: snapshots.append(snapshot)) if args.animate else None
    progress = Progress(args.quiet, every_steps=max(1000, steps // 20))
    t0 = time.perf_counter()
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run ends by name
            history, evals, interrupted = train(env, agent, steps, args.eval_every,
                                                args.patience, not args.no_early_stop,
                                                progress, on_eval)  # fmt: skip
    except FloatingPointError as e:
        parser.exit(1, f"{parser.prog}: error: {e}\n")
    except NotImplementedError as e:  # a student copy: an exercise still to do
        parser.exit(1, f"{parser.prog}: error: {e} (an exercise still to do, EXERCISES.md)\n")
    finally:
        progress.close()
    wall = time.perf_counter() - t0

    # --------------------------------------------------------------------- outputs
    verdict = env.judge(agent)
    route, reached = verdict["route"], verdict["reached"]
    summary = runs.summarize_run(trained_on(args), run, history, evals, verdict, wall,
                                 args.patience)  # fmt: skip
    summary["unlike_the_paper"] = differences
    written = runs.write_outputs(out, history, summary)
    if args.save:
        checkpoint.save(agent, args.save, env)
        written.append(Path(args.save))
    if history or args.plot_values:
        import plots  # matplotlib only when there is something to draw

        title = f"map {summary['map']}, {summary['algo']}, seed {agent.seed}"
        written += plots.run_figures(env, agent, history, route, reached, snapshots, out, title,
                                     values=args.plot_values)  # fmt: skip
    print(runs.report(env, summary, route, written))
    if interrupted:
        print("interrupted: the files above hold the training so far", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # the reader of stdout has gone (| head): end quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        sys.exit(141)  # 128 + SIGPIPE, what a shell reports for a tool stopped that way
