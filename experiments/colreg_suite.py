"""The rules of the road learned: every sea of a suite trained with --rules colreg, per seed, and
its table (compliant, on time against T*_COLREG, violations by rule).

    python experiments/colreg_suite.py --csv results/imazu.csv             # the Imazu suite, 10 seeds
    python experiments/colreg_suite.py --maps maps/seas/encounters/*.txt --csv results/held_out.csv
    python experiments/colreg_suite.py --table results/imazu.csv           # the table again
    python experiments/colreg_suite.py --costs --safe 2                    # what each rule costs
    python experiments/colreg_suite.py --suite-table                       # against Imazu's table

Each run is what `python train.py --map M --rules colreg --seed S` trains (study/recipe.py's
settings, early stopping as train.py), judged by Sea.judge from S at every start phase. A seed is
compliant on a case when its greedy policy reaches G from every start phase with no collision
and no rule broken, and on time when it is also solved (time-SPL >= 0.95 against T*_COLREG, and
T = T*_COLREG from at least 80% of the phases). The greedy route from every judged start phase
is judged again by the tests' two judges of whole routes, which share no code with the Sea's
rules: the Seaman (tests/rules.py, the rules' words in a geometry of its own) and the Lookout
(tests/motion.py, relative motion in the published frame); the columns seaman_phases and
lookout_phases name the start phases where each finds a rule broken, and optimum_phases those of
lookout_phases where the route is the exact optimum's own (greedy on Q*_COLREG, ties to the
first action), which the Lookout flags too (tests/test_colreg.py's DIFFER).
"""

import argparse
import csv
import glob
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from beyond.colreg import RULE_NAMES  # noqa: E402
from beyond.plan import Greedy  # noqa: E402
from loop import PATIENCE, converged_at, train  # noqa: E402
from study.recipe import build_run  # noqa: E402

COLUMNS = ["map", "seed", "success", "compliant", "solved", "time_spl", "t_star", "t_star_free",
           *(f"rule_{r}" for r in RULE_NAMES), "closest", "converged_at", "wall_s",
           "seaman_phases", "lookout_phases", "optimum_phases"]  # fmt: skip


def greedy_moves(sea, actions, phase):
    """The moves of a policy (an action per state of sea.reference()) from S in `phase`, to
    the route's end (G, a collision, or sea.max_steps) on a deterministic sea."""
    ref, moves = sea.reference(), []
    s = ref.index(*sea.start, phase)
    while len(moves) < sea.max_steps:
        a = int(actions[s])
        moves.append(a)
        if ref.done[s, a, 0]:
            break
        s = ref.next[s, a, 0]
    return moves


