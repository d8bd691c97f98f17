"""The paper's comparison (section IV, Tables I-II, Figs. 6-9) over many seeds, with statistics.

    python train.py --compare                       # DQN vs the paper's method, 4 maps x 10 seeds
    python train.py --compare --ablation --seeds 5  # + the other cells of dueling x PER, + double

Every run trains a fixed budget of env steps without early stopping, so both algorithms get the
same training; the greedy route is still evaluated every --eval-every steps to find the
convergence step (the first evaluation of the final unbroken run of >= --patience optimal
evaluations, loop.converged_at). The algorithms share every setting except the two that define
them (the network head and the replay), the paper's "control variable method" (section III-C).
Its flags are its own (`python train.py --compare --help`): every Config and env setting,
--preset, --steps, --out, --eval-every, --patience, --quiet, and the comparison's --maps,
--seeds, --jobs, --ablation.

Each finished run lands at once in OUT/runs/<variant>_map<M>_seed<S>/ (history.csv,
summary.json; written under a temporary name, then renamed), so a rerun of the same command skips
it. The tables and figures are rebuilt from whatever runs are complete.
"""

import argparse
import json
import multiprocessing as mp
import os
import shutil
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from agent import Config
from env import EnvConfig
from loop import EVAL_EVERY, PATIENCE, train
from study.cli import Parser, add_setting_flags, count
from study.recipe import CONFIG_KEYS, PRESETS, beyond, beyond_measured, build_run, load_env
from study.runs import (
    is_complete,
    make_output_dir,
    map_label,
    plural,
    read_history,
    summarize_run,
    write_outputs,
)
from study.tables import build_tables, markdown, write_table

# name -> (algo, prioritized, double) for study/recipe.build_run; None: the algorithm's replay,
# or the map's target (study/recipe.py). The names are runs.algo_name's.
VARIANTS = {
    "dqn": ("dqn", None, None),  # the paper's baseline (Table II)
    "dueling": ("dueling", None, None),  # the paper's method (Table I)
    "dqn+per": ("dqn", True, None),  # ablation: prioritized replay alone
    "dueling+uniform": ("dueling", False, None),  # ablation: dueling head alone
    "dueling+double": ("dueling", None, True),  # ablation: the paper's method, a double target
}
PAPER_VARIANTS = ["dqn", "dueling"]
COMPARE_STEPS = 15_000  # fixed budget per run, the same for every variant (docs/deviations.md)

# ------------------------------------------------------------------------- runs
def run_name(variant, spec, seed):
    return f"{variant}_map{map_label(spec)}_seed{seed}"


def run_one(task):
    """Train one (variant, map, seed) for the whole budget; write its files; return a status."""
    variant, spec, seed, setting, runs_dir = task
    final = Path(runs_dir) / run_name(variant, spec, seed)
    steps, eval_every, patience = setting["steps"], setting["eval_every"], setting["patience"]
    try:
        algo, prioritized, double = VARIANTS[variant]
        given = {**setting["env"], **setting["config"]}
        given.update({} if double is None else {"double": double})
        run = build_run(str(spec), given, algo, seed, steps, per=prioritized)
        t0 = time.perf_counter()
        with np.errstate(over="ignore", invalid="ignore"):
            history, evals, _ = train(run.env, run.agent, steps, eval_every, patience,
                                      early_stop=False)  # fmt: skip
        verdict = run.env.judge(run.agent)
        wall = time.perf_counter() - t0
        summary = summarize_run(spec, run, history, evals, verdict, wall, patience)
        summary["route"] = [list(map(int, cell)) for cell in verdict["route"]]
        tmp = final.with_name(f".{final.name}.tmp{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        write_outputs(tmp, history, summary)
        shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)  # the run appears complete or not at all
        return final.name, None
    except Exception as e:  # reported by name; the other runs go on
        last = traceback.format_exception_only(type(e), e)[-1].strip()
        return final.name, last


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def _clock(seconds):
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}m{s:02d}s"


