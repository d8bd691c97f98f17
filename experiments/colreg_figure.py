"""Figures of the rules of the road: the Imazu suite as drawn, and one learned encounter of each kind.

    python experiments/colreg_figure.py suite docs/figures/imazu_suite.png
    python experiments/colreg_figure.py encounters docs/figures/colreg_encounters.png
    python experiments/colreg_figure.py course docs/figures/colreg_course.png

suite: every sea of maps/seas/imazu/ with its lanes (the arrow at each lane's end shows which
way its vessels go), T* and T*_COLREG from S in phase 0, the phase whose vessels meet the USV.
encounters: the cases of one vessel (head-on, crossing from starboard and from port, overtaking),
each trained as `python train.py --map M --rules colreg` (seed 0) and followed greedily from S in
phase 0: the USV's cells numbered by step, and the vessel's cell at each step beside them.
course: how the rules read the USV's course off a route (colreg.steer) on Imazu 2 from phase
17: a back-off into the crossing vessel's track and the exact optimum, the course at each step
an arrow (hollow where the USV has stopped), the rules each move breaks in red.
"""

import argparse
import glob
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

import matplotlib.pyplot as plt  # noqa: E402

from loop import train  # noqa: E402
from plots import draw_map, draw_marks  # noqa: E402
from study.recipe import build_run  # noqa: E402
from beyond import colreg  # noqa: E402
from beyond.sea import Sea  # noqa: E402

SUITE = "maps/seas/imazu"
ONE_OF_EACH = {"head-on (Rule 14)": "01_head-on.txt",
               "crossing from starboard: give way (Rule 15)": "02_crossing_from_starboard.txt",
               "crossing from port: stand on (Rule 17)": "04_crossing_from_port.txt",
               "overtaking (Rule 13)": "03_overtaking.txt"}  # fmt: skip


def lanes(ax, sea):
    """Each lane's track, with an arrow at its last cell pointing the way its vessels go."""
    for track in sea.tracks:
        ax.plot(track[:, 1], track[:, 0], color="C4", lw=1.5, alpha=0.6)
        (r0, c0), (r1, c1) = track[-2], track[-1]
        ax.annotate("", xy=(c1, r1), xytext=(c0, r0),
                    arrowprops=dict(arrowstyle="-|>", color="C4", lw=1.5))  # fmt: skip


def suite_figure(path):
    specs = sorted(glob.glob(f"{SUITE}/*.txt"))
    cols = 7
    rows = -(-len(specs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.3 * cols, 2.6 * rows), squeeze=False)
    for ax in axes.flat[len(specs):]:
        ax.set_visible(False)
    for ax, spec in zip(axes.flat, specs):
        sea = Sea.from_file(spec, rules="colreg")
        ref = sea.reference()
        draw_map(ax, sea)
        lanes(ax, sea)
        draw_marks(ax, {"tracks": [], "vessels": sea.marks(0)["vessels"], "currents": None})
        number, name = Path(spec).stem.split("_", 1)
        words = name.replace("_", " ")
        words = words if len(words) < 30 else words[:28] + "..."
        ax.set_title(f"{int(number)}: {words}\nT* {ref.t_free_from_s[0]:.0f}, T*_COLREG "
                     f"{ref.t_star_from_s[0]:.0f} (phase 0)", fontsize=7)  # fmt: skip
    fig.suptitle("Imazu's 22 encounters on a 9 x 9 grid: the USV from S to G heading up, the "
                 "vessels of phase 0 (squares) on one-way lanes from edge to edge")  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def encounters_figure(path, seed=0):
    fig, axes = plt.subplots(1, len(ONE_OF_EACH), figsize=(4.4 * len(ONE_OF_EACH), 5.6))
    for ax, (title, name) in zip(axes, ONE_OF_EACH.items()):
        run = build_run(f"{SUITE}/{name}", {"rules": "colreg"}, "dueling", seed)
        train(run.env, run.agent, run.steps)
        sea = run.env
        frames = sea.episode_frames(run.agent, phase=0)
        route = [cell for cell, _, _ in frames]
        draw_map(ax, sea, route=route, reached=frames[-1][2] == "reached G")
        lanes(ax, sea)
        steps_at = {"usv": {}, "vessel": {}}  # cell -> the steps at which it is there
        for k, (cell, phase, _) in enumerate(frames):
            steps_at["usv"].setdefault(tuple(cell), []).append(k)
            for r, c in sea.marks(phase)["vessels"]:
                ax.plot(c, r, "s", color="C4", ms=9, alpha=0.25)
                steps_at["vessel"].setdefault((int(r), int(c)), []).append(k)
        for who, color, (dx, dy) in (("usv", "C0", (0.18, -0.18)), ("vessel", "C4", (-0.45, 0.4))):
            for (r, c), ks in steps_at[who].items():
                ax.text(c + dx, r + dy, ",".join(map(str, ks)), color=color, fontsize=7)
        m = sea.judge(run.agent)["sea"]
        broken = sum(sum(v.values()) for v in m["violations"])
        ax.set_title(f"{title}\nfrom phase 0: {len(route) - 1} moves (T*_COLREG {m['t_star'][0]});\n"
                     f"{broken} violations from all {m['phases']} start phases", fontsize=9)  # fmt: skip
    fig.suptitle("Learned routes with the rules on (seed 0): the USV's steps beside its cells "
                 "(blue), the vessel's beside its squares (purple)")  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


