"""Seeded random cluttered maps, solvable by construction, for held-out tests of a planner.

    python maps/generate.py --size 16 --density 0.25 --seed 3 > m.txt     # islands and piers
    python maps/generate.py --size 15 --kind maze --loops 0.1 --seed 1     # channels, several routes
    python maps/generate.py --size 12 --traffic 2 --seed 5 > sea.txt         # + ferries (beyond/sea.py)
    python maps/generate.py --size 14 --streams 2 --seed 7 > tss.txt         # + one-way streams
    python maps/generate.py --size 24 --kind serpentine --route 100 --seed 2  # a long route
    python maps/generate.py --encounters 2 --seed 1 > enc.txt   # 2 vessels meeting the USV (COLREG)

islands: rectangles of obstacles (1-3 x 1-4 cells, like islands, piers and breakwaters) are
dropped until `density` of the cells are obstacles; S and G are then two open cells at least
`size` moves apart along the shortest route. maze: a random depth-first maze of corridors one cell
wide, with a fraction `loops` of its inner walls knocked out so that there are several routes;
S and G in opposite corners. serpentine: breakwaters across the map from alternating sides, 3-5
rows apart, with a few islands (density 0.05) between them: one long lane back and forth.
archipelago: irregular islands grown cell by cell (bays and capes; default density 0.2).
harbour: a coast with piers, a breakwater with one or two entrances, islands outside it
(density 0.1 of the outer water); S and G as for islands. --route
N then moves S and G to two open cells N moves apart (within 5%), on any kind. --traffic K adds K ferry lanes (beyond/sea.py's format) that cross the
static shortest route, each at right angles to the route where it crosses, so that following the
static plan collides in some start phases; --streams K adds K one-way streams the same way
(3-8 cells, running either way, a vessel entering every 3, 4 or 6 steps). A draw that does not fit (no route, too short, a
sea that sea.Sea refuses, a static plan that never collides) is drawn again from the same
generator, so one seed always gives the same map. --encounters K draws an open chart (--size,
default 9) crossed by the USV from S to G and K vessels meeting it head-on, crossing from
starboard or crossing from port (maps/encounters.py, the Imazu suite's kinds), drawn again until
Sea takes it and, with the rules of the road on, a compliant route leaves S in every start phase
that has a route at all.
"""

import argparse
import sys
from collections import deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # sea.py, for --traffic

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
KINDS = ("islands", "maze", "serpentine", "archipelago", "harbour")
DENSITY = {"islands": 0.25, "serpentine": 0.05, "archipelago": 0.2, "harbour": 0.1}  # defaults


def distances(grid, start):
    """BFS distance from `start` to every cell ((H, W) int array, -1 = unreachable)."""
    dist = np.full(grid.shape, -1)
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in MOVES:
            n = (r + dr, c + dc)
            if 0 <= n[0] < grid.shape[0] and 0 <= n[1] < grid.shape[1]:
                if not grid[n] and dist[n] < 0:
                    dist[n] = dist[r, c] + 1
                    queue.append(n)
    return dist


def render(grid, start, goal):
    chars = np.where(grid, "#", ".")
    chars[start], chars[goal] = "S", "G"
    return "\n".join("".join(row) for row in chars) + "\n"


def drop_islands(grid, density, rng):
    """Rectangles of obstacles (1-3 x 1-4 cells) dropped on `grid` until `density` is reached."""
    size_r, size_c = grid.shape
    while grid.mean() < density:
        h, w = rng.integers(1, 4), rng.integers(1, 5)
        if rng.random() < 0.5:
            h, w = w, h
        r, c = rng.integers(0, size_r - h + 1), rng.integers(0, size_c - w + 1)
        grid[r : r + h, c : c + w] = True
    return grid


def islands(size, density, rng, tries=1000):
    """An islands-and-piers map as text (see the module docstring)."""
    for _ in range(tries):
        grid = drop_islands(np.zeros((size, size), dtype=bool), density, rng)
        open_cells = np.argwhere(~grid)
        start = tuple(open_cells[rng.integers(len(open_cells))])
        dist = distances(grid, start)
        far = np.argwhere(dist >= size)
        if len(far):
            goal = tuple(far[rng.integers(len(far))])
            return render(grid, start, goal)
    raise ValueError(f"no solvable {size}x{size} map at density {density} in {tries} draws")


