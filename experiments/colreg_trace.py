"""Trace one run with the rules of the road: is a compliant route never found, or found and lost?

A case under the bar of docs/colreg.md fails in one of three ways: the compliant route is never
found, it is found and lost again (it never holds for loop.PATIENCE evaluations in a row), or it
is found after the budget has ended. This trains one sea with `--rules colreg` as
experiments/colreg_suite.py does (study/recipe.py's settings, early stopping) and prints one
letter per evaluation (every loop.EVAL_EVERY env steps): O = solved (compliant from every start
phase and on time), c = compliant from every start phase but late from some, . = not compliant
from every start phase (a rule broken, a collision, G not reached); then the counts.

    python experiments/colreg_trace.py maps/seas/imazu/18_three_crossing_from_starboard_one_from_ahead.txt --seed 0
    python experiments/colreg_trace.py maps/seas/imazu/18_three_crossing_from_starboard_one_from_ahead.txt --seed 0 --rate constant
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as in sweep.py: the same numbers as its runs

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from loop import EVAL_EVERY, PATIENCE, converged_at, train  # noqa: E402
from study.recipe import build_run  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map", help="a sea file (lane lines)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, help="env steps (default: the map's, study/recipe.py)")
    p.add_argument("--rate", choices=["default", "constant"], default="default",
                   help="constant: the rate held where it starts, not falling to 0")
    p.add_argument("--no-early-stop", action="store_true", help="train the whole budget")
    args = p.parse_args()
    try:
        settings = {"rules": "colreg"}
        if args.rate == "constant":
            settings["lr_end"] = build_run(args.map, settings, "dueling", args.seed).agent.config.lr
        run = build_run(args.map, settings, "dueling", args.seed, steps=args.steps)
    except ValueError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    letters, judge = [], run.env.judge

    def judged(agent):  # the loop's own evaluation, its verdict read as it goes by
        verdict = judge(agent)
        sea = verdict["sea"]
        compliant = sea["success"] == 1.0 and sea["compliant"] == 1.0
        letters.append("O" if verdict["optimal"] else "c" if compliant else ".")
        return verdict

    run.env.judge = judged
    _, evals, _ = train(run.env, run.agent, run.steps, patience=PATIENCE,
                        early_stop=not args.no_early_stop)  # fmt: skip
    print(f"{args.map}, seed {args.seed}, {run.describe()}")
    for i in range(0, len(letters), 80):
        print(f"{(i + 1) * EVAL_EVERY:>7,} {''.join(letters[i:i + 80])}")
    first = next((i for i, x in enumerate(letters) if x != "."), None)
    found = "never" if first is None else f"first at env step {(first + 1) * EVAL_EVERY:,}"
    done = converged_at(evals, PATIENCE)
    print(f"compliant from every start phase at {sum(x != '.' for x in letters)} of "
          f"{len(letters)} evaluations ({found}), solved at {letters.count('O')}; "
          + ("not converged" if done is None else f"converged at env step {done:,}"))  # fmt: skip


if __name__ == "__main__":
    main()
