"""A dynamic sea: vessels on traffic lanes and currents on top of a map (the paper's section V).

The paper's environment is static; its section V names the next step, "a complex and changing
ocean environment". A Sea is a GridWorld (env.py) with two additions:
- traffic: scripted vessels on lanes (there and back, round a loop, or a one-way stream that
  vessels enter and leave), one cell per step, never giving way (the USV is always the
  give-way vessel). The vessels' cells are a function of the phase t mod P, with the sea's
  period P at most MAX_PERIOD, so the world is a finite MDP over (cell, phase);
- currents: cells where, after its own move, the USV is set one more cell in the current's
  direction with probability p (p = 1: deterministic); never onto land, off the map or off G.
and an optional fifth action, STAY (stay="yes"; the paper's four moves remain the default), and
optional rules of the road (rules="colreg", colreg.py): the USV's course and the encounters in
force join the state, and a move that breaks a rule of the road (COLREG Rules 8, 13, 14, 15, 17)
costs colreg.REWARD_VIOLATION (the episode goes on).

One step from (cell u0, phase phi), in this order:
  1. own move: GridWorld.move (the static rules: obstacles, the edge, reaching G ends it; no
     lane may cross S or G, so no vessel is ever there): u0 -> m;
  2. drift: in a current, one more cell with probability p: m -> u1 (no drift: u1 = m);
  3. vessels move: phase phi -> phi + 1 (mod P);
  4. collision: the USV ends in a vessel's cell, or swaps cells with a vessel on either leg of
     its step (a vessel goes m -> u0 while the USV moves u0 -> m, or u1 -> m while it drifts
     m -> u1): reward -10 and the episode ends. Entering the cell a vessel has just left is no
     collision, nor is a vessel ending in m after the USV has drifted on. A collision and G in
     one step: the collision counts;
  5. goal: at G, +10 and the episode ends, unless step 1 bumped (then -10 stays).
The step's reward is -10 if either collision rule of steps 1 or 4 applied, else +10 at G, else 0.

The observation (phase=): the location in the map's encoding followed by a one-hot phase
("onehot", Markov: the exact state), by the phase and a radar of the vessels around the USV
("radar", the default: still a function of the state, and what lets the network generalise
over phases; docs/deviations.md), or the location alone ("none", the control that
cannot tell one phase from another). The text format of lanes and currents is in `parse_sea`;
plan.py holds the exact reference (time-expanded search, value iteration), and `judge` asks
plan.judge how a greedy policy does against it. Vessels with known
periodic tracks are the setting of space-time A* (Silver 2005) and safe-interval path planning
(Phillips and Likhachev 2011); the swap rule is multi-agent path finding's edge conflict.

    sea = Sea.from_file("maps/seas/harbour_12.txt", stay="yes")
    obs, info = sea.reset(seed=0); obs, reward, terminated, truncated, info = sea.step(STAY)
"""

import math
import re
from dataclasses import dataclass

import numpy as np

from beyond.colreg import HEADING_NAMES, N_FEATURES, REWARD_VIOLATION, RULE_NAMES, Rules
from env import MOVES, REWARD_COLLISION, REWARD_GOAL, EnvConfig, GridWorld
from settings import AT_LEAST_1, names, setting

STAY = 4  # the fifth action, with stay="yes"
MAX_PERIOD = 24  # the longest period of the traffic: P phases, so H * W * P states
DIRECTIONS = {"up": 0, "down": 1, "left": 2, "right": 3}  # a current's set, as env's actions
PHASE_OBS = ("onehot", "radar", "none")
RADAR = 2  # radar="...": the vessels within this many cells of the USV (a 5 x 5 window)
_MAP_ROW = re.compile(r"[SG#.]+")


@dataclass(frozen=True)
class SeaConfig(EnvConfig):
    """A Sea's settings: env.EnvConfig's and two of its own."""

    phase: str = setting("radar", "the input beside the location: the phase one-hot, the "
                         "phase and a radar of nearby vessels, or none", choices=PHASE_OBS)  # fmt: skip
    stay: str = setting("no", "a fifth action, STAY (dynamic seas only)", choices=("no", "yes"))
    rules: str = setting("off", "the rules of the road: COLREG Rules 8, 13, 14, 15 and 17 judged on "
                         "the whole route, each violation costing -10 (dynamic seas only; "
                         "beyond/colreg.py)", choices=("off", "colreg"))  # fmt: skip
    safe: int = setting(2, "with the rules of the road: the closest approach in cells (Chebyshev) "
                        "a compliant pass keeps to a vessel (Rule 8)", AT_LEAST_1)  # fmt: skip


