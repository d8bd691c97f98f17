"""The comparison's tables: one row per (map, algorithm) with the paper's numbers beside ours.

table.csv holds the numbers, table.md the same table for reading plus a one-line verdict per map
(the paper's method against DQN, from the one-sided permutation test of stats.py).

    rows, verdicts = build_tables(found, ["dqn", "dueling"], ["1", "2"], budget=30_000)
    write_table(rows, verdicts, Path("results/compare"), 30_000)
"""

import csv
import math
import os

import numpy as np

from study.runs import map_label
from study.stats import bootstrap_ci, permutation_test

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


def conv_steps(summaries):
    """Convergence steps, inf for a run that did not converge within its budget."""
    return [
        math.inf if s["converged_at_step"] is None else s["converged_at_step"] for s in summaries
    ]


def mean_of(values):
    """The mean of the values that are not None (a run with no finished episode has none), or
    nan if there are none."""
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else math.nan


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
                    "mean_episode_steps": mean_of(steps),
                    "mean_episode_ms": 1000 * mean_of(seconds),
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
            if "sea" in runs[0]:  # a dynamic sea: judged against T* from every start phase
                rows[-1]["final_route_optimal"] = sum(s["sea"]["solved"] for s in runs)
                rows[-1]["final_success_mean"] = mean_of([s["sea"]["success"] for s in runs])
                rows[-1]["final_time_spl_mean"] = mean_of([s["sea"]["time_spl"] for s in runs])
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
        if na == nb == 0:
            verdicts[label] = (
                f"map {label}: neither algorithm converged within the budget (0/{len(a)} and "
                f"0/{len(b)} seeds): no claim to test"
            )
            continue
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
    seas = any("final_success_mean" in r for r in rows)
    optimal = "final route optimal (BFS; a sea: solved)" if seas else "final route optimal (BFS)"
    out = [
        f"Budget {budget:,} env steps per run, no early stopping. Convergence step: median over "
        "seeds [95% bootstrap CI]; >budget = not converged. Paper columns: its single runs on "
        "its own maps (Tables I-II, Fig. 9); its time per episode is in seconds, ours in ms.",
        "",
        f"| map | algorithm | converged | convergence step | {optimal} | "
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
        final = f"{r['final_route_optimal']}/{r['seeds']} ({r['bfs_moves']} moves)"
        if "final_success_mean" in r:
            spl = r["final_time_spl_mean"]
            spl = f", time-SPL {spl:.2f}" if not math.isnan(spl) else ""
            final = f"{r['final_route_optimal']}/{r['seeds']} (success {r['final_success_mean']:.0%}{spl})"
        out.append(
            f"| {r['map']} | {r['algo']} | {r['converged']}/{r['seeds']} | {conv} | {final} | "
            f"{r['mean_episode_steps']:.1f} | {r['mean_episode_ms']:.1f} | "
            + " | ".join(paper)
            + " |"
        )
    if verdicts:
        out += ["", *[f"- {v}" for v in verdicts.values()]]
    return "\n".join(out) + "\n"


def write_table(rows, verdicts, out, budget):
    """table.csv and table.md in `out`, each written to a temporary name and then renamed."""
    with open(out / "table.csv.tmp", "w", newline="") as f:
        names = list(dict.fromkeys(k for r in rows for k in r)) or ["map"]  # a sea adds columns
        writer = csv.DictWriter(f, fieldnames=names, restval="")
        writer.writeheader()
        writer.writerows(rows)
    os.replace(out / "table.csv.tmp", out / "table.csv")
    (out / "table.md.tmp").write_text(markdown(rows, verdicts, budget))
    os.replace(out / "table.md.tmp", out / "table.md")