COURSE_CASE, COURSE_PHASE = f"{SUITE}/02_crossing_from_starboard.txt", 17
BACK_OFF = "U U U U U U D D U U U U"  # a stop, then the course reversed, in the vessel's track


def course_figure(path):
    sea = Sea.from_file(COURSE_CASE, rules="colreg")
    ref = sea.reference()
    s, best = ref.start_ids[COURSE_PHASE], []
    while True:  # the optimum: a move of T*_COLREG that breaks nothing, to G
        a = next(a for a in range(sea.n_actions) if ref.prob[s, a, 0] == 1
                 and ref.reward[s, a, 0] >= 0
                 and (ref.arrive[s, a, 0] or ref.T[ref.next[s, a, 0]] == ref.T[s] - 1))  # fmt: skip
        best.append(a)
        if ref.arrive[s, a, 0]:
            break
        s = ref.next[s, a, 0]
    routes = {"a back-off into the vessel's track": ["UDLR".index(m) for m in BACK_OFF.split()],
              "the exact optimum": best}  # fmt: skip
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 5.4))
    for ax, (title, actions) in zip(axes, routes.items()):
        sea.reset(options={"phase": COURSE_PHASE})
        cells, courses, broken = [sea.start], [sea.course], []
        for a in actions:
            _, _, done, _, info = sea.step(a)
            cells.append(tuple(int(v) for v in info["position"]))
            courses.append(info["course"])
            broken.append(info["violations"])
            if done:
                break
        draw_map(ax, sea, route=cells, reached=cells[-1] == tuple(sea.goal))
        lanes(ax, sea)
        visits = {}  # cell -> the steps at which the USV is there
        for k, ((r, c), state) in enumerate(zip(cells, courses)):
            v = len(visits.setdefault((r, c), []))
            visits[(r, c)].append(k)
            x = c + 0.25 * v  # a cell visited again: its arrow beside the first
            dr, dc = colreg.STEPS[state % colreg.COURSES]
            ax.annotate("", xy=(x + 0.3 * dc, r + 0.3 * dr), xytext=(x, r),
                        arrowprops=dict(arrowstyle="-|>", lw=1.2, edgecolor="C0",
                                        facecolor="white" if state >= colreg.COURSES else "C0"))
            if k and broken[k - 1]:
                ax.text(x + 0.15, r + 0.35, "Rule " + ",".join(broken[k - 1]), color="C3",
                        fontsize=7)  # fmt: skip
        for (r, c), ks in visits.items():
            ax.text(c - 0.45, r - 0.2, ",".join(map(str, ks)), color="C0", fontsize=7)
        count = sum(len(b) for b in broken)
        ax.set_title(f"{title}: {' '.join('UDLR'[a] for a in actions)}\n"
                     f"{len(actions)} moves, {count} violation{'s' * (count != 1)}", fontsize=9)  # fmt: skip
    fig.suptitle(f"The course as the rules read it, Imazu 2 from phase {COURSE_PHASE}: an arrow "
                 "per step (hollow: stopped). A move back is a stop, a second in a row a "
                 "reversal:\nreversed in the vessel's track, the USV has it on its port side "
                 "(stand on), and the move back up breaks Rule 17", fontsize=9)  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("figure", choices=["suite", "encounters", "course"])
    p.add_argument("path")
    args = p.parse_args()
    make = {"suite": suite_figure, "encounters": encounters_figure, "course": course_figure}
    make[args.figure](args.path)
    print(f"wrote {args.path}")


if __name__ == "__main__":
    main()
