"""A run's files: its name, its output directory, history.csv and summary.json, its report.

What train.py (one run) and study/compare.py (many runs) share; the run itself is built by
study/recipe.py. Every file is written under a temporary name and then renamed, so an
interrupted run never leaves half a file behind.

    out = make_output_dir(Path(f"results/map{map_label(spec)}-{algo_name(True, True, False)}"))
    write_outputs(out, history, summarize_run("2", run, history, evals, verdict, ...))
"""

import csv
import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

from loop import converged_at
from study.recipe import TRAIN_MAPS


# The columns of history.csv, one row per episode (loop.train's history dicts).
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


def map_label(spec):
    """'3' -> '3'; 'maps/heldout_a.txt' -> 'heldout_a'; many charts -> 'charts' (for file and
    directory names)."""
    spec = str(spec)
    if spec.startswith(TRAIN_MAPS):
        return "charts"
    return spec if spec.isdigit() else Path(spec).stem


def algo_name(dueling, prioritized, double):
    """'dueling' (with PER) and 'dqn' (uniform) are the paper's two; other cells get suffixes."""
    name = "dueling" if dueling else "dqn"
    if prioritized != dueling:
        name += "+per" if prioritized else "+uniform"
    return name + ("+double" if double else "")


def output_dir(out, spec, agent, preset=None):
    """The directory `out`, or results/map<label>-<algo>[-<preset>]-seed<S>/ (a preset's run never
    overwrites another's), made (make_output_dir)."""
    name = algo_name(agent.dueling, agent.prioritized, agent.double)
    name += f"-{preset}" if preset else ""
    return make_output_dir(Path(out or f"results/map{map_label(spec)}-{name}-seed{agent.seed}"))