def run_all(tasks, jobs, runner=run_one, quiet=False):
    """Run tasks in `jobs` worker processes; returns (failures, interrupted, runs finished).

    failures: list of (run name, error line). On Ctrl-C the workers stop, finished runs stay.
    """
    failures, done, interrupted = [], 0, False
    t0 = time.perf_counter()
    pool = mp.Pool(jobs, initializer=_ignore_sigint)
    try:
        for name, error in pool.imap_unordered(runner, tasks):
            done += 1
            if error is not None:
                failures.append((name, error))
                print(f"run {name} failed: {error}", file=sys.stderr)
            if not quiet:
                elapsed = time.perf_counter() - t0
                left = elapsed / done * (len(tasks) - done)
                print(
                    f"runs {done}/{len(tasks)} done, {_clock(elapsed)} elapsed, "
                    f"about {_clock(left)} left",
                    file=sys.stderr,
                    flush=True,
                )
        pool.close()
    except KeyboardInterrupt:
        interrupted = True
        pool.terminate()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
    return failures, interrupted, done - len(failures)


def collect(runs_dir, variants, specs, seeds):
    """{(variant, map label): [summary, ...]} over the complete runs asked for; each summary
    carries its run's history (runs.read_history) under "history"."""
    found = {}
    for variant in variants:
        for spec in specs:
            for seed in seeds:
                d = Path(runs_dir) / run_name(variant, spec, seed)
                if is_complete(d):
                    s = json.loads((d / "summary.json").read_text())
                    s["history"] = read_history(d)
                    found.setdefault((variant, map_label(spec)), []).append(s)
    return found


# ------------------------------------------------------------------------- main
def build_parser():
    """The comparison's flags: its own, and every setting's (a sea's when beyond/sea.py is here)."""
    p = Parser(prog="python train.py --compare", description=__doc__.splitlines()[0])
    add = p.add_argument
    add("--maps", nargs="+", default=["1", "2", "3", "4"], help="maps (default 1-4)")
    add("--seeds", type=count, default=10, help="seeds 0..K-1 (default 10)")
    add("--jobs", type=count, default=os.cpu_count() or 1, help="worker processes")
    add("--ablation", action="store_true", help="add dqn+per, dueling+uniform, +double")
    add("--preset", choices=sorted(PRESETS), help="named settings; flags beside it override them")
    add("--steps", type=count, help=f"env steps of every run (default {COMPARE_STEPS:,})")
    add("--out", help="output directory (default results/compare/)")
    add("--eval-every", type=count, default=EVAL_EVERY, help="env steps between greedy evaluations")
    add("--patience", type=count, default=PATIENCE, help="optimal evaluations in a row that "
        "mark convergence")  # fmt: skip
    add("--quiet", action="store_true", help="no progress lines")
    add_setting_flags(p, EnvConfig, "env settings (env.EnvConfig), shared by every run")
    sea = beyond("sea")
    if sea:  # a sea among --maps
        add_setting_flags(p, sea.SeaConfig, "dynamic sea (beyond/sea.py: SeaConfig)",
                          sea.SEA_SETTINGS)  # fmt: skip
    add_setting_flags(p, Config, "hyperparameters (agent.Config), shared by every run")
    return p


