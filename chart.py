"""The chart: the map format of the paper's grid world (section III-C), its four maps, and BFS.

A map is text, one row a line: 'S' the start, 'G' the target point, '#' an obstacle (the paper's
black blocks), '.' open water. `parse_layout` reads it into a grid of obstacles (True) and the
two cells, naming the line and column of anything malformed; `bfs` finds the shortest route,
the optimum every greedy route is judged against (env.GridWorld.judge).

    grid, start, goal = parse_layout(MAPS[2])
    route = bfs(grid, start, goal)  # [(9, 0), (8, 0), ...]: 18 moves
"""

from collections import deque

import numpy as np

MOVES = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])  # (4, 2) row/col offset of up, down, left, right
MAP_CHARS = set("SG#.")
MAX_SIDE = 64  # largest supported map side: a 64 x 64 one-hot input is already 4096 wide

# Four 10 x 10 maps with distinct target points. Each needs detours: its BFS route is longer than
# the Manhattan distance from S to G, so heading straight for the target fails. Map 3 has the
# longest route and the most turns, as map 3 is the hardest in the paper's tables.
MAPS = {
    1: """
S.........
..........
..........
...##.....
...##.....
..........
..........
......###.
......#G..
......#...
""",
    2: """
......#...
......#.G.
......###.
..........
..........
..##......
...#......
...#......
..........
S.........
""",
    3: """
S.........
..........
..........
..........
########..
....#.....
....#.....
..G.#.....
..........
..........
""",
    4: """
........S.
..........
..######..
..#....#..
..#.G..#..
..#....#..
..#....#..
.......#..
.......#..
..........
""",
}


def parse_layout(text, source="layout"):
    """Parse a map in the ASCII format of MAPS.

    Returns (grid, start, goal): grid is a bool array (H, W), True = obstacle; start and goal are
    (row, col). Blank lines at the ends and trailing whitespace are ignored. Raises ValueError
    naming `source`, the line and the column for anything malformed or unsolvable.
    """
    lines = [line.rstrip() for line in text.splitlines()]
    first = 0
    while first < len(lines) and not lines[first]:
        first += 1
    while lines and not lines[-1]:
        lines.pop()
    rows = lines[first:]
    if not rows:
        raise ValueError(f"{source}: the map is empty (expected rows of 'S', 'G', '#', '.')")
    width = len(rows[0])
    if len(rows) > MAX_SIDE or width > MAX_SIDE:
        raise ValueError(
            f"{source}: the map is {len(rows)} x {width}; the largest supported is "
            f"{MAX_SIDE} x {MAX_SIDE}"
        )
    starts, goals = [], []
    for r, row in enumerate(rows):
        where = f"{source}, line {first + r + 1}"
        if len(row) != width:
            raise ValueError(f"{where}: row has {len(row)} cells, the first row has {width}")
        for c, ch in enumerate(row):
            if ch not in MAP_CHARS:
                raise ValueError(
                    f"{where}, column {c + 1}: unknown character {ch!r} "
                    "(valid: 'S' start, 'G' goal, '#' obstacle, '.' open water)"
                )
            if ch == "S":
                starts.append((r, c))
            elif ch == "G":
                goals.append((r, c))
    for name, found in (("start 'S'", starts), ("goal 'G'", goals)):
        if len(found) != 1:
            cells = ", ".join(f"line {first + r + 1} column {c + 1}" for r, c in found)
            at = f" at {cells}" if cells else ""
            raise ValueError(f"{source}: expected exactly one {name}, found {len(found)}{at}")
    grid = np.array([[ch == "#" for ch in row] for row in rows])  # (H, W)
    if bfs(grid, starts[0], goals[0]) is None:
        r, c = goals[0]
        raise ValueError(
            f"{source}, line {first + r + 1}, column {c + 1}: the goal is unreachable from the start"
        )
    return grid, starts[0], goals[0]


def bfs(grid, start, goal):
    """Shortest route from start to goal as a list of cells (start included), or None."""
    height, width = grid.shape
    parent = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1]
        for dr, dc in MOVES:
            nxt = (cell[0] + dr, cell[1] + dc)
            if 0 <= nxt[0] < height and 0 <= nxt[1] < width and not grid[nxt] and nxt not in parent:
                parent[nxt] = cell
                queue.append(nxt)
    return None


def read_map_file(path):
    """The text of a map file; ValueError (one line) if it cannot be read or is not text."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise ValueError(f"{path}: cannot read map file ({e.strerror or e})") from None
    if b"\0" in raw:
        raise ValueError(f"{path}: not a map file (binary content)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a map file (not UTF-8 text)") from None
    return text