def make_output_dir(out):
    """Create the directory `out` (with parents); ValueError naming the problem if it cannot be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"cannot create output directory {out} ({e.strerror or e})") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"output directory {out} is not writable")
    return out


def summarize_run(spec, run, history, evals, verdict, wall_seconds, patience):
    """The summary.json of one run (study/recipe.Run; the keys other tools read).

    spec: the map as given, or TRAIN_MAPS + a SPEC (then "map" is the SPEC and the env settings
    are those in force: obs local, the window, the shaping). Every env setting is a key, as
    given (max_steps none: the env's default or the map's);
    episode_length is the one in force, config every hyperparameter as the agent trained with
    it, map_changes what the map changed and why (this_map: the line train.py prints). verdict:
    env.judge's of the final greedy policy; what it holds beyond the route (a sea's metrics,
    key "sea") is recorded as it is."""
    env, agent = run.env, run.agent
    route, reached = verdict["route"], verdict["reached"]
    charts = str(spec).startswith(TRAIN_MAPS)  # many charts: the SPEC, and the env in force
    summary = {
        "map": str(spec)[len(TRAIN_MAPS) :] if charts else int(spec) if str(spec).isdigit()
        else str(spec),
        "algo": algo_name(agent.dueling, agent.prioritized, agent.double),
        "seed": agent.seed,
        "env_kind": env.kind,
        **(env.settings.as_dict() if charts else run.env_settings),
        "episode_length": env.max_steps,
        "config": dataclasses.asdict(agent.config),  # json writes its tuples as lists
        "map_changes": run.record(),
        "this_map": run.describe(),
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
    summary.update({k: v for k, v in verdict.items() if k not in ("optimal", "route", "reached")})
    return summary


def write_outputs(out, history, summary):
    """history.csv and summary.json, each written to a temporary name and then renamed; returns
    their paths."""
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
    return [out / "history.csv", out / "summary.json"]


def report(env, summary, route, written):
    """What train.py prints at the end of a run: the route on the map and what it achieved
    (the numbers from summarize_run's summary)."""
    moves = plural(len(route) - 1, "move")
    if not summary["reached_goal"]:
        moves = f"goal not reached ({moves}, then stuck)"
    conv, steps = summary["converged_at_step"], summary["env_steps"]
    if conv is not None:
        converged = f"converged at env step {conv}"
    else:
        converged = f"not converged within {steps} env steps"
    if "sea" in summary:
        result = sea_report(summary["sea"], moves)
    else:
        result = f"greedy route: {moves}; BFS optimum: {summary['optimal_path_length']} moves"
    return "\n".join(
        [
            env.render(route),
            result,
            converged,
            f"{steps} env steps, {plural(summary['episodes'], 'episode')}, "
            f"{summary['wall_seconds']:.1f} s",
            "wrote " + ", ".join(str(p) for p in written),
        ]
    )


def sea_report(m, moves):
    """The lines of a dynamic sea's result: the metrics of plan.judge, T* of the printed route's
    start phase, and the verdict with the bar it was judged by."""
    rollouts = "" if not m["stochastic"] else f" ({m['phases']} phases x 50 rollouts)"
    phase, t_star = m["start_phases"][0], m["t_star"][0]
    star = "T*_COLREG" if "rules" in m else "T*"
    best = f"{star} {t_star} from this phase" if t_star is not None else "chance decides: no T*"
    left = m.get("left_out", {})
    judged = (f"{m['phases']} of {m['phases'] + len(left)} start phases judged; " + "; ".join(
        f"phase {p}: {why}" for p, why in left.items()) + "\n") if left else ""  # fmt: skip
    line = (f"{judged}from S at {plural(m['phases'], 'start phase')}{rollouts}: success "
            f"{m['success']:.0%}, vessel collisions {m['vessel_collision']:.0%}, land collisions "
            f"{m['land_collision']:.0%}, timeouts {m['timeout']:.0%}")  # fmt: skip
    if m["time_spl"] is not None:
        line += f"; T = {star} at {m['optimal_share']:.0%} of phases, time-SPL {m['time_spl']:.3f}"
    line += f"; return {m['return']:.2f} against V* {m['v_star']:.2f}"
    if m["stochastic"]:
        line += (f" (the optimal policy on the same draws: success {m['optimal_success']:.0%}, "
                 f"return {m['optimal_return']:.2f})")  # fmt: skip
    if "rules" in m:  # the rules of the road: violations, and what compliance costs
        broken = {rule: sum(v[rule] for v in m["violations"]) for rule in m["violations"][0]}
        words = ", ".join(f"Rule {rule} {n}" for rule, n in broken.items())
        over = "rollouts" if m["stochastic"] else "start phases"
        line += f"\nrules of the road: compliant from {m['compliant']:.0%} of the {over} "
        line += f"(violations: {words}); " + compliance_cost(m)
        near = [c for c in m["closest"] if c is not None]
        line += (f"\nclosest approach to a vessel: {min(near)} cells (the safe distance "
                 f"{m['safe']})" if near else "\nclosest approach: no vessel came near")
    verdict = f"{'solved' if m['solved'] else 'not solved'} (the bar: {m['bar']})"
    return f"greedy route from S in start phase {phase}: {moves} ({best})\n{line}\n{verdict}"


def compliance_cost(m):
    """What keeping the rules costs, from a sea's metrics: T*_COLREG against T* (mean over the
    start phases, and how many phases it costs a step in)."""
    pairs = [(c, f) for c, f in zip(m["t_star"], m["t_star_free"]) if c is not None and f is not None]
    if not pairs:
        return "chance decides: no T*"
    colreg, free = np.array(pairs).T
    return (f"T*_COLREG {colreg.mean():.2f} against T* {free.mean():.2f} steps (mean over the "
            f"phases; longer from {int((colreg > free).sum())} of {len(pairs)})")


def plural(n, noun):
    """'1 move', '2 moves', '2 processes'."""
    if n == 1:
        return f"{n} {noun}"
    return f"{n} {noun}es" if noun.endswith(("s", "x")) else f"{n} {noun}s"


def is_complete(run_dir):
    """Whether a run directory holds both of its files (a run appears whole or not at all)."""
    return (run_dir / "summary.json").is_file() and (run_dir / "history.csv").is_file()


def read_history(run_dir):
    """history.csv as a dict of arrays: floats (empty cells -> nan), reached_goal as bools."""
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