def main(argv=None):
    """`python train.py --compare [flags]`. Returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    own = {a.dest for a in parser._actions if a.default is not argparse.SUPPRESS}
    flags = {k: v for k, v in vars(args).items() if k not in own}
    try:
        plan = check_args(args, {**PRESETS.get(args.preset, {}), **flags})
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog}: error: {e}\n")
    return compare(args, *plan)


def check_args(args, settings):
    """Validate a comparison before any run starts; ValueError (one line) on bad input.

    settings: {name: value} of the settings given (the preset's under the flags'), which every run of every variant shares;
    the map's rules fill in the others (study/recipe.py).
    Returns (variants, envs, out, setting) for main; `setting` is everything that changes a
    run, and OUT/setting.json holds it so that a rerun resumes only the same setting.
    """
    variants = list(VARIANTS) if args.ablation else PAPER_VARIANTS
    out = Path(args.out or "results/compare" + (f"-{args.preset}" if args.preset else ""))
    env_settings = {k: v for k, v in settings.items() if k not in CONFIG_KEYS}
    config = {k: v for k, v in settings.items() if k in CONFIG_KEYS}
    envs = {map_label(spec): load_env(str(spec), **env_settings) for spec in args.maps}
    for label, env in envs.items():
        warning = beyond_measured(env)
        if warning:
            print(f"map {label}: {warning}", file=sys.stderr)
    make_output_dir(out / "runs")
    setting = {
        "steps": args.steps if args.steps is not None else COMPARE_STEPS,
        "eval_every": args.eval_every,
        "patience": args.patience,
        "env": env_settings,
        "config": json.loads(json.dumps(config)),  # the given ones; tuples as JSON lists
    }
    setting_file = out / "setting.json"
    if (out / "budget.json").exists() and not setting_file.exists():
        raise ValueError(f"{out} holds runs of an older version (budget.json); use another --out")
    if setting_file.exists():
        held = json.loads(setting_file.read_text())
        if held != setting:
            changed = [k for k in ("steps", "eval_every", "patience") if held.get(k) != setting[k]]
            for part in ("env", "config"):
                now, then = setting[part], held.get(part, {})
                changed += [f"{part}.{k}" for k in sorted(set(now) | set(then))
                            if now.get(k) != then.get(k)]  # fmt: skip
            raise ValueError(
                f"{out} holds runs of another setting ({', '.join(changed)} differ); "
                "use another --out or delete it"
            )
    setting_file.write_text(json.dumps(setting) + "\n")
    return variants, envs, out, setting


def compare(args, variants, envs, out, setting):
    """Every run of the comparison not yet complete, then its tables and figures (after
    check_args). Returns the exit status."""
    specs, seeds, runs_dir, budget = args.maps, range(args.seeds), out / "runs", setting["steps"]
    tasks = [
        (v, spec, seed, setting, str(runs_dir))
        for v in variants
        for spec in specs
        for seed in seeds
        if not is_complete(runs_dir / run_name(v, spec, seed))
    ]
    total = len(variants) * len(specs) * len(seeds)
    print(
        f"{plural(total, 'run')} ({plural(len(variants), 'algorithm')} x "
        f"{plural(len(specs), 'map')} x {plural(len(seeds), 'seed')}), {budget:,} env steps "
        f"each; {total - len(tasks)} already complete, {len(tasks)} to run on "
        f"{plural(args.jobs, 'worker process')}",
        file=sys.stderr,
    )
    t0 = time.perf_counter()
    failures, interrupted, ran = (
        run_all(tasks, args.jobs, quiet=args.quiet) if tasks else ([], False, 0)
    )
    wall = time.perf_counter() - t0

    found = collect(runs_dir, variants, specs, seeds)
    rows, verdicts = build_tables(found, variants, specs, budget)
    write_table(rows, verdicts, out, budget)
    written = [out / "table.md", out / "table.csv"]
    if found:
        from study.figures import comparison_figures  # matplotlib only when there is something

        written += comparison_figures(found, envs, variants, out, budget)
    print(markdown(rows, verdicts, budget))
    n_done = sum(len(v) for v in found.values())
    print(
        f"{n_done}/{total} runs complete; this invocation ran {ran} "
        f"in {_clock(wall)} on {plural(args.jobs, 'process')}"
    )
    print("wrote " + ", ".join(str(p) for p in written))
    if failures:
        print(
            f"{len(failures)} run(s) failed: " + "; ".join(f"{n}: {e}" for n, e in failures),
            file=sys.stderr,
        )
    if interrupted:
        print(
            "interrupted: finished runs are kept; rerun the same command to resume", file=sys.stderr
        )
        return 130
    return 1 if failures else 0
