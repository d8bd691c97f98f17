"""Figures of the rules of the road: the Imazu suite as drawn, and one learned encounter of each kind.

    python experiments/colreg_figure.py suite docs/figures/imazu_suite.png
    python experiments/colreg_figure.py encounters docs/figures/colreg_encounters.png

suite: every sea of maps/seas/imazu/ with its lanes (the arrow at each lane's end shows which
way its vessels go), T* and T*_COLREG from S in phase 0, the phase whose vessels meet the USV.
encounters: the cases of one vessel (head-on, crossing from starboard and from port, overtaking),
each trained as `python train.py --map M --rules colreg` (seed 0) and followed greedily from S in
phase 0: the USV's cells numbered by step, and the vessel's cell at each step beside them.
"""

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

import matplotlib.pyplot as plt  # noqa: E402

from loop import train  # noqa: E402
from plots import draw_map, draw_marks  # noqa: E402
from study.recipe import build_run  # noqa: E402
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


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("figure", choices=["suite", "encounters"])
    p.add_argument("path")
    args = p.parse_args()
    (suite_figure if args.figure == "suite" else encounters_figure)(args.path)
    print(f"wrote {args.path}")


if __name__ == "__main__":
    main()