def maze(size, loops, rng):
    """A maze of one-cell corridors with `loops` of its inner walls removed (several routes)."""
    n = (size + 1) // 2  # maze cells per side; cell (i, j) sits at grid (2i, 2j)
    grid = np.ones((size, size), dtype=bool)
    seen = np.zeros((n, n), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    grid[0, 0] = False
    while stack:  # randomized depth-first search carves a spanning tree of corridors
        i, j = stack[-1]
        options = [
            (i + di, j + dj)
            for di, dj in MOVES
            if 0 <= i + di < n and 0 <= j + dj < n and not seen[i + di, j + dj]
        ]
        if not options:
            stack.pop()
            continue
        a, b = options[rng.integers(len(options))]
        grid[2 * a, 2 * b] = grid[i + a, j + b] = False  # the cell and the wall between
        seen[a, b] = True
        stack.append((a, b))
    walls = [
        (r, c)
        for r in range(2 * n - 1)
        for c in range(2 * n - 1)
        if grid[r, c] and (r % 2) != (c % 2)  # a wall between two maze cells
    ]
    for k in rng.permutation(len(walls))[: int(loops * len(walls))]:
        grid[walls[k]] = False
    goal = (2 * (n - 1), 2 * (n - 1))
    return render(grid, (0, 0), goal)


def serpentine(size, density, rng, tries=1000):
    """Breakwaters across the map from alternating sides, each leaving an opening of 1-3 cells
    at the other end, 3-5 rows apart, with islands between them (as text, S in the first lane,
    G at the far end of the last)."""
    for _ in range(tries):
        grid = drop_islands(np.zeros((size, size), dtype=bool), density, rng)
        rows, r = [], int(rng.integers(3, 6))
        while r < size - 2:
            rows.append(r)
            r += int(rng.integers(3, 6))
        for k, r in enumerate(rows):
            opening = int(rng.integers(1, 4))
            grid[r] = True
            if k % 2 == 0:
                grid[r, size - opening :] = False  # the opening at the east end
            else:
                grid[r, :opening] = False  # ... at the west end
        start, goal = (0, 0), (size - 1, size - 1 if len(rows) % 2 == 0 else 0)
        grid[start] = grid[goal] = False
        if distances(grid, start)[goal] >= 0:
            return render(grid, start, goal)
    raise ValueError(f"no solvable {size}x{size} serpentine in {tries} draws")


def place(grid, size, rng, tries=1000):
    """The map as text with S on a random open cell and G at least `size` moves from it, or None."""
    open_cells = np.argwhere(~grid)
    for _ in range(tries):
        start = tuple(open_cells[rng.integers(len(open_cells))])
        far = np.argwhere(distances(grid, start) >= size)
        if len(far):
            return render(grid, start, tuple(far[rng.integers(len(far))]))
    return None


def archipelago(size, density, rng, tries=100):
    """Irregular islands grown cell by cell from random seeds (4-24 cells each, so bays and
    capes: the concave shapes a straight-for-the-goal rule runs into), until `density`."""
    for _ in range(tries):
        grid = np.zeros((size, size), dtype=bool)
        while grid.mean() < density:
            cell = rng.integers(0, size, 2)
            for _ in range(int(rng.integers(4, 25))):  # a random walk that leaves land behind
                grid[cell[0], cell[1]] = True
                cell = np.clip(cell + np.array(MOVES[rng.integers(4)]), 0, size - 1)
        text = place(grid, size, rng)
        if text:
            return text
    raise ValueError(f"no solvable {size}x{size} archipelago at density {density} in {tries} draws")


def harbour(size, density, rng, tries=100):
    """A harbour: a coast along the bottom with piers into the water, a breakwater across the
    basin with one or two entrances, islands outside it (`density` of the outer water)."""
    for _ in range(tries):
        grid = np.zeros((size, size), dtype=bool)
        coast = int(rng.integers(1, 3))
        grid[size - coast :] = True
        for c in range(int(rng.integers(1, 4)), size - 1, int(rng.integers(3, 6))):  # piers
            grid[size - coast - int(rng.integers(2, max(3, size // 3))) : size - coast, c] = True
        wall = int(rng.integers(size // 3, size // 2))  # the breakwater's row
        grid[wall, 1 : size - 1] = True
        for _ in range(int(rng.integers(1, 3))):  # its entrances, 1-3 cells wide
            c, w = int(rng.integers(1, size - 4)), int(rng.integers(1, 4))
            grid[wall, c : c + w] = False
        outer = np.zeros((wall, size), dtype=bool)
        grid[:wall] = drop_islands(outer, density, rng)
        text = place(grid, size, rng)
        if text:
            return text
    raise ValueError(f"no solvable {size}x{size} harbour in {tries} draws")


def grid_of(text):
    """The obstacle grid of a map's text ((H, W) bool, True = obstacle) and its rows."""
    rows = text.split()
    return np.array([[ch == "#" for ch in row] for row in rows]), rows


def aim(text, route, rng, tries=200):
    """`text` with S and G moved to two open cells whose shortest route is within 5% of `route`
    moves (ValueError if the map has no such pair in `tries` draws of S)."""
    grid, _ = grid_of(text)
    open_cells = np.argwhere(~grid)
    tolerance = max(1, round(0.05 * route))
    for _ in range(tries):
        start = tuple(open_cells[rng.integers(len(open_cells))])
        dist = distances(grid, start)
        near = np.argwhere(abs(dist - route) <= tolerance)
        if len(near):
            return render(grid, start, tuple(near[rng.integers(len(near))]))
    raise ValueError(f"no two cells {route} moves apart on this map in {tries} draws")


LANE_CELLS = (3, 4, 5, 7)  # there-and-back periods 4, 6, 8, 12: any mix has a period <= 24
STREAM_CELLS = (3, 4, 5, 6, 7, 8)  # a one-way stream's length, and the steps between vessels:
STREAM_EVERY = (3, 4, 6)  # with the ferries' periods, still a period of at most 24


def route_of(grid, start, goal):
    """The cells of one shortest route from start to goal (BFS distances walked back)."""
    dist = distances(grid, goal)
    route = [start]
    while route[-1] != goal:
        r, c = route[-1]
        route.append(next((r + dr, c + dc) for dr, dc in MOVES
                          if 0 <= r + dr < grid.shape[0] and 0 <= c + dc < grid.shape[1]
                          and dist[r + dr, c + dc] == dist[r, c] - 1))  # fmt: skip
    return route


def traffic(text, n_lanes, rng, tries=500, n_streams=0):
    """`text` (a map) with n_lanes ferry lanes and n_streams one-way streams across its static
    shortest route (see above)."""
    from beyond.sea import Sea

    grid, rows = grid_of(text)
    find = lambda ch: next(
        (r, row.index(ch)) for r, row in enumerate(rows) if ch in row
    )  # noqa: E731
    start, goal = find("S"), find("G")
    route = route_of(grid, start, goal)
    kinds = ["back"] * n_lanes + ["oneway"] * n_streams
    for _ in range(tries):
        lanes = []
        crossings = rng.choice(np.arange(2, len(route) - 2), size=len(kinds), replace=False)
        for kind, k in zip(kinds, crossings):
            (r, c), (nr, _) = route[k], route[k + 1]
            dr, dc = (1, 0) if r == nr else (0, 1)  # at right angles to the route here
            length = int(rng.choice(LANE_CELLS if kind == "back" else STREAM_CELLS))
            first = int(rng.integers(-length + 1, 1))
            cells = [(r + dr * s, c + dc * s) for s in range(first, first + length)]
            if kind == "oneway" and rng.random() < 0.5:
                cells = cells[::-1]  # the stream runs either way
            if all(0 <= a < grid.shape[0] and 0 <= b < grid.shape[1] and not grid[a, b]
                   and (a, b) not in (start, goal) for a, b in cells):  # fmt: skip
                (a0, b0), (a1, b1) = cells[0], cells[-1]
                if kind == "back":
                    period = 2 * (length - 1)
                    lanes.append(f"lane {a0},{b0} {a1},{b1} back at {rng.integers(period)}")
                else:
                    every = int(rng.choice(STREAM_EVERY))
                    lanes.append(f"lane {a0},{b0} {a1},{b1} oneway every {every} at "
                                 f"{rng.integers(every)}")  # fmt: skip
        if len(lanes) < len(kinds):
            continue
        kinds_drawn = ((n_lanes, "ferries"), (n_streams, "one-way streams"))
        what = " and ".join(words for n, words in kinds_drawn if n)
        sea_text = text + f"# {what} across the static shortest route\n" + "\n".join(lanes) + "\n"
        try:
            sea = Sea(sea_text)
        except ValueError:
            continue
        if any(sea.route_collides(route, int(p)) for p in sea.reference().s_phases):
            return sea_text  # the static plan meets a vessel in some start phase
    raise ValueError(f"no sea with {len(kinds)} lanes across the route in {tries} draws")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, help="cells per side (default 16; 9 with --encounters)")
    p.add_argument("--kind", choices=KINDS, default="islands")
    p.add_argument(
        "--density", type=float,
        help="obstacle fraction (default 0.25; serpentine 0.05, harbour 0.1, archipelago 0.2)"
    )
    p.add_argument("--route", type=int, help="move S and G to cells this many moves apart (+-5%%)")
    p.add_argument("--loops", type=float, default=0.1, help="maze: fraction of walls removed")
    p.add_argument("--traffic", type=int, default=0, help="ferry lanes across the route (beyond/sea.py)")
    p.add_argument("--streams", type=int, default=0,
                   help="one-way streams across the route (beyond/sea.py's 'oneway every K')")  # fmt: skip
    p.add_argument("--encounters", type=int, default=0,
                   help="an open chart with this many vessels (1-4) meeting the USV, for the rules "
                        "of the road (beyond/colreg.py); no other map options")  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if args.encounters:
        return encounter_main(p, args)
    args.size = 16 if args.size is None else args.size
    if not 4 <= args.size <= 100:
        p.exit(2, f"{p.prog}: error: --size must be 4-100, got {args.size}\n")
    if not 0 <= args.traffic <= 6:
        p.exit(2, f"{p.prog}: error: --traffic must be 0-6 lanes, got {args.traffic}\n")
    if not 0 <= args.streams <= 6 - args.traffic:
        p.exit(2, f"{p.prog}: error: --streams must be 0-{6 - args.traffic} with --traffic "
                  f"{args.traffic} (at most 6 lanes in all), got {args.streams}\n")  # fmt: skip
    if args.density is None:
        args.density = DENSITY.get(args.kind, DENSITY["islands"])
    if not 0 <= args.density < 0.6 or not 0 <= args.loops <= 1:
        p.exit(2, f"{p.prog}: error: --density must be in [0, 0.6) and --loops in [0, 1]\n")
    if args.route is not None and not 1 <= args.route <= args.size**2:
        p.exit(2, f"{p.prog}: error: --route must be 1-{args.size**2} moves, got {args.route}\n")
    rng = np.random.default_rng(args.seed)
    try:
        for draw in range(50):  # a map without two cells --route apart is drawn again
            if args.kind == "maze":
                text = maze(args.size, args.loops, rng)
            else:
                text = {"islands": islands, "serpentine": serpentine, "archipelago": archipelago,
                        "harbour": harbour}[args.kind](args.size, args.density, rng)  # fmt: skip
            try:
                text = aim(text, args.route, rng) if args.route is not None else text
                break
            except ValueError:
                if draw == 49:
                    raise
        if args.traffic or args.streams:
            text = traffic(text, args.traffic, rng, n_streams=args.streams)
    except ValueError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    sys.stdout.write(text)


def encounter_main(p, args):
    """--encounters K: a drawn encounter sea (maps/encounters.py) on stdout."""
    try:
        import encounters  # maps/encounters.py, beside this file
        from beyond.sea import Sea
    except ImportError as e:  # a student copy holds neither
        p.exit(2, f"{p.prog}: error: --encounters needs maps/encounters.py and beyond/ ({e})\n")

    size = 9 if args.size is None else args.size
    if not 1 <= args.encounters <= 3 or not 9 <= size <= 11 or size % 2 == 0:
        p.exit(2, f"{p.prog}: error: --encounters must be 1-3 and --size 9 or 11, got "
                  f"{args.encounters} and {size}\n")  # fmt: skip
    rng = np.random.default_rng(args.seed)
    for _ in range(500):
        text = encounters.draw(args.encounters, rng, size)
        try:
            ref = Sea(text, rules="colreg").reference()
        except ValueError:  # two vessels meet: drawn again
            continue
        if list(ref.s_phases) == list(ref.free_phases):
            sys.stdout.write(text)
            return
    p.exit(2, f"{p.prog}: error: no encounter sea of {args.encounters} vessels fits in 500 draws\n")


if __name__ == "__main__":
    main()
