"""Trace one run on a dynamic sea: how close is the learned Q to the exact Q*, as it trains?

A sea's run can succeed from every start phase and still be late at most of them (docs/results.md,
"The dynamic sea"). This trains with the defaults (or `--set key=value`, as in sweep.py) for the
whole budget and, every --every env steps, prints plan.judge's verdict beside the network's
error against plan.Reference's exact Q* over every viable (cell, phase) state: the mean |V - V*|,
and the share of states whose greedy action is optimal under Q*. Along a route of T steps an
error at a share e of the states shows at about 1 - (1 - e)^T of the start phases.

    python experiments/sea_trace.py maps/seas/tuning/maze_15_traffic_seed100.txt --seed 100 --set hidden=128x128
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as in sweep.py: the same numbers as its runs

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from beyond import plan
from loop import train
from sweep import build, parse_setting  # (experiments/ is on the path)


def q_error(sea, agent):
    """(mean |V - V*|, share of viable states whose greedy action is optimal under Q*)."""
    ref = sea.reference()
    _, Q = ref.value_iteration(agent.config.gamma)
    states = np.flatnonzero(ref.viable)
    q_star = Q[states]  # (n, A)
    q = agent.q_values(sea._state_obs.reshape(-1, sea.obs_dim)[states])  # (n, A)
    v_star = q_star.max(axis=1)
    greedy = q_star[np.arange(len(states)), q.argmax(axis=1)]
    v_error = float(np.abs(q.max(axis=1) - v_star).mean())
    return v_error, float((greedy >= v_star - 1e-9).mean())


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="a sea file (lane or current lines)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--algo", choices=["dueling", "dqn"], default="dueling")
    p.add_argument("--steps", type=int, help="env steps (default: the map's, study/recipe.py)")
    p.add_argument("--every", type=int, default=5000, help="env steps between lines")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a setting, as in sweep.py (repeatable)")  # fmt: skip
    args = p.parse_args()
    try:
        env, agent, steps = build(parse_setting(args.set), args.map, args.algo, args.seed, args.steps)
        if env.kind != "sea":
            raise ValueError(f"{args.map} is a static map (no lane or current lines): "
                             "use experiments/trace.py")  # fmt: skip
    except (ValueError, TypeError) as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    ref = env.reference()
    t_star = sorted({int(t) for t in ref.t_star_from_s[ref.s_phases] if np.isfinite(t)})
    print(f"{args.map}, {args.algo}, seed {args.seed}, {steps:,} env steps, T* from S: {t_star}")
    print(" env step | success | T = T* | time-SPL | |V - V*| | greedy optimal at")

    def on_eval(step, route, reached):
        if step % args.every:
            return
        m = plan.judge(env, agent)
        v_error, share = q_error(env, agent)
        spl = "-" if m["time_spl"] is None else f"{m['time_spl']:.3f}"
        t_ok = "-" if m["optimal_share"] is None else f"{m['optimal_share']:.2f}"
        print(f"{step:>9,} | {m['success']:7.2f} | {t_ok:>6} | {spl:>8} | {v_error:8.3f} | "
              f"{share:.3f} of the states", flush=True)  # fmt: skip

    train(env, agent, steps, early_stop=False, on_eval=on_eval)


if __name__ == "__main__":
    main()