SEA_SETTINGS = tuple(n for n in names(SeaConfig) if n not in names(EnvConfig))  # phase ... safe


# ------------------------------------------------------------------------- the text format
def parse_sea(text, source="sea"):
    """Split a sea file into its map (env.parse_layout's format) and its traffic and currents.

    The map comes first: its rows hold only 'S', 'G', '#' and '.'. The first line with anything
    else (a word, a space) begins the sea, one item per line (0-based row,col; '#' followed by a
    space starts a comment, on a line of its own or after an item):
        lane R,C R,C ... back|loop [at K ...]
            a vessel's track through the waypoints, along rows and columns, one cell per step;
            "back": there and back (period 2 * (cells - 1)); "loop": round to the first
            waypoint again (period = cells). "at K": a vessel that starts K steps along the
            track, 0 <= K < the period (several K: several vessels; default one vessel at 0).
        lane R,C R,C ... oneway every K [at J ...]
            a stream in one direction (a traffic separation scheme): a vessel enters at the
            first waypoint at every phase J (mod K; default 0), moves one cell a step along
            the track and leaves after its last cell; the lane's period is K, 1 <= K <= 24,
            0 <= J < K. A vessel entering or leaving swaps with no one.
        ... pace N   (after any lane)
            slower vessels: each holds every cell of its track N steps (default 1), so the
            period of a back or loop lane is N times as long. Two waypoints that share no row
            or column are joined by a staircase of row and column steps, the nearest the grid
            has to the straight line (at 45 degrees: a row step, then a column step).
        heading up|down|left|right
            the USV's heading at S, which the rules of the road read (default: toward G, along
            the axis on which G is farther, rows first on a tie).
        current R,C R,C up|down|left|right [p]
            the rectangle between two corners sets the USV one cell per step with probability
            p (default 1).
    Returns (map text, lanes, currents, heading): lanes a list of (line, cells, kind, period,
    offsets, legs) (cells: one period of the vessel for back and loop, the stream's track for
    oneway, each cell repeated `pace` times; legs[i]: the sign (dr, dc) of the leg between
    waypoints the vessel sails on from cells[i], its course there), currents a list of (line, (r0, c0, r1, c1), direction, p),
    heading the USV's (an action 0-3) or None. Raises ValueError naming the line.
    """
    lines = text.splitlines()
    first = next(
        (
            i
            for i, line in enumerate(lines)
            if line.strip() and not _MAP_ROW.fullmatch(line.rstrip())
        ),
        len(lines),
    )
    lanes, currents, heading = [], [], None
    for i in range(first, len(lines)):
        words = re.split(r"#(\s|$)", lines[i])[0].split()
        where = f"{source}, line {i + 1}"
        if not words:
            continue
        if words[0] == "lane":
            lanes.append((i + 1, *_parse_lane(words[1:], where)))
        elif words[0] == "current":
            currents.append((i + 1, *_parse_current(words[1:], where)))
        elif words[0] == "heading":
            if len(words) != 2 or words[1] not in HEADING_NAMES or heading is not None:
                raise ValueError(f"{where}: the USV's heading is one line 'heading "
                                 f"{'|'.join(HEADING_NAMES)}'")  # fmt: skip
            heading = HEADING_NAMES.index(words[1])
        else:
            raise ValueError(f"{where}: {words[0]!r} is neither a map row ('S', 'G', '#', '.') nor "
                             "a sea item (lane, current, heading, '# ' comment)")  # fmt: skip
    return "\n".join(lines[:first]), lanes, currents, heading


def _cell(word, where):
    m = re.fullmatch(r"(\d+),(\d+)", word)
    if not m:
        raise ValueError(f"{where}: expected a cell as row,col (e.g. 3,0), got {word!r}")
    return int(m[1]), int(m[2])


