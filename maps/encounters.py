"""Encounter seas for the rules of the road (beyond/colreg.py): Imazu's 22 encounters, and draws.

Imazu (1987) set out 22 encounters of an own ship with one to three target ships, the benchmark
of COLREG collision avoidance; the table here is the one Sawada et al. (2021) give, as public
implementations transcribe it (for example MarWaltz/TUD_RL, tud_rl/envs/_envs/MMG_Imazu.py):
each target's course in degrees (0 north, clockwise), the own ship heading north, and every
target reaching the own ship's closest point of approach at one point at one time.

On the grid (SIZE x SIZE cells, S the bottom row's middle, G the top row's, the USV heading up,
one cell a step) the meeting point is the chart's centre, reached in SIZE // 2 steps from S in
phase 0, and each target is a one-way lane from the chart's edge to its edge:
- a course the grid can sail: 90 and 270 along a row; 45, -45, -135 as a 45 degree staircase;
  a course within 30 degrees of north (10, 15, 30, and their negatives) as a 2:1 staircase,
  two rows to a column (27 degrees), the nearest the grid sails to them: a course nearer north
  would never meet a vessel of the own ship's speed sailing beside it, and a steeper staircase
  through the centre of a 9 x 9 chart passes within a cell of S or G;
- head-on (180) and overtaken (0, a slower vessel: `pace 2`, a cell every two steps) on a
  straight lane beside the own ship's line, which holds S and G: the column next to it, from
  the chart's edge to its edge (to port where it fits: held on course the two pass port to
  port, one cell apart, inside the safe distance, so the own ship must alter), and so straight
  wherever it meets the own ship: its course is the published one from the start;
- all targets at one point at one time is one cell for several vessels, which the grid does
  not allow: each target after the first meets the own ship at the nearest cell and step to
  the centre (one cell or one step off) at which no two vessels ever meet or pass through
  each other, no two sail one track, and no vessel comes within AWAY cells of S or G (the
  lanes beside the line within one).
Every lane has one vessel every PERIOD steps, so the USV meets the encounter as published when
it sets out in phase 0, and other encounters of the same vessels in the other phases.

    python maps/encounters.py maps/seas/imazu              # writes the suite's files
    python maps/generate.py --encounters 2 --seed 1        # a held-out encounter sea (2 vessels)
"""

import sys
from pathlib import Path

SIZE = 9  # cells per side of the suite's charts
PERIOD = 24  # a lane's vessel enters every PERIOD steps (the sea's period): at most one at a time
SLOW = "0 slow"  # an overtaken target: course 0, slower than the own ship
AWAY = 2  # no crossing vessel comes nearer S or G than this (the lanes beside the line: 1)
# Imazu's 22 encounters (Sawada et al. 2021): (name, each target's course in degrees).
IMAZU = [
    ("head-on", [180]),
    ("crossing from starboard", [-90]),
    ("overtaking", [SLOW]),
    ("crossing from port", [45]),
    ("head-on and crossing from starboard", [180, -90]),
    ("two crossing from starboard", [-10, -45]),
    ("overtaking and crossing from starboard", [SLOW, -45]),
    ("head-on and crossing from starboard, again", [180, -90]),
    ("two crossing from starboard, fine and broad", [-30, -90]),
    ("crossing from starboard and from port", [-90, 15]),
    ("crossing from port and from starboard", [90, -30]),
    ("head-on and two crossing from starboard", [180, -45, -10]),
    ("head-on and two crossing from port", [180, 10, 45]),
    ("three crossing from starboard", [-10, -45, -90]),
    ("overtaking and two crossing from starboard", [SLOW, -45, -90]),
    ("two crossing from port and one from starboard", [45, 90, -90]),
    ("overtaking, crossing from port and from starboard", [SLOW, 10, -45]),
    ("three crossing from starboard, one from ahead", [-135, -15, -30]),
    ("crossing from port and two from starboard", [15, -15, -135]),
    ("overtaking and two crossing from starboard, fine", [SLOW, -15, -90]),
    ("crossing from starboard, port and starboard", [-15, 15, -90]),
    ("overtaking and two crossing from starboard, again", [SLOW, -45, -90]),
]
# The published kind of each course, the own ship heading north (COLREG Rules 13-15).
PUBLISHED = {180: "head-on", SLOW: "overtaking"}
# The grid's course for each published one: (row step, column step) per unit of the line.
GRID_COURSE = {90: (0, 1), -90: (0, -1), 45: (-1, 1), -45: (-1, -1), -135: (1, -1)}
GRID_COURSE.update({d: (-2, 1) for d in (10, 15, 30)})  # the finest course that meets, below
GRID_COURSE.update({d: (-2, -1) for d in (-10, -15, -30)})
GRID_DEGREES = {(0, 1): "90", (0, -1): "270", (-1, 1): "45", (-1, -1): "315", (1, -1): "225",
                (-2, 1): "27", (-2, -1): "333"}


