"""The paper's comparison (section IV, Tables I-II, Figs. 6-9) over many seeds, with statistics.

    python train.py --compare                       # DQN vs the paper's method, 4 maps x 10 seeds
    python train.py --compare --ablation --seeds 5  # + the other cells of dueling x PER, + double

Every run trains a fixed budget of env steps without early stopping, so both algorithms get the
same training; the greedy route is still evaluated every 250 steps to find the convergence step
(the first evaluation of the final unbroken run of >= 8 optimal evaluations, loop.converged_at).
The algorithms share every hyperparameter except the two that define them (the network head and
the replay), the paper's "control variable method" (section III-C).

Each finished run lands at once in OUT/runs/<variant>_map<M>_seed<S>/ (history.csv,
summary.json; written under a temporary name, then renamed), so a rerun of the same command skips
it. The tables and figures are rebuilt from whatever runs are complete.
"""

import json
import math
import multiprocessing as mp
import os
import shutil
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from agent import Config, DQNAgent
from loop import converged_at, greedy_route, train
from train import load_env, make_output_dir, map_label, summarize_run, write_outputs

# name -> (dueling, prioritized, double). The names are train.algo_name's.
VARIANTS = {
    "dqn": (False, False, False),  # the paper's baseline (Table II)
    "dueling": (True, True, False),  # the paper's method (Table I)
    "dqn+per": (False, True, False),  # ablation: prioritized replay alone
    "dueling+uniform": (True, False, False),  # ablation: dueling head alone
    "dueling+double": (True, True, True),  # ablation: the paper's method with a double target
}
PAPER_VARIANTS = ["dqn", "dueling"]
COMPARE_STEPS = 30_000  # fixed budget per run; the paper reports convergence by 12k-27k steps
EVAL_EVERY, PATIENCE = 250, 8

# The paper's single-run numbers, maps 1-4 (section IV; Tables I and II, Fig. 9). Its maps are
# not ours (its Fig. 6 is not in the text), so they stand beside ours for reference only.
PAPER = {
    "dueling": {
        "steps": [111.3, 102.4, 170.4, 116.1],
        "seconds": [13.3, 15.2, 25.5, 18.3],
        "converged": [12_000, 13_000, 14_000, 15_000],
    },
    "dqn": {
        "steps": [175.3, 162.8, 196.2, 178.1],
        "seconds": [29.1, 27.2, 32.3, 29.8],
        "converged": [13_000, 14_000, 17_000, 27_000],
    },
}


# ------------------------------------------------------------------------- statistics
def bootstrap_ci(values, statistic=np.median, n_boot=10_000, level=0.95, seed=0):
    """Percentile bootstrap confidence interval of `statistic` over `values` (seeded).

    Values may be inf (a run that did not converge): the median stays defined, and a bound
    that is inf says the data cannot rule out "not within the budget".
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    resamples = x[rng.integers(0, x.size, size=(n_boot, x.size))]  # (n_boot, n)
    stats = statistic(resamples, axis=1)
    stats = np.sort(stats)
    tail = (1 - level) / 2  # percentiles by rank, so that inf bounds stay inf (no interpolation)
    low = stats[int(np.floor(tail * n_boot))]
    high = stats[int(np.ceil((1 - tail) * n_boot)) - 1]
    return float(low), float(high)


def average_ranks(x):
    """Ranks 1..n of x, ties sharing their average rank (inf ties with inf)."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(1, x.size + 1)
    for value in np.unique(x):  # a handful of distinct values: a loop over ties is fine
        tie = x == value
        ranks[tie] = ranks[tie].mean()
    return ranks


def permutation_test(faster, slower, n_perm=20_000, seed=0):
    """One-sided p-value that `faster` tends to be smaller than `slower` (e.g. convergence steps).

    The statistic is the difference of mean ranks (slower minus faster), i.e. the Mann-Whitney
    U statistic up to a constant, so runs that never converged (inf) enter as the largest
    values. p = (1 + #permutations with a statistic >= the observed) / (1 + n_perm).
    """
    a, b = np.asarray(faster, np.float64), np.asarray(slower, np.float64)
    if a.size == 0 or b.size == 0:
        return math.nan
    ranks = average_ranks(np.concatenate([a, b]))
    observed = ranks[a.size :].mean() - ranks[: a.size].mean()
    rng = np.random.default_rng(seed)
    perms = rng.permuted(np.tile(ranks, (n_perm, 1)), axis=1)  # (n_perm, n) shuffled labels
    stats = perms[:, a.size :].mean(axis=1) - perms[:, : a.size].mean(axis=1)
    return float((1 + np.sum(stats >= observed - 1e-12)) / (1 + n_perm))