def _parse_lane(words, where):
    form = ("'lane R,C R,C ... back|loop [at K ...] [pace N]' or 'lane R,C R,C ... oneway every K "
            "[at J ...] [pace N]'")
    kinds = [k for k, w in enumerate(words) if w in ("back", "loop", "oneway")]
    if len(kinds) != 1:
        raise ValueError(f"{where}: a lane is {form}")
    k = kinds[0]
    waypoints, kind, rest = [_cell(w, where) for w in words[:k]], words[k], words[k + 1 :]
    if len(waypoints) < 2:
        raise ValueError(f"{where}: a lane needs at least two waypoints")
    pace = 1
    if "pace" in rest:
        at = rest.index("pace")
        if at != len(rest) - 2 or not rest[-1].isdigit() or int(rest[-1]) < 1:
            raise ValueError(f"{where}: 'pace N' ends a lane, N a whole number 1 or more")
        pace, rest = int(rest[-1]), rest[:at]
    every = None
    if kind == "oneway":
        if len(rest) < 2 or rest[0] != "every" or not re.fullmatch(r"-?\d+", rest[1]):
            raise ValueError(
                f"{where}: a one-way lane is 'lane R,C R,C ... oneway every K [at J ...]'"
            )
        every, rest = int(rest[1]), rest[2:]
        if not 1 <= every <= MAX_PERIOD:
            raise ValueError(f"{where}: 'every {every}': K must be 1-{MAX_PERIOD} (a vessel enters "
                             f"every K steps; {MAX_PERIOD} is the longest period)")  # fmt: skip
    offsets = [0]
    if rest:
        if rest[0] != "at" or len(rest) < 2 or not all(w.isdigit() for w in rest[1:]):
            raise ValueError(f"{where}: after {kind} expected 'at K ...', got {' '.join(rest)!r}")
        offsets = [int(w) for w in rest[1:]]
    stops = waypoints + ([waypoints[0]] if kind == "loop" else [])
    track, legs = [waypoints[0]], []  # legs[i]: the leg the vessel leaves track[i] by
    for (r0, c0), (r1, c1) in zip(stops, stops[1:]):
        leg = ((r1 > r0) - (r1 < r0), (c1 > c0) - (c1 < c0))
        steps = _staircase((r0, c0), (r1, c1))
        track += steps
        legs += [leg] * len(steps)
    legs.append(legs[-1] if legs else (0, 0))  # the last cell: the leg it came by
    if kind == "loop":
        track.pop()  # the last cell is the first again
        legs.pop()
    cycle = track + track[-2:0:-1] if kind == "back" else track  # one period, or the stream
    if kind == "back":  # and back again: each leg the other way
        into = [legs[0]] + legs[:-1]  # the leg each cell was reached by
        legs = legs[:-1] + [(-r, -c) for r, c in into[:0:-1]]
    if len(set(track)) < len(track) or len(cycle) < 2:
        raise ValueError(f"{where}: a lane's track must not cross itself or stand still")
    cycle = [cell for cell in cycle for _ in range(pace)]  # a slower vessel holds each cell
    legs = [leg for leg in legs for _ in range(pace)]
    period = every or len(cycle)
    for k in offsets:
        if k >= period:
            raise ValueError(f"{where}: 'at {k}' is at or beyond the lane's period {period} "
                             f"(K must be 0-{period - 1})")  # fmt: skip
    if len(set(offsets)) < len(offsets):
        twice = next(k for k in offsets if offsets.count(k) > 1)
        raise ValueError(f"{where}: 'at {twice}' is given twice: two vessels of the lane would "
                         "meet in every cell of it")  # fmt: skip
    return cycle, kind, period, offsets, legs


def _staircase(a, b):
    """The cells after `a` up to `b`, one row or column step at a time: along a row or column a
    straight run; otherwise the staircase nearest the straight line, the step whose midpoint the
    line reaches first (a row step on a tie: at 45 degrees, a row step and then a column step)."""
    (r, c), (r1, c1) = a, b
    n_r, n_c = abs(r1 - r), abs(c1 - c)
    dr, dc = (r1 > r) - (r1 < r), (c1 > c) - (c1 < c)
    cells, rows, cols = [], 0, 0
    while rows < n_r or cols < n_c:
        if cols == n_c or (rows < n_r and (rows + 0.5) * n_c <= (cols + 0.5) * n_r):
            rows, r = rows + 1, r + dr
        else:
            cols, c = cols + 1, c + dc
        cells.append((r, c))
    return cells


