"""Train a USV to plan a route with DQN or the paper's Dueling DQN with tree sampling.

    python train.py --map 2 --algo dueling      # the paper's method: dueling network + PER
    python train.py --map 2 --preset paper      # ... with section III-C's settings as written
    python train.py --compare                   # the paper's comparison over seeds (study/compare.py)

Reads top to bottom: the flags (one per field of agent.Config and env.EnvConfig, a sea's and
many charts' when given), the run (study/recipe.build_run), training (loop.train), the outputs
(study/runs.py, plots.py). Progress lines and warnings go to stderr, the result to stdout.
"""

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import settings  # noqa: F401  first: an older Python stops here with one line

# The matrices here are tiny (batch 64): BLAS threads only add contention. Must precede numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from agent import Config
from env import EnvConfig
from loop import EVAL_EVERY, PATIENCE, Progress, train
from study import checkpoint, recipe, runs
from study.cli import Parser, add_setting_flags, count, flag, given_dests, seed, shown

PRESETS = recipe.PRESETS  # the run's own flags below; every other flag is a setting's
RUN_FLAGS = set("map algo per double preset steps seed out save load quiet plot_values animate "
                "no_early_stop eval_every patience train_maps compare".split())


# ------------------------------------------------------------------------- the flags
def build_parser(argv=None):
    """The flags of a run. A sea's (beyond/sea.py) and many charts' (beyond/charts.py) are
    added when argv holds a flag the paper's do not know (or --help, or argv None: every flag),
    so that a run without them loads nothing beyond the paper."""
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
        "step by step")
    add("--no-early-stop", action="store_true", help="train the whole budget")
    add("--eval-every", type=count, default=EVAL_EVERY, help="env steps between greedy evaluations")
    add("--patience", type=count, default=PATIENCE, help="stop after this many optimal ones")
    add("--compare", action="store_true", help="the paper's comparison of DQN and its method "
        "over seeds, with flags of its own: python train.py --compare --help")
    rules = "; a map's rule, study/recipe.py, may change a default that is not given"
    add_setting_flags(p, EnvConfig, f"env settings (env.EnvConfig{rules})")
    add_setting_flags(p, Config, f"hyperparameters (agent.Config{rules})")
    everything = argv is None or {"-h", "--help"} & set(argv) or p.parse_known_args(argv)[1]
    sea, charts = (recipe.beyond("sea"), recipe.beyond("charts")) if everything else (None, None)
    if sea:  # beyond the paper: a student copy has it only with its exercise
        add_setting_flags(p, sea.SeaConfig, "dynamic sea (beyond/sea.py: SeaConfig)",
                          sea.SEA_SETTINGS)  # fmt: skip
    if charts:
        p.add_argument_group("many charts, one agent (beyond/charts.py)").add_argument(
            "--train-maps", metavar="SPEC", help="train over many charts: a glob of map files "
            "or KIND:SIDES[:density=LOW-HIGH], e.g. islands:12-24:density=0.10-0.25 (the USV "
            "senses a window of the chart: --obs local); to plan on charts afterwards: "
            "python -m study.evaluate")  # fmt: skip
        add_setting_flags(p, charts.ChartsConfig, "over many charts (ChartsConfig)",
                          charts.CHARTS_SETTINGS)  # fmt: skip
    return p


def given_settings(args):
    """{name: value} of the settings given as flags (a setting's flag has no default, so it is
    in args only if given), and the target if --double or --no-double is given."""
    values = {k: v for k, v in vars(args).items() if k not in RUN_FLAGS}
    return values | ({"double": args.double} if args.double is not None else {})


# ------------------------------------------------------------------------- the run
def trained_on(args):
    """The map a run trains on: --map, or recipe.TRAIN_MAPS + the --train-maps SPEC."""
    spec = getattr(args, "train_maps", None)
    return args.map if spec is None else recipe.TRAIN_MAPS + spec


def build(args, given):
    """The run (study/recipe.Run, new or from --load) and its output directory; ValueError
    (one line) if a flag is bad. With --load the budget is --steps more (none unless given)."""
    if getattr(args, "train_maps", None) is not None and "map" in given:
        raise ValueError("--map: with --train-maps the charts come from SPEC (to plan on one "
                         "chart afterwards: python -m study.evaluate)")  # fmt: skip
    if args.load:
        recipe.refuse(given & recipe.KEPT_BY_LOAD,
                      "a loaded checkpoint keeps its algorithm, settings and seed")  # fmt: skip
    spec = trained_on(args)
    run = recipe.build_run(spec, given_settings(args), args.algo, args.seed, args.steps,
                           per=args.per, preset=args.preset, init_from=args.load)  # fmt: skip
    out = runs.output_dir(args.out, spec, run.agent, args.preset)
    if args.save:
        checkpoint.check_writable(args.save)
    return run, out


def paper_differences(run):
    """{name: {"value": in force, "paper": section III-C's}} of the settings in force (the
    defaults, the map's rules, the flags) that differ from PRESETS["paper"]."""
    in_force = {**dataclasses.asdict(run.env.settings), **dataclasses.asdict(run.agent.config)}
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


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--compare" in argv:  # the comparison parses its own flags
        from study import compare

        return compare.main([a for a in argv if a != "--compare"])
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        run, out = build(args, given_dests(parser, argv))
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")

    # --------------------------------------------------------------------- training
    env, agent, steps = run.env, run.agent, run.steps
    differences = paper_differences(run)
    print(run.line if args.load else f"{run.line}; {unlike_the_paper(differences)}")
    if run.warning:
        print(run.warning, file=sys.stderr)
    snapshots = []  # (env step, greedy route, reached) at every evaluation, for --animate
    on_eval = (lambda *snapshot: snapshots.append(snapshot)) if args.animate else None
    progress = Progress(args.quiet, every_steps=max(1000, steps // 20))
    t0 = time.perf_counter()
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run ends by name
            history, evals, interrupted = train(env, agent, steps, args.eval_every, args.patience,
                                                not args.no_early_stop, progress, on_eval)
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