# ------------------------------------------------------------------------- runs
def run_name(variant, spec, seed):
    return f"{variant}_map{map_label(spec)}_seed{seed}"


def run_one(task):
    """Train one (variant, map, seed) for the whole budget; write its files; return a status."""
    variant, spec, seed, steps, runs_dir = task
    final = Path(runs_dir) / run_name(variant, spec, seed)
    try:
        env = load_env(str(spec))
        dueling, prioritized, double = VARIANTS[variant]
        agent = DQNAgent(
            env.obs_dim,
            env.n_actions,
            Config(),
            dueling=dueling,
            prioritized=prioritized,
            double=double,
            seed=seed,
        )
        t0 = time.perf_counter()
        with np.errstate(over="ignore", invalid="ignore"):
            history, evals, _ = train(env, agent, steps, EVAL_EVERY, PATIENCE, early_stop=False)
        route, reached = greedy_route(env, agent)
        summary = summarize_run(
            spec,
            seed,
            env,
            agent,
            history,
            evals,
            route,
            reached,
            time.perf_counter() - t0,
            PATIENCE,
        )
        summary["route"] = [list(map(int, cell)) for cell in route]
        tmp = final.with_name(f".{final.name}.tmp{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        write_outputs(tmp, history, summary)
        shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)  # the run appears complete or not at all
        return final.name, None
    except Exception as e:  # reported by name; the other runs go on
        last = traceback.format_exception_only(type(e), e)[-1].strip()
        return final.name, last


def is_complete(run_dir):
    return (run_dir / "summary.json").is_file() and (run_dir / "history.csv").is_file()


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


# ------------------------------------------------------------------------- tables
def read_history(run_dir):
    """history.csv as a dict of float arrays (empty cells -> nan)."""
    lines = (run_dir / "history.csv").read_text().splitlines()
    header, rows = lines[0].split(","), [line.split(",") for line in lines[1:]]
    cols = {}
    for i, key in enumerate(header):
        values = [r[i] for r in rows]
        if key == "reached_goal":
            cols[key] = np.array([v == "True" for v in values])
        else:
            cols[key] = np.array([float(v) if v else math.nan for v in values])
    return cols


def collect(runs_dir, variants, specs, seeds):
    """{(variant, map label): [summary, ...]} over the complete runs asked for."""
    found = {}
    for variant in variants:
        for spec in specs:
            for seed in seeds:
                d = Path(runs_dir) / run_name(variant, spec, seed)
                if is_complete(d):
                    s = json.loads((d / "summary.json").read_text())
                    s["dir"] = d
                    found.setdefault((variant, map_label(spec)), []).append(s)
    return found


def conv_steps(summaries):
    """Convergence steps, inf for a run that did not converge within its budget."""
    return [
        math.inf if s["converged_at_step"] is None else s["converged_at_step"] for s in summaries
    ]


def _fmt_step(x, budget):
    return f">{budget / 1000:g}k" if not math.isfinite(x) else f"{x / 1000:.1f}k"


def build_tables(found, variants, specs, budget):
    """Rows of table.csv and the markdown table with the verdicts (both reproducible)."""
    rows = []
    for spec in specs:
        label = map_label(spec)
        for variant in variants:
            runs = found.get((variant, label), [])
            if not runs:
                continue
            conv = conv_steps(runs)
            lo, hi = bootstrap_ci(conv)
            steps = [s["mean_episode_steps"] for s in runs]
            seconds = [s["mean_episode_seconds"] for s in runs]
            greedy = [s["greedy_path_length"] for s in runs]
            paper = PAPER.get(variant) if label in ("1", "2", "3", "4") else None
            k = int(label) - 1 if paper else None
            rows.append(
                {
                    "map": label,
                    "algo": variant,
                    "seeds": len(runs),
                    "converged": sum(math.isfinite(c) for c in conv),
                    "converged_at_median": float(np.median(conv)),
                    "converged_at_ci_low": lo,
                    "converged_at_ci_high": hi,
                    "mean_episode_steps": float(np.mean(steps)),
                    "mean_episode_ms": 1000 * float(np.mean(seconds)),
                    "final_route_optimal": sum(
                        g == s["optimal_path_length"] for g, s in zip(greedy, runs)
                    ),
                    "final_route_median_moves": (
                        float(np.median([g for g in greedy if g is not None]))
                        if any(g is not None for g in greedy)
                        else math.nan
                    ),
                    "bfs_moves": runs[0]["optimal_path_length"],
                    "paper_episode_steps": paper["steps"][k] if paper else math.nan,
                    "paper_episode_seconds": paper["seconds"][k] if paper else math.nan,
                    "paper_converged_at": paper["converged"][k] if paper else math.nan,
                }
            )
    verdicts = {}
    for spec in specs:
        label = map_label(spec)
        ours, base = found.get(("dueling", label)), found.get(("dqn", label))
        if not ours or not base:
            continue
        a, b = conv_steps(ours), conv_steps(base)
        p = permutation_test(a, b)
        ma, mb = np.median(a), np.median(b)
        na, nb = sum(map(math.isfinite, a)), sum(map(math.isfinite, b))
        if p < 0.05:
            word = "faster than DQN"
        elif permutation_test(b, a) < 0.05:  # the one-sided test the other way round
            word = "slower than DQN"
        else:
            word = "neither clearly faster nor slower than DQN"
        verdicts[label] = (
            f"map {label}: the paper's method converged {word} (one-sided permutation test on "
            f"the convergence steps, p = {p:.3f}; converged within the budget in {na}/{len(a)} "
            f"vs {nb}/{len(b)} seeds; median {_fmt_step(ma, budget)} vs {_fmt_step(mb, budget)})"
        )
    return rows, verdicts