def _parse_current(words, where):
    if len(words) not in (3, 4) or words[2] not in DIRECTIONS:
        raise ValueError(f"{where}: a current is 'current R,C R,C up|down|left|right [p]'")
    (r0, c0), (r1, c1) = _cell(words[0], where), _cell(words[1], where)
    try:
        p = float(words[3]) if len(words) == 4 else 1.0
    except ValueError:
        p = math.nan
    if not 0 < p <= 1:
        raise ValueError(f"{where}: a current's probability must be above 0 and at most 1")
    return (min(r0, r1), min(c0, c1), max(r0, r1), max(c0, c1)), DIRECTIONS[words[2]], p


def _vessels_of(cycle, kind, period, k, t):
    """The vessels of one 'at k' of a lane in phase t: [(cell, its cell one phase earlier, or
    None if it has just entered, its place in the cycle)].

    back, loop: one vessel, k steps along its cycle at phase 0. oneway: a vessel is at the
    stream's i-th cell at phase t if it entered i steps earlier, at a phase = k (mod period).
    """
    if kind != "oneway":
        return [(cycle[(k + t) % period], cycle[(k + t - 1) % period], (k + t) % period)]
    return [(cycle[i], cycle[i - 1] if i else None, i)
            for i in range(len(cycle)) if (t - i - k) % period == 0]  # fmt: skip


def _lines(source, a, b):
    """Where two vessels of lines a and b clash, for a message."""
    return f"{source}, line {a}" if a == b else f"{source}, lines {min(a, b)} and {max(a, b)}"


def is_sea_text(text):
    """Whether a map file's text has lane or current lines (a Sea), or is a static map."""
    return any(re.match(r"\s*(lane|current)\b", line) for line in text.splitlines())


