"""Draw the suite of cluttered maps (every maps/*.txt but the held-out ones) with their BFS routes,
or (--seas) the dynamic suite, maps/seas/*.txt, with its lanes, vessels in phase 0 and currents,
or (--long) the long-route suite, maps/long/*.txt.

python maps/figure.py docs/figures/suite_maps.png
python maps/figure.py docs/figures/suite_seas.png --seas
python maps/figure.py docs/figures/suite_long.png --long
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the teaching modules

from env import GridWorld
from beyond.sea import Sea
from study.figures import plot_maps

SUITE = sorted(p for p in (ROOT / "maps").glob("*.txt") if not p.stem.startswith("heldout"))
SEAS = sorted((ROOT / "maps" / "seas").glob("*.txt"))
LONG = sorted((ROOT / "maps" / "long").glob("*.txt"))

if __name__ == "__main__":
    if len(sys.argv) not in (2, 3) or sys.argv[2:] not in ([], ["--seas"], ["--long"]):
        sys.exit("usage: python maps/figure.py OUT.png [--seas | --long]")
    if sys.argv[2:] == ["--seas"]:
        envs = {p.stem: Sea.from_file(p) for p in SEAS}
        title = ("The dynamic suite (purple: lanes and vessels in phase 0; blue arrows: currents; "
                 "green: the static BFS route)")  # fmt: skip
    elif sys.argv[2:] == ["--long"]:
        envs = {p.stem: GridWorld.from_file(p) for p in LONG}
        title = "The long-route suite (black: obstacles; green: a BFS-optimal route)"
    else:
        envs = {p.stem: GridWorld.from_file(p) for p in SUITE}
        title = "The cluttered suite (black: obstacles; green: a BFS-optimal route)"
    print(plot_maps(envs, Path(sys.argv[1]), title, optimal=True))
