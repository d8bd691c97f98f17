"""A small settings sweep: seeds x maps x values of one or more settings, in parallel.

Used to choose the shared settings that replace paper values which do not work
(docs/deviations.md). Each cell reports how many runs end on the BFS-optimal greedy route.

    python experiments/sweep.py --algo dueling --maps 1 2 3 4 --seeds 4 --set lr=1e-4,1e-3 --set collision=stay,end
"""

import argparse
import csv
import itertools
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # tiny matrices: threads only contend
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from loop import converged_at, train
from study.recipe import build_run

SEA_COLUMNS = ("success", "optimal_share", "time_spl", "return", "v_star")  # plan.judge's


def parse_value(text):
    """'3' -> 3, '1e-3' -> 0.001, '128x64' -> (128, 64), 'None', 'True', 'False', else the text."""
    if "x" in text and text.replace("x", "").isdigit():
        return tuple(int(t) for t in text.split("x"))
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"None": None, "True": True, "False": False}.get(text, text)


def parse_setting(items):
    """["lr=1e-3", "double=True"] -> {"lr": 0.001, "double": True}: one value per key (the
    --set of trace scripts); ValueError naming an item without "=". """
    setting = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item}: expected KEY=VALUE")
        setting[key] = parse_value(value)
    return setting


def label(setting):
    """'lr=0.001 gamma=0.9', or 'defaults' for an empty setting."""
    return " ".join(f"{k}={v}" for k, v in setting.items()) or "defaults"


def build(setting, map_spec, algo, seed, steps=None):
    """(env, agent, steps) of one (setting, map, algo, seed): study/recipe.build_run, the map's
    rules filling in what `setting` leaves out (steps None: the map's budget); ValueError or
    TypeError if bad."""
    run = build_run(str(map_spec), setting, algo, seed, steps)
    return run.env, run.agent, run.steps


def run_one(task):
    """Train one (setting, map, algo, seed) and return its outcome."""
    setting, map_spec, algo, seed, steps, patience = task
    env, agent, steps = build(setting, map_spec, algo, seed, steps)
    t0 = time.perf_counter()
    _, evals, _ = train(env, agent, steps, patience=patience, early_stop=True)
    verdict = env.judge(agent)
    optimal, metrics = verdict["optimal"], verdict.get("sea", {})
    wall = time.perf_counter() - t0
    sea = ["" if metrics.get(k) is None else f"{metrics[k]:.4f}" for k in SEA_COLUMNS]
    return setting, map_spec, optimal, converged_at(evals, patience), wall, seed, sea


def write_csv(path, rows):
    """The header and `rows`, one per run, to the file at `path`."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["setting", "map", "algo", "seed", "optimal", "converged_at", "wall_s",
                         *SEA_COLUMNS])  # fmt: skip
        writer.writerows(rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=["dueling", "dqn"], default="dueling")
    p.add_argument("--maps", nargs="+", default=["1", "2", "3", "4"])
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--first-seed", type=int, default=100, help="sweep seeds differ from test seeds")
    p.add_argument("--steps", type=int, help="env steps per run (default: the map's, study/recipe.py)")
    p.add_argument("--patience", type=int, default=8)
    p.add_argument("--obs", help="location encoding, unless --set obs=... (default: the env's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2")
    p.add_argument(
        "--fix", action="append", default=[], metavar="KEY=V", help="a value held for every cell"
    )
    p.add_argument("--jobs", type=int, default=os.cpu_count())
    p.add_argument("--csv", help="also write one row per run to this file")
    args = p.parse_args()
    keys, values = [], []
    for item in args.set:
        key, _, vals = item.partition("=")
        keys.append(key)
        values.append([parse_value(v) for v in vals.split(",")])
    settings = [dict(zip(keys, combo)) for combo in itertools.product(*values)] or [{}]
    if "obs" not in keys and args.obs is not None:
        settings = [{"obs": args.obs, **s} for s in settings]
    fixed = dict(item.partition("=")[::2] for item in args.fix)
    settings = [
        {**{k: parse_value(v) for k, v in fixed.items() if k not in s}, **s} for s in settings
    ]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for setting, map_spec in itertools.product(settings, args.maps):  # bad input before any run
        try:
            build(setting, map_spec, args.algo, args.first_seed, args.steps)
        except (ValueError, TypeError) as e:
            p.exit(2, f"{p.prog}: error: {label(setting)} on map {map_spec}: {e}\n")
    tasks = [
        (s, m, args.algo, seed, args.steps, args.patience)
        for s in settings
        for m in args.maps
        for seed in seeds
    ]
    results, csv_rows = {}, []
    with mp.Pool(args.jobs) as pool:
        for setting, map_spec, optimal, conv, wall, seed, sea in pool.imap_unordered(run_one, tasks):
            results.setdefault(tuple(setting.items()), []).append((map_spec, optimal, conv, wall))
            csv_rows.append(
                [label(setting), map_spec, args.algo, seed, optimal, conv, f"{wall:.2f}", *sea]
            )
            if args.csv:  # each run as it ends: an interrupted sweep keeps the runs it finished
                write_csv(args.csv, csv_rows)
    if args.csv:
        write_csv(args.csv, sorted(csv_rows, key=lambda r: (r[0], r[1], r[3])))
    budget = args.steps or "default"
    print(f"algo {args.algo}, maps {' '.join(args.maps)}, seeds {list(seeds)}, {budget} steps")
    print("setting | optimal at end | per map | median converged step | mean wall s")
    for setting in settings:
        rows = results[tuple(setting.items())]
        per_map = " ".join(f"{m}:{sum(o for mm, o, _, _ in rows if mm == m)}" for m in args.maps)
        convs = [c for _, _, c, _ in rows if c is not None]
        median = f"{np.median(convs):.0f}" if convs else "-"
        print(
            f"{label(setting)} | {sum(o for _, o, _, _ in rows)}/{len(rows)} | {per_map} | {median} | "
            f"{np.mean([w for *_, w in rows]):.1f}"
        )


if __name__ == "__main__":
    main()
