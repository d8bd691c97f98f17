"""Draw the suite of cluttered maps (every maps/*.txt but the held-out ones) with their BFS routes.

python maps/figure.py docs/figures/suite_maps.png
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the teaching modules

from env import GridWorld  # noqa: E402
from study.figures import plot_maps  # noqa: E402

SUITE = sorted(p for p in (ROOT / "maps").glob("*.txt") if not p.stem.startswith("heldout"))

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python maps/figure.py OUT.png")
    envs = {p.stem: GridWorld.from_file(p) for p in SUITE}
    title = "The cluttered suite (black: obstacles; green: a BFS-optimal route)"
    print(plot_maps(envs, Path(sys.argv[1]), title, optimal=True))