def published_kind(course):
    """A target's COLREG kind as published: head-on, overtaking, or crossing from the side its
    course comes from (a course to the east comes from port)."""
    if course in PUBLISHED:
        return PUBLISHED[course]
    return "crossing from port" if 0 < course < 180 else "crossing from starboard"


def _edge_line(m, step, size):
    """Waypoints of a straight or staircase lane along `step` through cell m, from the chart's
    edge to its edge: as far back and on as whole steps stay on the chart, and one clipped
    step more where that stops short of the edge."""

    def far(sign):
        k = 0
        while all(0 <= m[i] + sign * (k + 1) * step[i] < size for i in (0, 1)):
            k += 1
        end = tuple(m[i] + sign * k * step[i] for i in (0, 1))
        if any(v in (0, size - 1) for v in end):
            return [end]
        return [end, tuple(min(max(end[i] + sign * step[i], 0), size - 1) for i in (0, 1))]

    back, on = far(-1), far(1)
    return list(reversed(back)) + [m] + on


def _line_lane(m, course, size):
    """The waypoints of a target's lane through cell m for a course on the grid: head-on and
    overtaken targets down or up m's column, from the chart's edge to its edge."""
    last = size - 1
    if course == 180:  # down: in at the top edge, out at the bottom
        return [(0, m[1]), (last, m[1])]
    if course == SLOW:  # up: in at the bottom edge, out at the top
        return [(last, m[1]), (0, m[1])]
    return _edge_line(m, GRID_COURSE[course], size)


def _cells(waypoints):
    from beyond.sea import _staircase

    cells = [waypoints[0]]
    for a, b in zip(waypoints, waypoints[1:]):
        cells += _staircase(a, b)
    return cells


def lane(course, meet, when, size=SIZE, period=PERIOD):
    """The lane line of a target on `course` that is at cell `meet` in step `when` (from phase 0)."""
    pace = 2 if course == SLOW else 1
    waypoints = _line_lane(meet, course, size)
    cells = _cells(waypoints)
    i = cells.index(meet) * pace  # the step, after entering, at which it is at `meet`
    points = " ".join(f"{r},{c}" for r, c in waypoints)
    tail = f" pace {pace}" if pace > 1 else ""
    return f"lane {points} oneway every {period} at {(when - i) % period}{tail}"