# ------------------------------------------------------------------------- the sea
class Sea(GridWorld):
    """A GridWorld with traffic and currents (the module docstring gives the step).

    text: a sea in parse_sea's format. settings: SeaConfig's fields (EnvConfig's, phase, stay).
    position and phase together are the state; reset() draws the start phase.
    """

    Settings = SeaConfig
    kind = "sea"
    episode_gif = "sea.gif"  # --animate's episode: the USV among the moving vessels

    def __init__(self, text, *, source=None, **settings):
        self.source = source = source or "sea"
        map_text, lanes, currents, heading = parse_sea(text, source)
        super().__init__(map_text, source=source, **settings)
        phase = self.settings.phase
        self.phase_obs, self.n_actions = phase, 5 if self.settings.stay == "yes" else 4
        H, W = self.height, self.width
        self._lay_traffic(lanes, source)
        self._lay_currents(currents, source)
        window = (2 * RADAR + 1) ** 2
        self.obs_dim += {"onehot": self.period, "radar": self.period + 2 * window, "none": 0}[phase]
        self.start_heading = self._toward_goal() if heading is None else heading
        if self.settings.rules == "off" and self.settings.safe != SeaConfig.safe:
            raise ValueError(f"safe={self.settings.safe}: the safe distance is a rule of the road; "
                             "give rules='colreg' (--rules colreg) too")  # fmt: skip
        self.rules = Rules(self, self.settings.safe) if self.settings.rules == "colreg" else None
        rows, cols, phases = np.indices((H, W, self.period))
        self._state_obs = self.encode(rows, cols, phases)  # (H, W, P, obs_dim)
        self.phase, self.course, self._reference = None, self.start_heading, None
        self.reference()  # the exact optimum, at once: it refuses a sea whose S is doomed
        if self.rules is not None:  # the course and the encounters in force join the state
            self._base_obs = self._state_obs
            ref = self.reference()
            self.obs_dim += N_FEATURES
            self._state_obs = np.stack([self.observe(*ref.states[s]) for s in range(ref.n_states)])
            # (S, obs_dim): one row per state of plan.Reference, in its order

    def _toward_goal(self):
        """The default heading at S: toward G along the axis on which G is farther (rows on a
        tie), as an action 0-3."""
        dr, dc = self.goal[0] - self.start[0], self.goal[1] - self.start[1]
        if abs(dr) >= abs(dc):
            return 0 if dr < 0 else 1
        return 2 if dc < 0 else 3

    def observe(self, base, course, obligations):
        """The observation of a state with the rules on: the sea's for (cell, phase), then the
        rules' features (colreg.Rules.features: the course, the encounters in force)."""
        P, W = self.period, self.width
        cell, phase = (base // P // W, base // P % W), base % P
        rules = self.rules.features(cell, course, obligations)
        return np.concatenate([self._base_obs[cell + (phase,)], rules])

    def _lay_traffic(self, lanes, source):
        """occupied[phase]: the vessels' cells in that phase; came_from[phase]: {a vessel's cell
        in that phase: its cell one phase earlier, or None if it has just entered}, what the
        swap rule of step 4 asks. vessels: (n, P, 2) for figures, each vessel's (or, on a
        one-way lane, each place in the stream's) cell at each phase, -1 where there is none;
        tracks: each lane's cells, in order; leg[phase]: {a vessel's cell: the sign (dr, dc) of
        the leg of its lane it sails on from there, its course as the lane gives it}."""
        for line, cycle, *_ in lanes:  # the cells first: a lane off the map is off the map
            where = f"{source}, line {line}"
            for r, c in cycle:
                if not (0 <= r < self.height and 0 <= c < self.width):
                    raise ValueError(f"{where}: lane cell {r},{c} is off the {self.height}x"
                                     f"{self.width} map")  # fmt: skip
                if self.grid[r, c]:
                    raise ValueError(f"{where}: lane cell {r},{c} is land ('#')")
                for name, cell in (("start S", self.start), ("goal G", self.goal)):
                    if (r, c) == cell:
                        raise ValueError(f"{where}: the lane crosses the {name} at {r},{c}")
        periods = [period for _, _, _, period, *_ in lanes]
        self.period = P = math.lcm(*periods) if periods else 1
        if P > MAX_PERIOD:
            raise ValueError(
                f"{source}: the lanes' periods {periods} make a period of {P}; "
                f"the largest supported is {MAX_PERIOD}"
            )
        self.occupied = [set() for _ in range(P)]
        self.came_from = [{} for _ in range(P)]
        line_of = [{} for _ in range(P)]  # phase -> {cell: the line of its lane}, for messages
        slots, self.tracks = [], []
        self.leg = [{} for _ in range(P)]  # phase -> {a vessel's cell: its lane's leg there}
        for line, cycle, kind, period, offsets, legs in lanes:
            self.tracks.append(np.array(cycle + (cycle[:1] if kind == "loop" else [])))
            for k in offsets:
                phases = [_vessels_of(cycle, kind, period, k, t) for t in range(P)]
                for t, moves in enumerate(phases):
                    for cell, before, i in moves:
                        if cell in self.occupied[t]:
                            where = _lines(source, line_of[t][cell], line)
                            raise ValueError(f"{where}: two vessels meet at {cell[0]},{cell[1]} in "
                                             f"phase {t}")  # fmt: skip
                        self.occupied[t].add(cell)
                        self.came_from[t][cell], line_of[t][cell] = before, line
                        self.leg[t][cell] = legs[i]
                for j in range(max(len(moves) for moves in phases)):
                    slots.append([moves[j][0] if j < len(moves) else (-1, -1) for moves in phases])
        self.vessels = np.array(slots, dtype=np.int64).reshape(-1, P, 2)  # (n, P, 2)
        for t in range(P):  # two vessels must not pass through each other either
            for cell, before in self.came_from[t].items():
                if before not in (None, cell) and self.came_from[t].get(before) == cell:
                    raise ValueError(
                        f"{_lines(source, line_of[t][before], line_of[t][cell])}: two vessels "
                        f"pass through each other between {before[0]},{before[1]} and "
                        f"{cell[0]},{cell[1]} from phase {(t - 1) % P} to phase {t}"
                    )

    def _lay_currents(self, currents, source):
        """currents: {cell: (the cell the current sets the USV to, probability p)}."""
        H, W = self.height, self.width
        self.currents = {}
        for line, (r0, c0, r1, c1), direction, p in currents:
            if r1 >= H or c1 >= W:
                raise ValueError(f"{source}, line {line}: the current reaches off the {H}x{W} map")
            dr, dc = MOVES[direction]
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    to = (r + dr, c + dc)
                    blocked = not (0 <= to[0] < H and 0 <= to[1] < W) or self.grid[to]
                    if not (self.grid[r, c] or (r, c) == self.goal or blocked):
                        self.currents[(r, c)] = (to, p)  # never onto land, off the map or off G
        self.stochastic = any(p < 1 for _, p in self.currents.values())

    @classmethod
    def from_file(cls, path, **settings):
        """Read a sea from a text file in parse_sea's format."""
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: cannot read sea file ({e})") from None
        return cls(text, source=str(path), **settings)

    def encode(self, row, col, phase=None):
        """Observation of (row, col) in phase; arrays give (..., obs_dim).

        The map's location encoding, then with phase="onehot" a one-hot phase, and with
        phase="radar" also the vessels in the (2 RADAR + 1)^2 window around the USV, now and one
        step ahead (1 = a vessel's cell; a function of the state, so the input stays Markov).
        With the rules on, the observation of a state adds the rules' features after these
        (`observe`).
        """
        location = super().encode(row, col)
        if phase is None or self.phase_obs == "none":
            return location
        parts = [location, np.eye(self.period)[np.asarray(phase)]]
        if self.phase_obs == "radar":
            grids = np.zeros((self.period, self.height + 2 * RADAR, self.width + 2 * RADAR))
            for k, cells in enumerate(self.occupied):
                for r, c in cells:
                    grids[k, r + RADAR, c + RADAR] = 1.0  # (P, H + 2 RADAR, W + 2 RADAR)
            side = 2 * RADAR + 1
            windows = np.lib.stride_tricks.sliding_window_view(grids, (side, side), axis=(1, 2))
            windows = windows.reshape(self.period, self.height, self.width, side * side)
            phase = np.asarray(phase)
            row, col = np.asarray(row), np.asarray(col)
            parts += [windows[phase, row, col], windows[(phase + 1) % self.period, row, col]]
        return np.concatenate(parts, axis=-1)

    # --------------------------------------------------------------------- one step
    def own_move(self, cell, action):
        """Step 1: (cell, reward, terminated) of the USV's own move (STAY: no move, reward 0)."""
        if action == STAY:
            return cell, 0.0, False
        return self.move(cell, action)

    def settle(self, u0, u1, phase, reward=0.0, via=None):
        """Steps 3-5 after the USV went u0 -> u1 in `phase`, through `via` if a current set it
        on (u0 -> via by its own move, via -> u1 by the drift; default: no drift, via = u1):
        (u1, reward, terminated, vessel hit). `reward` is what the own move of step 1 earned
        (GridWorld.move: REWARD_COLLISION after a bump into land or the edge, else 0): a bump
        and G in one step keep the bump's -10."""
        # EXERCISE 10: the swap-aware collision check with moving vessels (paper section V)
        nxt = (phase + 1) % self.period  # step 3: the vessels move to their cells of phase + 1
        via = u1 if via is None else via
        came_from = self.came_from[nxt]  # a vessel's cell in phase + 1 -> its cell in phase
        swapped = came_from.get(u0) == via or came_from.get(via) == u1  # a swap on either leg
        if u1 in self.occupied[nxt] or swapped:  # step 4: the collision counts before the goal
            return u1, REWARD_COLLISION, True, True
        if u1 == self.goal:  # step 5
            return u1, (REWARD_GOAL if reward != REWARD_COLLISION else reward), True, False
        return u1, reward, False, False
        # END EXERCISE

    def outcomes(self, cell, phase, action):
        """Every outcome of one step: [(probability, next cell, reward, terminated, vessel hit)].
        step() applies the same helpers and can have no other outcome (tests/test_plan.py
        checks it); plan.py plans with these."""
        moved, reward, terminated = self.own_move(cell, action)
        if terminated:  # reached G, or hit an obstacle under collision="end"
            return [(1.0, moved, reward, True, False)]
        drifted, p = self.currents.get(moved, (moved, 0.0))
        branches = [(1.0 - p, moved), (p, drifted)] if 0 < p < 1 else [(1.0, drifted)]
        return [(prob, *self.settle(cell, u1, phase, reward, via=moved)) for prob, u1 in branches]

    def route_collides(self, route, phase):
        """Whether following the moves of `route` (cells from S, as a BFS route) from S in
        `phase` meets a vessel; in a random current the likelier outcome is taken."""
        cell = route[0]
        for a, b in zip(route, route[1:]):
            action = [tuple(m) for m in MOVES].index((b[0] - a[0], b[1] - a[1]))
            _, cell, _, done, hit = max(self.outcomes(cell, phase, action), key=lambda o: o[0])
            if hit or done:
                return hit
            phase = (phase + 1) % self.period
        return False

    def reset(self, seed=None, options=None):
        """Start an episode: at S (start="fixed") or at a random open cell (start="random"), in a
        random phase; never in a state from which every action sequence collides (plan.py).
        options={"phase": k}: at S in phase k (an evaluation's start)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        ref = self.reference()
        starts = ref.starts if self.random_start else ref.s_phases
        pick = starts[self.rng.integers(len(starts))]
        if options and "phase" in options:
            self.position, self.phase = self.start, int(options["phase"]) % self.period
        elif self.random_start:
            self.position, self.phase = (int(pick[0]), int(pick[1])), int(pick[2])
        else:
            self.position, self.phase = self.start, int(pick)
        if self.rules is not None:  # at S: the start heading; a random start: a drawn state
            drawn = self.random_start and not (options and "phase" in options)
            self._s = int(pick[3]) if drawn else int(ref.start_ids[self.phase])
            self.course, self.obligations = ref.states[self._s][1:]
        self.steps, self._done = 0, False
        return self._state_obs[self._state()].copy(), self._info(False, False)

    def _base(self):
        """The number of (position, phase) among the sea's H * W * P cells and phases."""
        return (self.position[0] * self.width + self.position[1]) * self.period + self.phase

    def _state(self):
        """The index of the state in the sea's (H, W, P) arrays, or with the rules on its
        number among plan.Reference's states."""
        return self._s if self.rules is not None else self.position + (self.phase,)

    def step(self, action):
        """Apply an action (0-3, or 0-4 with STAY); returns (obs, reward, terminated, truncated,
        info); info has the position, the phase and whether it collided (with a vessel)."""
        valid = isinstance(action, (int, np.integer)) and not isinstance(action, bool)
        if not valid or not 0 <= action < self.n_actions:
            names = "UP, DOWN, LEFT, RIGHT" + (", STAY" if self.n_actions == 5 else "")
            raise ValueError(f"action must be an integer 0-{self.n_actions - 1} ({names}), "
                             f"got {action!r}")  # fmt: skip
        if self.position is None or self._done:
            raise RuntimeError("call reset() to start an episode before step()")
        u0, broken = self.position, 0
        moved, reward, terminated = self.own_move(u0, int(action))
        vessel = False
        if not terminated:
            u1, current = moved, self.currents.get(moved)
            if current is not None and self.rng.random() < current[1]:  # step 2: drift
                u1 = current[0]
            moved, reward, terminated, vessel = self.settle(u0, u1, self.phase, reward, moved)
        if self.rules is not None:  # what the move broke, and the encounters in force after it
            self.course, self.obligations, broken = self.rules.advance(
                u0, self.phase, self.course, self.obligations, int(action), moved, vessel)
        self.position, self.phase = moved, (self.phase + 1) % self.period
        self.steps += 1
        truncated = not terminated and self.steps >= self.max_steps
        self._done = terminated or truncated
        info = self._info(reward == REWARD_COLLISION, vessel)
        if self.rules is None:
            return self._state_obs[self._state()].copy(), reward, terminated, truncated, info
        info["violations"] = [name for i, name in enumerate(RULE_NAMES) if broken >> i & 1]
        reward = min(reward, REWARD_VIOLATION) if broken else reward
        base = self._base()
        if terminated:  # an end (G, a collision) is no state of the search: observed as it is
            return self.observe(base, self.course, self.obligations), reward, True, False, info
        self._s = self.reference().ids[(base, self.course, self.obligations)]
        return self._state_obs[self._s].copy(), reward, terminated, truncated, info

    def _info(self, collision, vessel):
        info = {"position": self.position, "phase": self.phase, "collision": collision,
                "vessel_collision": vessel}  # fmt: skip
        if self.rules is not None:
            info["course"] = self.course
        return info

    # --------------------------------------------------------------------- the greedy policy
    def judge(self, agent):
        """The greedy policy of `agent` from S at every start phase against the exact optimum
        (plan.judge): {"optimal": plan.judge's "solved", "route" and "reached" from S in the
        first start phase, "sea": plan.judge's metrics with the start phases, T*(S) at each
        (None where no route is certain: chance decides), the start phases left out of the
        judgement with the reason ("left_out"), the period and the bar judged by; with
        the rules on, T*(S) is T*_COLREG, and "rules", "safe" and "t_star_free" (T* without them) join
        plan.judge's "violations" and "compliant"}."""
        from beyond.plan import judge, solved_bar  # plan builds on sea: imported when first asked

        metrics, ref = judge(self, agent), self.reference()
        sea = {k: v for k, v in metrics.items() if k not in ("route", "reached")}
        t_star = ref.t_star_from_s[ref.s_phases]
        sea["start_phases"] = [int(p) for p in ref.s_phases]
        sea["left_out"] = {str(p): why for p, why in ref.left_out().items()}  # with the reason
        sea["t_star"] = [int(t) if np.isfinite(t) else None for t in t_star]
        sea["period"], sea["stochastic"] = self.period, self.stochastic
        sea["bar"] = solved_bar(self.stochastic, self.rules is not None)
        if self.rules is not None:  # t_star is T*_COLREG; T* of the same phases without the rules
            sea["rules"], sea["safe"] = self.settings.rules, self.settings.safe
            free = ref.t_free_from_s[ref.s_phases]
            sea["t_star_free"] = [int(t) if np.isfinite(t) else None for t in free]
        return {"optimal": metrics["solved"], "route": metrics["route"],
                "reached": metrics["reached"], "sea": sea}  # fmt: skip

    def telling_phase(self):
        """The first start phase in which the static shortest route meets a vessel (where timing
        matters), else the first start phase."""
        phases, route = self.reference().s_phases, self.shortest_path()
        return int(next((p for p in phases if self.route_collides(route, int(p))), phases[0]))

    def episode_frames(self, agent, phase=None):
        """One greedy episode from S in `phase` (default: telling_phase) as frames for a GIF:
        [(cell, phase, caption)], the caption saying how it ended, and T* in the first."""
        phase = self.telling_phase() if phase is None else phase
        obs, info = self.reset(seed=0, options={"phase": phase})
        t_star = self.reference().t_star_from_s[phase]
        best = f"start phase {phase}" + (f", T* {t_star:.0f}" if np.isfinite(t_star) else "")
        frames, done = [(info["position"], info["phase"], best)], False
        while not done:
            obs, reward, terminated, truncated, info = self.step(agent.act(obs, greedy=True))
            done = terminated or truncated
            outcome = {REWARD_GOAL: "reached G", REWARD_COLLISION: "collision"}.get(reward, "")
            caption = (outcome or "timeout") if done else best
            frames.append((info["position"], info["phase"], caption))
        return frames

    def marks(self, phase=None):
        """What moves on the sea, for a figure: each vessel's track, the vessels' cells in
        `phase` (default: the first start phase), currents as (cells, directions, p)."""
        phase = int(self.reference().s_phases[0]) if phase is None else phase
        currents = None
        if self.currents:
            cells = np.array(list(self.currents))  # (n, 2)
            d = np.array([to for to, _ in self.currents.values()]) - cells  # (n, 2)
            currents = (cells, d, [p for _, p in self.currents.values()])
        cells = self.vessels[:, phase % self.period]  # (n, 2), -1 where a stream has no vessel
        return {"tracks": self.tracks, "vessels": cells[cells[:, 0] >= 0], "currents": currents}

    def reference(self):
        """The exact optimum in time (plan.Reference), computed once."""
        if self._reference is None:
            from beyond.plan import Reference  # plan builds on sea: imported when first asked

            self._reference = Reference(self)
        return self._reference

    def render(self, path=None, phase=0):
        """The map as text with the vessels of `phase` as 'V' and currents as arrows."""
        chars = np.array([list(line) for line in super().render(path).splitlines()])
        for (r, c), ((r1, c1), _) in self.currents.items():
            if chars[r, c] == ".":
                chars[r, c] = "^v<>"[[(-1, 0), (1, 0), (0, -1), (0, 1)].index((r1 - r, c1 - c))]
        for r, c in sorted(self.occupied[phase % self.period]):
            chars[r, c] = "V"
        return "\n".join("".join(row) for row in chars)
