"""Encounter seas for the rules of the road (beyond/colreg.py): the Imazu suite, and draws like it.

Imazu (1987) set out 22 encounters of an own ship with one to four target ships, the benchmark
of COLREG collision avoidance (Woerner et al. 2019, Sawada et al. 2021). Here each is a sea in
beyond/sea.py's format: open water, the USV crossing the chart from S (the bottom row's middle)
to G (the top row's middle), and each target vessel on a one-way lane that, both held on
course, brings it to the USV's track in the step the USV gets there from S in phase 0:
- head-on: southbound down the USV's column, or one column to either side;
- give-way: a westbound lane across the track, the vessel coming from the USV's starboard;
- stand-on: an eastbound lane across the track, the vessel coming from the USV's port side.
Overtaking cannot be written: every vessel moves one cell a step, as the USV does, so no one
closes from astern. The cases of Imazu's set whose targets overtake or are overtaken keep their
other targets here, and the one whose only target is overtaken is left out (docs/colreg.md).
Every lane has one vessel every PERIOD steps, so the USV meets it in some start phases only.

    python maps/encounters.py maps/seas/imazu              # writes the suite's files
    python maps/generate.py --encounters 2 --seed 1        # a held-out encounter sea (2 vessels)
"""

import sys
from pathlib import Path

SIZE = 9  # cells per side of the suite's charts
PERIOD = 12  # a lane's vessel enters every PERIOD steps: the sea's period
# Imazu's 22 cases as kinds of encounter: (name, [(kind, the row where it meets the USV's
# track, its column offset for head-on)]). "overtaking" cannot be written on the grid (above).
IMAZU = [
    ("head-on", [("head-on", 4, 0)]),
    ("crossing from starboard", [("give-way", 4, 0)]),
    ("overtaking", [("overtaking", 4, 0)]),
    ("crossing from port", [("stand-on", 4, 0)]),
    ("head-on and crossing from starboard", [("head-on", 3, 0), ("give-way", 5, 0)]),
    ("head-on and crossing from port", [("head-on", 3, 0), ("stand-on", 5, 0)]),
    ("crossing from both sides", [("give-way", 4, 0), ("stand-on", 2, 0)]),
    ("two crossing from starboard", [("give-way", 5, 0), ("give-way", 3, 0)]),
    ("two crossing from port", [("stand-on", 5, 0), ("stand-on", 3, 0)]),
    ("overtaking and crossing from starboard", [("overtaking", 4, 0), ("give-way", 4, 0)]),
    ("overtaking and crossing from port", [("overtaking", 4, 0), ("stand-on", 4, 0)]),
    ("head-on to starboard and crossing from port", [("head-on", 4, 1), ("stand-on", 2, 0)]),
    ("head-on and two crossing from starboard",
     [("head-on", 2, 0), ("give-way", 5, 0), ("give-way", 3, 0)]),
    ("head-on and crossing from both sides",
     [("head-on", 2, 0), ("give-way", 5, 0), ("stand-on", 4, 0)]),
    ("three crossing from starboard", [("give-way", 6, 0), ("give-way", 4, 0), ("give-way", 2, 0)]),
    ("three crossing from port", [("stand-on", 6, 0), ("stand-on", 4, 0), ("stand-on", 2, 0)]),
    ("two from starboard and one from port",
     [("give-way", 6, 0), ("stand-on", 4, 0), ("give-way", 2, 0)]),
    ("one from starboard and two from port",
     [("stand-on", 6, 0), ("give-way", 4, 0), ("stand-on", 2, 0)]),
    ("head-on to port and two crossing",
     [("head-on", 3, -1), ("give-way", 5, 0), ("stand-on", 2, 0)]),
    ("overtaking, head-on and crossing from starboard",
     [("overtaking", 4, 0), ("head-on", 3, 0), ("give-way", 5, 0)]),
    ("overtaking and crossing from both sides",
     [("overtaking", 4, 0), ("give-way", 5, 0), ("stand-on", 3, 0)]),
    ("head-on and three crossing",
     [("head-on", 2, 0), ("give-way", 6, 0), ("stand-on", 4, 0), ("give-way", 3, 0)]),
]  # fmt: skip
KINDS = ("head-on", "give-way", "stand-on")  # what a grid of one speed can write


def lane(kind, row, offset, size=SIZE, period=PERIOD):
    """The lane line of one target vessel that meets the USV at (row, the middle column) if both
    hold course from phase 0; offset: a head-on vessel's column, from the USV's (+ = starboard)."""
    mid, last = size // 2, size - 1
    arrive = last - row  # the step at which the USV, one cell a step up from S, is at `row`
    if kind == "give-way":  # westbound from the east edge: at the middle column at `arrive`
        return f"lane {row},{last} {row},0 oneway every {period} at {(arrive - (last - mid)) % period}"
    if kind == "stand-on":  # eastbound from the west edge
        return f"lane {row},0 {row},{last} oneway every {period} at {(arrive - mid) % period}"
    if kind == "head-on":  # southbound from row 1 (row 0 holds G)
        return (f"lane 1,{mid + offset} {last - 1},{mid + offset} oneway every {period} at "
                f"{(arrive - (row - 1)) % period}")  # fmt: skip
    raise ValueError(f"a grid of one speed cannot write an encounter of kind {kind!r}")


def encounter_sea(name, vessels, size=SIZE, period=PERIOD):
    """The text of an encounter sea: the chart, S and G, and one lane per writable vessel."""
    mid = size // 2
    rows = [["."] * size for _ in range(size)]
    rows[size - 1][mid], rows[0][mid] = "S", "G"
    lines = ["".join(row) for row in rows]
    lines.append(f"# {name}: the USV crosses the chart from S to G; each vessel, held on course,")
    lines.append("# meets it on its track if it sets out in phase 0")
    skipped = [v for v in vessels if v[0] not in KINDS]
    if skipped:
        lines.append(f"# {len(skipped)} overtaking vessel(s) of the case left out: one speed")
    lines += [lane(kind, row, offset, size, period) for kind, row, offset in vessels
              if kind in KINDS]  # fmt: skip
    return "\n".join(lines) + "\n"


def draw(n_vessels, rng, size=SIZE, period=PERIOD):
    """A held-out encounter sea of n_vessels drawn kinds, meeting rows and head-on offsets; at
    most one head-on vessel, and no two vessels meeting the track in one row."""
    kinds = list(rng.choice(KINDS, size=n_vessels))
    while kinds.count("head-on") > 1:
        kinds[kinds.index("head-on")] = str(rng.choice(KINDS[1:]))
    rows = rng.choice(range(2, size - 2), size=n_vessels, replace=False)
    vessels = [(str(k), int(r), int(rng.integers(-1, 2)) if k == "head-on" else 0)
               for k, r in zip(kinds, rows)]  # fmt: skip
    name = " and ".join(f"{k} (row {r})" for k, r, _ in vessels)
    return encounter_sea(f"drawn: {name}", vessels, size, period)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        sys.exit("usage: python maps/encounters.py DIR  (writes the Imazu suite's files to DIR)")
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    for number, (name, vessels) in enumerate(IMAZU, start=1):
        if not any(kind in KINDS for kind, _, _ in vessels):
            continue  # nothing a grid of one speed can write
        slug = name.replace(",", "").replace(" ", "_")
        (out / f"{number:02d}_{slug}.txt").write_text(encounter_sea(f"Imazu {number}, {name}", vessels))


if __name__ == "__main__":
    main()