def markdown(rows, verdicts, budget):
    out = [
        f"Budget {budget:,} env steps per run, no early stopping. Convergence step: median over "
        "seeds [95% bootstrap CI]; >budget = not converged. Paper columns: its single runs on "
        "its own maps (Tables I-II, Fig. 9); its time per episode is in seconds, ours in ms.",
        "",
        "| map | algorithm | converged | convergence step | final route optimal (BFS) | "
        "mean steps / episode | mean ms / episode | paper: steps / episode | paper: s / episode "
        "| paper: converged at |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        conv = (
            f"{_fmt_step(r['converged_at_median'], budget)} "
            f"[{_fmt_step(r['converged_at_ci_low'], budget)}, "
            f"{_fmt_step(r['converged_at_ci_high'], budget)}]"
        )
        paper = (
            ["-"] * 3
            if math.isnan(r["paper_episode_steps"])
            else [
                f"{r['paper_episode_steps']:.1f}",
                f"{r['paper_episode_seconds']:.1f}",
                f"{r['paper_converged_at'] / 1000:.0f}k",
            ]
        )
        out.append(
            f"| {r['map']} | {r['algo']} | {r['converged']}/{r['seeds']} | {conv} | "
            f"{r['final_route_optimal']}/{r['seeds']} ({r['bfs_moves']} moves) | "
            f"{r['mean_episode_steps']:.1f} | {r['mean_episode_ms']:.1f} | "
            + " | ".join(paper)
            + " |"
        )
    if verdicts:
        out += ["", *[f"- {v}" for v in verdicts.values()]]
    return "\n".join(out) + "\n"


def write_table(rows, verdicts, out, budget):
    import csv

    with open(out / "table.csv.tmp", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["map"])
        writer.writeheader()
        writer.writerows(rows)
    os.replace(out / "table.csv.tmp", out / "table.csv")
    (out / "table.md.tmp").write_text(markdown(rows, verdicts, budget))
    os.replace(out / "table.md.tmp", out / "table.md")


# ------------------------------------------------------------------------- main
def check_args(args):
    """Validate the --compare flags; ValueError (one line) on bad input, before any run starts."""
    variants = list(VARIANTS) if args.ablation else PAPER_VARIANTS
    budget = args.steps if args.steps is not None else COMPARE_STEPS
    out = Path(args.out or "results/compare")
    envs = {map_label(spec): load_env(str(spec)) for spec in args.maps}
    make_output_dir(out / "runs")
    budget_file = out / "budget.json"
    if budget_file.exists() and json.loads(budget_file.read_text())["steps"] != budget:
        raise ValueError(f"{out} holds runs of another budget; use another --out or delete it")
    budget_file.write_text(json.dumps({"steps": budget}) + "\n")
    return variants, envs, budget, out


def main(args, variants, envs, budget, out):
    """The --compare command of train.py (after check_args). Returns the exit status."""
    specs, seeds, runs_dir = args.maps, range(args.seeds), out / "runs"
    tasks = [
        (v, spec, seed, budget, str(runs_dir))
        for v in variants
        for spec in specs
        for seed in seeds
        if not is_complete(runs_dir / run_name(v, spec, seed))
    ]
    total = len(variants) * len(specs) * len(seeds)
    print(
        f"{total} runs ({len(variants)} algorithms x {len(specs)} maps x {len(seeds)} seeds), "
        f"{budget:,} env steps each; {total - len(tasks)} already complete, {len(tasks)} to run "
        f"on {args.jobs} worker processes",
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
        import plots

        written += plots.comparison_figures(found, envs, variants, out, budget)
    print(markdown(rows, verdicts, budget))
    n_done = sum(len(v) for v in found.values())
    print(
        f"{n_done}/{total} runs complete; this invocation ran {ran} "
        f"in {_clock(wall)} on {args.jobs} processes"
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