def second_judges(sea, spec, actions):
    """(seaman, lookout): the judged start phases, space-separated, from which the Seaman and
    the Lookout find a rule broken on the route of `actions` (an action per state, as
    plan.Greedy gives the greedy policy's; the Seaman counts the safe distance too)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from motion import Lookout  # the tests' judges: imported only when a run is judged
    from rules import Seaman

    text, safe = Path(spec).read_text(), sea.settings.safe
    seaman, lookout = Seaman(text, safe), Lookout(text, safe)
    optimum = np.argmax(sea.reference().value_iteration(0.95)[1], axis=1)
    flagged = [], [], []
    for phase in map(int, sea.reference().s_phases):
        moves = greedy_moves(sea, actions, phase)
        broken, closest = seaman.judge(phase, moves)
        if broken or closest < safe:
            flagged[0].append(phase)
        if lookout.judge(phase, moves):
            flagged[1].append(phase)
            if moves == greedy_moves(sea, optimum, phase):
                flagged[2].append(phase)
    return tuple(" ".join(map(str, f)) for f in flagged)


def run_one(task):
    """Train one (sea, seed) with the rules on; its row of COLUMNS."""
    spec, seed = task
    run = build_run(spec, {"rules": "colreg"}, "dueling", seed)
    t0 = time.perf_counter()
    _, evals, _ = train(run.env, run.agent, run.steps, patience=PATIENCE, early_stop=True)
    wall = time.perf_counter() - t0
    m = run.env.judge(run.agent)["sea"]
    broken = [sum(v[r] for v in m["violations"]) for r in RULE_NAMES]
    near = [c for c in m["closest"] if c is not None]
    converged = converged_at(evals, PATIENCE)
    converged = "" if converged is None else converged
    return [spec, seed, m["success"], m["compliant"], m["solved"], m["time_spl"],
            float(np.mean(m["t_star"])), float(np.mean(m["t_star_free"])), *broken,
            min(near) if near else "", converged, f"{wall:.1f}",
            *second_judges(run.env, spec, Greedy(run.env, run.agent))]  # fmt: skip


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        writer.writerows(sorted(rows, key=lambda r: (str(r[0]), int(r[1]))))


def table(rows):
    """The markdown table: per sea, seeds compliant (by the Sea's rules), compliant by both
    judges too (no start phase where the Seaman finds a rule broken, nor the Lookout but on the
    optimum's own route), and on time; violations by rule (all seeds and start phases, the
    Sea's count), the closest approach of any run, the mean T*_COLREG and T* over the start
    phases, the median and the longest wall time of a run."""
    per_map = {}
    for row in rows:
        per_map.setdefault(row["map"], []).append(row)
    rules = " | ".join(f"Rule {r}" for r in RULE_NAMES)
    lines = [f"| sea | compliant | by both judges | on time | {rules} | closest | T*_COLREG | T* | "
             "train (longest) |",
             "|---|---|---|---|" + "---|" * len(RULE_NAMES) + "---|---|---|---|"]  # fmt: skip
    for spec in sorted(per_map):
        runs, n = per_map[spec], len(per_map[spec])
        ok = [float(r["success"]) == 1 and float(r["compliant"]) == 1 for r in runs]
        both = [k and not r["seaman_phases"] and r["lookout_phases"] == r["optimum_phases"]
                for k, r in zip(ok, runs)]  # fmt: skip
        on_time = [r["solved"] == "True" for r in runs]
        broken = " | ".join(str(sum(int(r[f"rule_{x}"]) for r in runs)) for x in RULE_NAMES)
        walls = [float(r["wall_s"]) for r in runs]
        near = min((int(r["closest"]) for r in runs if r.get("closest")), default=None)
        lines.append(f"| {Path(spec).stem} | {sum(ok)}/{n} | {sum(both)}/{n} | {sum(on_time)}/{n} | "
                     f"{broken} | {near} | "
                     f"{float(runs[0]['t_star']):.2f} | {float(runs[0]['t_star_free']):.2f} | "
                     f"{np.median(walls):.0f} s ({max(walls):.0f} s) |")  # fmt: skip
    return "\n".join(lines)


class Table:
    """Greedy on a given action per state, asked as plan.judge asks an agent."""

    def __init__(self, actions, n_actions, gamma=0.95):
        self.q, self.config = np.eye(n_actions)[actions], SimpleNamespace(gamma=gamma)

    def q_values(self, obs):
        return self.q


def costs(specs, safe):
    """The table of what compliance costs, exactly (no training): per sea, the mean over the start
    phases of T*, T*_COLREG, and T*_COLREG with one rule left out (what that rule costs); and
    what the fastest route that ignores the rules breaks (greedy on Q* of the sea without them,
    ties to the first action): the start phases it breaks a rule from, and its violations.
    The mean is over the start phases that have a compliant route."""
    from beyond.colreg import Rules
    from beyond.plan import Reference, judge
    from beyond.sea import Sea

    left_out = " | ".join(f"without Rule {r}" for r in RULE_NAMES)
    lines = [f"| sea | start phases | T* | T*_COLREG | {left_out} | fastest route ignoring them |",
             "|---|---|---|---|" + "---|" * len(RULE_NAMES) + "---|"]  # fmt: skip
    for spec in specs:
        sea = Sea.from_file(spec, rules="colreg", safe=safe)
        ref = sea.reference()
        phases = ref.s_phases
        cells = [f"{ref.t_free_from_s[phases].mean():.2f}", f"{ref.t_star_from_s[phases].mean():.2f}"]
        _, q_free = Sea.from_file(spec).reference().value_iteration(0.95)
        fastest = judge(sea, Table(np.argmax(q_free, axis=1)[ref.bases], sea.n_actions))
        broken = [sum(v.values()) for v in fastest["violations"]]
        for rule in RULE_NAMES:
            sea.rules = Rules(sea, safe, keep=[r for r in RULE_NAMES if r != rule])
            cells.append(f"{Reference(sea).t_star_from_s[phases].mean():.2f}")
        cells.append(f"{sum(b > 0 for b in broken)} phases, {sum(broken)} violations")
        lines.append(f"| {Path(spec).stem} | {len(phases)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def suite_table():
    """The Imazu suite against the published table: per case and target, the published course
    and kind, the grid's course, where and when it meets the USV from phase 0, and the kind of
    encounter the rules classify it as when the USV holds its course up from S in phase 0;
    then how many cases are distinct on the grid against the source, the targets per track,
    and the targets whose kind at phase 0 is not the published one."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "maps"))
    import encounters
    from beyond.sea import Sea

    lines = ["| case | published course | published kind | grid course | meets the USV | classified |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    published = {"head-on": "head-on", "overtaking": "overtaking", "crossing from port": "stand-on",
                 "crossing from starboard": "give-way"}  # fmt: skip
    grids, shared, differ = {}, 0, []
    for number, (name, courses) in enumerate(encounters.IMAZU, start=1):
        text, placed = encounters.encounter_sea(name, courses)
        kinds = encounters.classified(text)
        lanes = tuple(sorted(ln for ln in text.splitlines() if ln.startswith("lane ")))
        grids.setdefault(lanes, []).append(number)
        tracks = [frozenset(map(tuple, track)) for track in Sea(text).tracks]
        shared += len(tracks) - len(set(tracks))
        for j, (course, meet, when) in enumerate(placed):
            grid = {180: "180, down the line", encounters.SLOW: "0 at half speed, up the line"}
            shown = grid.get(course) or encounters.GRID_DEGREES[encounters.GRID_COURSE[course]]
            where = f"{meet[0]},{meet[1]} at step {when}"
            kind = kinds.get(j, "none")
            if kind != published[encounters.published_kind(course)]:
                differ.append(f"case {number}'s target on course {course} ({kind})")
            lines.append(f"| {number if j == 0 else ''} | {course} | "
                         f"{encounters.published_kind(course)} | {shown} | {where} | "
                         f"{kind} |")  # fmt: skip
    source = {}
    for number, (_, courses) in enumerate(encounters.IMAZU, start=1):
        source.setdefault(tuple(map(str, courses)), []).append(number)
    def repeats(groups):
        return ", ".join(" = ".join(map(str, g)) for g in groups if len(g) > 1) or "none"

    lines += ["", f"Distinct cases: {len(grids)} of 22 on the grid, {len(source)} in the source "
              f"(Sawada et al. 2021 as TUD_RL transcribes it), which repeats "
              f"{repeats(source.values())}; the grid repeats {repeats(grids.values())}.",
              f"Targets sharing a track with another: {shared}.",
              "Targets whose encounter from phase 0 does not begin as the published kind: "
              f"{', '.join(differ) or 'none'}."]  # fmt: skip
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--maps", nargs="+", default=sorted(glob.glob("maps/seas/imazu/*.txt")))
    p.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1, train.py's seeds")
    p.add_argument("--jobs", type=int, default=os.cpu_count())
    p.add_argument("--csv", help="write one row per run to this file, each run as it ends")
    p.add_argument("--table", metavar="CSV", help="print the table of a CSV written before")
    p.add_argument("--costs", action="store_true", help="print what each rule costs (no training)")
    p.add_argument("--safe", type=int, default=2, help="--costs: the safe distance in cells")
    p.add_argument("--suite-table", action="store_true",
                   help="print the suite against Imazu's published table (no training)")
    args = p.parse_args()
    if args.costs:
        print(costs(args.maps, args.safe))
        return
    if args.suite_table:
        print(suite_table())
        return
    if args.table:
        with open(args.table) as f:
            print(table(list(csv.DictReader(f))))
        return
    rows = []  # a suite cut off goes on from the rows its CSV already holds
    if args.csv and Path(args.csv).exists():
        with open(args.csv) as f:
            rows = [[r[c] for c in COLUMNS] for r in csv.DictReader(f)]
    done = {(str(r[0]), int(r[1])) for r in rows}
    tasks = [(spec, seed) for seed in range(args.seeds) for spec in args.maps  # seed 0 first
             if (spec, seed) not in done]  # fmt: skip
    if done:
        print(f"{len(done)} runs already in {args.csv}; {len(tasks)} to go", flush=True)
    t0 = time.perf_counter()
    with mp.Pool(args.jobs) as pool:
        for row in pool.imap_unordered(run_one, tasks):
            rows.append(row)
            if args.csv:  # an interrupted suite keeps the runs it finished
                write_csv(args.csv, rows)
    print(table([dict(zip(COLUMNS, map(str, r))) for r in rows]))
    print(f"{len(tasks)} runs in {time.perf_counter() - t0:.0f} s wall time, {args.jobs} at a time")


if __name__ == "__main__":
    main()