def _tries(size):
    """(meeting cell, step) for a target, the centre first, then one cell or one step off."""
    mid = size // 2
    near = [(0, 0, 0)] + [(dr, dc, 0) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
    near += [(0, 0, dt) for dt in (-1, 1)] + [(dr, 0, dt) for dr in (-1, 1) for dt in (-1, 1)]
    return [((mid + dr, mid + dc), mid + dt) for dr, dc, dt in near]


def _clearance(course):
    """The fewest cells a target's vessel passes S or G by: one for the lanes beside the own
    ship's line and the 2:1 staircases (which cannot keep two on a 9 x 9 chart), AWAY else."""
    return 1 if course in (180, SLOW) or GRID_COURSE[course][0] == -2 else AWAY


def _nearest(sea, *cells):
    """The closest any vessel of the sea ever comes to any of `cells` (Chebyshev)."""
    return min(max(abs(v[0] - c[0]), abs(v[1] - c[1])) for c in cells
               for phase in sea.occupied for v in phase)  # fmt: skip


def encounter_sea(name, courses, size=SIZE, period=PERIOD):
    """The text of an encounter sea: the chart, S and G, and one lane per target, each placed
    at the first of _tries at which the sea is valid. Returns (text, placements)."""
    from beyond.sea import Sea

    mid = size // 2
    rows = [["."] * size for _ in range(size)]
    rows[size - 1][mid], rows[0][mid] = "S", "G"
    head = ["".join(row) for row in rows]
    head.append(f"# {name}: the USV sails from S to G heading up; every target, held on course,")
    head.append("# meets it at the centre, or one cell or one step off, if it sets out in phase 0")
    lanes, placed, tracks = [], [], []
    for course in courses:
        for meet, when in _tries(size):
            line = lane(course, meet, when, size, period)
            track = set(_cells(_line_lane(meet, course, size)))
            if track in tracks:
                continue  # one track per target
            try:
                Sea("\n".join(head + lanes + [line]) + "\n")
            except ValueError:  # two vessels meet, pass through each other, or S is doomed
                continue
            alone = Sea("\n".join(head + [line]) + "\n")
            if _nearest(alone, (size - 1, mid), (0, mid)) < _clearance(course):
                continue  # the vessel would pass S or G too close
            if course not in (180, SLOW) and _nearest(alone, (size - 1, mid)) < AWAY:
                continue  # a crossing vessel keeps AWAY cells from S at least
            lanes.append(line)
            tracks.append(track)
            placed.append((course, meet, when))
            break
        else:
            raise ValueError(f"{name}: no placement of the target on course {course} fits")
    return "\n".join(head + lanes) + "\n", placed


def lanes_by_cell(text):
    """{(phase, cell): the number of the lane whose vessel is there} of an encounter sea."""
    from beyond.sea import Sea

    lines = text.splitlines()
    chart, lane_of = [line for line in lines if not line.startswith("lane ")], {}
    for j, line in enumerate(line for line in lines if line.startswith("lane ")):
        for t, cells in enumerate(Sea("\n".join(chart + [line]) + "\n").occupied):
            lane_of.update({(t, cell): j for cell in cells})
    return lane_of


def classified(text):
    """{lane number: the kind its vessel's encounter begins as} along the straight route up from
    S in phase 0 (the first encounter with a vessel of each lane)."""
    from beyond.colreg import Rules
    from beyond.sea import Sea, SeaConfig

    lane_of = lanes_by_cell(text)
    sea = Sea(text)  # the rules read on their own: the planner's search is not needed here
    rules = Rules(sea, SeaConfig.safe)
    cell, course, found = sea.start, sea.start_heading, {}
    obligations = tuple(sorted(rules.fresh(cell, 0, course)))
    for t in range(sea.height - 1):
        for x, kind, _, _ in obligations:
            found.setdefault(lane_of[(t % sea.period, x)], kind)
        to = (cell[0] - 1, cell[1])
        course, obligations, _ = rules.advance(cell, t % sea.period, course, obligations, 0, to)
        cell = to
    return found


def draw(n_vessels, rng, size=SIZE, period=PERIOD):
    """A held-out encounter sea of n_vessels targets with courses drawn from the suite's, at most
    one of them on the own ship's line (head-on or overtaken)."""
    on_line = [180, SLOW]
    crossing = sorted({c for _, cs in IMAZU for c in cs} - set(on_line))
    picked = [crossing[i] for i in rng.choice(len(crossing), size=n_vessels, replace=False)]
    if rng.random() < 0.5:  # one of them meets the USV on its own line instead
        picked[0] = on_line[rng.integers(2)]
    name = "drawn: " + ", ".join(str(c) for c in picked)
    return encounter_sea(name, picked, size, period)[0]


def slug(number, name):
    return f"{number:02d}_" + name.replace(",", "").replace(" ", "_")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        sys.exit("usage: python maps/encounters.py DIR  (writes the Imazu suite's files to DIR)")
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    for number, (name, courses) in enumerate(IMAZU, start=1):
        text, _ = encounter_sea(f"Imazu {number}, {name}", courses)
        (out / f"{slug(number, name)}.txt").write_text(text)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    main()
