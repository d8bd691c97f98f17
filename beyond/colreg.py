"""The rules of the road on a sea (sea.py): COLREG encounters held as obligations of the route,
so that the fastest compliant route stays an exact search (plan.py) over what the rules remember.

The International Regulations for Preventing Collisions at Sea (COLREGs) say who keeps out of
whose way, and a seaman judges them on the whole passage, not on one move: an encounter, once it
has begun, binds until the other vessel is past and clear. Here, on a grid of four moves:
- Rule 8(d), a safe distance: every pass keeps at least `safe` cells (Chebyshev) from a vessel;
- Rule 13, overtaking: the USV coming up on a slower vessel keeps out of its way;
- Rule 14, head-on: alter to starboard, never to port, and pass port to port;
- Rules 15-16, crossing, the vessel on the USV's starboard side: the USV gives way and never
  crosses ahead of it;
- Rule 17, crossing, the vessel on the USV's port side: the USV stands on (keeps course and
  speed) until it is apparent that the other does not give way, and then never turns to port.
The sea's vessels are scripted and never give way, so the USV is always the one judged.

Geometry (rows grow downward). A heading h is a (row, col) step; its starboard side is
(h[1], -h[0]) (facing up (-1, 0), starboard is (0, 1)). With d = vessel - USV, the vessel is
`ahead` by d . h cells and to starboard by d . starboard(h) (negative: to port). A vessel's
course c is read from its track: the sign, row and column, of its move over its next three
cells (a straight lane gives an axis; a staircase lane, 45 degrees or steeper up to 2:1, a
diagonal such as (-1, -1)), or over its last three where it is about to leave the chart.
The USV has a heading from the start (the sea's `heading` line, or toward G); STAY keeps it.

An encounter begins when a vessel with no obligation in force is within RANGE cells and, both
held on course (the USV one cell a step along its heading, the vessel along its scripted track),
they come within `safe` cells of each other within HORIZON steps: the same warning in time for
every kind (a head-on pair closes two cells a step, so it is met twice as far off as a crossing).
The kind is read from the course the vessel will have where they would come that close (a
vessel still on the jog that brings it onto the USV's line is met head-on, as it will be). It is classified once, then:
- overtaking: the vessel ahead on the USV's own course (it is slower: it is being closed on);
- head-on: the vessel ahead on the reciprocal course, at most one column to either side;
- give-way: any other course, the vessel on the starboard side (or dead ahead and crossing
  from starboard to port); stand-on: any other course, the vessel on the port side.
(A reciprocal course two or more columns aside is no encounter: only the safe distance binds.)

The obligation remembers h0, the USV's heading when it began, and binds whatever the USV's
heading does afterwards (`forbidden`):
- head-on: a move to port of h0 breaks Rule 14; and when the vessel first comes abeam or astern
  of h0 (d . h0 <= 0) it must be on the port side (d . starboard(h0) < 0): port to port;
- give-way, overtaking: entering the vessel's track ahead of its bow, its next BOW_REACH cells,
  breaks Rule 15 (13): crossing ahead of it, at any heading. "Early": the encounter begins
  HORIZON steps before the two would come within the safe distance, and binds from then;
  "substantial" has no grid reading finer than a whole move (a 90 degree turn or a stop);
- stand-on: the first move of the encounter must be h0's (course and speed kept: a turn or a
  stop breaks Rule 17), unless that move would collide or come within `safe` cells (17(b));
  after it the USV is freed (17(a)(ii)): the vessel has had a step to give way "early and
  substantially" and, scripted, has not, so it never will. Freed, the USV may act, but a move
  to port of h0, toward a vessel on its port side, still breaks Rule 17 (17(c)).
An obligation ends when the vessel is past and clear: head-on when it is abeam or astern of h0
(after the side is judged); give-way and stand-on when the USV is abaft the vessel's beam
((USV - vessel) . c < 0: it has crossed astern of it, or the vessel has crossed ahead) and no
longer at risk (on its heading, it would not come within `safe` cells within HORIZON steps);
overtaking when the vessel is `safe` cells or more astern of the USV on its course and no longer
at risk; any of them when the vessel leaves the chart or is more than RANGE cells away. Only head-on and stand-on
remember h0 (-1 in the others: what they ask does not depend on it). A move that ends within `safe` cells of a vessel
(and does not meet it: that is a collision) breaks Rule 8. A violation costs REWARD_VIOLATION.

    rules = Rules(sea)                       # the traffic read once; obligations as state
    encounter((7, 4), (-1, 0), (4, 7), (0, -1), [(4, 6), (4, 5), (4, 4)], safe=2)  # 'give-way'
"""

import numpy as np

from env import MOVES

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3  # env.py's actions, which are the USV's headings too
HEADINGS = 4  # the heading part of a state: UP, DOWN, LEFT, RIGHT
HEADING_NAMES = ("up", "down", "left", "right")
HORIZON = 4  # an encounter begins when, both on course, the two come within `safe` cells within
# this many steps: a crossing pair starts four cells off, a head-on pair eight (it closes two a step)
RANGE = 2 * HORIZON  # ... and the vessel is at most this many cells away (Chebyshev)
BOW_REACH = HORIZON  # give-way, overtaking: the cells of the vessel's track ahead of its bow closed
COURSE_CELLS = 3  # a vessel's course is read over this many cells of its track
STEPS = tuple(tuple(int(v) for v in m) for m in MOVES)  # each heading's (dr, dc)
KINDS = ("head-on", "give-way", "stand-on", "overtaking")
RULES = {"head-on": "14", "give-way": "15", "stand-on": "17", "overtaking": "13"}
RULE_NAMES = ("8", "13", "14", "15", "17")  # the bits of a move's broken rules, in this order
BIT = {name: 1 << i for i, name in enumerate(RULE_NAMES)}
REWARD_VIOLATION = -10.0  # the least penalty that makes every route with a violation worse than
# every compliant arrival at any gamma < 1: a violation at step k costs -10 gamma^k, more than
# G's 10 gamma^(T - 1) at the end of the same route can bring back


def starboard(heading):
    """The right-hand side of a heading (dr, dc), with rows growing downward: facing up (-1, 0)
    starboard is to the right (0, 1); facing right (0, 1) it is down (1, 0)."""
    dr, dc = heading
    return (dc, -dr)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def cheb(a, b):
    """Chebyshev distance of two cells: the larger of the row and column gaps."""
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def encounter(usv, heading, vessel, course, path, safe):
    """The kind of encounter that begins between the USV at cell `usv` with `heading` and a
    vessel at `vessel` that meets it on `course` (both (dr, dc) steps; the course is the
    vessel's where the two would come within `safe` cells), or "none". path: the vessel's
    cells in the next steps (path[k - 1] after k steps; None once it has left the chart).

    An encounter: the vessel within RANGE cells and, the USV held on course (usv + k heading),
    the two within `safe` cells at some step k = 0 .. min(HORIZON, len(path)). Its kind: see
    the module docstring (overtaking, head-on, give-way, stand-on).
    """
    # EXERCISE 12: classify an encounter on the grid (COLREG Rules 13, 14, 15 and 17)
    (ur, uc), (hr, hc) = usv, heading
    if cheb(usv, vessel) > RANGE or not at_risk(usv, heading, vessel, path, safe):
        return "none"
    d = (vessel[0] - ur, vessel[1] - uc)
    ahead, side = dot(d, heading), dot(d, starboard(heading))
    if tuple(course) == (hr, hc):
        return "overtaking" if ahead > 0 else "none"
    if tuple(course) == (-hr, -hc):
        return "head-on" if ahead > 0 and abs(side) <= 1 else "none"
    from_starboard = side > 0 or (side == 0 and dot(course, starboard(heading)) < 0)
    return "give-way" if from_starboard else "stand-on"
    # END EXERCISE


def meeting(usv, heading, vessel, path, safe):
    """The first step k = 0 .. HORIZON at which, the USV held on course (usv + k heading) and
    the vessel on its path (path[k - 1] after k steps), the two are within `safe` cells; None
    if they never are."""
    cells = [vessel] + list(path[:HORIZON])
    return next((k for k, v in enumerate(cells) if v is not None
                 and cheb((usv[0] + k * heading[0], usv[1] + k * heading[1]), v) <= safe), None)  # fmt: skip


def at_risk(usv, heading, vessel, path, safe):
    """Whether the two come within `safe` cells within HORIZON steps, both on course."""
    return meeting(usv, heading, vessel, path, safe) is not None


def forbidden(kind, h0, freed, step, to, vessel_after, bow, hold_unsafe):
    """The rule one obligation says the USV's move breaks ("13", "14", "15", "17"), or None.

    kind, h0, freed: the obligation (its kind, the USV's heading when it began, and for
    stand-on whether the USV has been freed to act). step: the move (dr, dc), (0, 0) for STAY;
    to: the USV's cell after it; vessel_after: the vessel's cell after the step (None if it has
    left the chart); bow: the cells of the vessel's track ahead of its bow (a set);
    hold_unsafe: whether h0's own move would collide or come within the safe distance (17(b)).
    """
    # EXERCISE 12: the moves an obligation forbids (COLREG Rules 13, 14, 15 and 17)
    if kind in ("give-way", "overtaking"):
        return RULES[kind] if to in bow else None
    port = (-starboard(h0)[0], -starboard(h0)[1])
    if kind == "head-on":
        if step == port:
            return "14"
        if vessel_after is not None:
            d = (vessel_after[0] - to[0], vessel_after[1] - to[1])
            if dot(d, h0) <= 0 and dot(d, starboard(h0)) >= 0:  # abeam on the wrong side
                return "14"
        return None
    if step == port or not (freed or hold_unsafe or step == tuple(h0)):
        return "17"
    return None
    # END EXERCISE


def over(kind, h0, usv, vessel, course, risk, safe):
    """Whether an obligation has ended: the vessel (at `vessel`, None once it left the chart) is
    past and clear of the USV at `usv` (module docstring); risk: whether, the USV held on its
    heading, the two would still come within `safe` cells within HORIZON steps."""
    if vessel is None or cheb(usv, vessel) > RANGE:
        return True
    d = (vessel[0] - usv[0], vessel[1] - usv[1])
    if kind in ("give-way", "stand-on"):  # the USV abaft the vessel's beam, and clear
        return dot(d, course) > 0 and not risk
    if kind == "overtaking":  # the vessel `safe` cells or more astern on its course, and clear
        return dot(d, course) <= -safe and not risk
    return dot(d, h0) <= 0  # head-on: the vessel abeam or astern of the course held


class Traffic:
    """The sea's vessels read once, each known by its cell in a phase: for phase t and a vessel
    at cell x, succ[t][x] its cell in phase t + 1 (None: it leaves the chart), course[t][x] its
    course, path[t][x] its next HORIZON cells, bow[t][x] its track's next BOW_REACH cells."""

    def __init__(self, sea):
        P = self.period = sea.period
        self.succ = [{} for _ in range(P)]
        for t in range(P):
            for y, x in sea.came_from[(t + 1) % P].items():
                if x is not None:
                    self.succ[t][x] = y
            for x in sea.occupied[t]:
                self.succ[t].setdefault(x, None)  # no cell in the next phase: it leaves
        self.occupied = sea.occupied
        self.path = [{x: self._path(t, x, HORIZON) for x in sea.occupied[t]} for t in range(P)]
        self.bow, self.course = [{} for _ in range(P)], [{} for _ in range(P)]
        for t in range(P):
            for x in sea.occupied[t]:
                ahead = self._track(t, x)
                self.bow[t][x] = frozenset(ahead[:BOW_REACH])
                behind = self._behind(sea, t, x)
                if len(ahead) >= COURSE_CELLS or not behind:
                    far = ahead[min(COURSE_CELLS, len(ahead)) - 1]
                    self.course[t][x] = _sign(far[0] - x[0], far[1] - x[1])
                else:
                    self.course[t][x] = _sign(x[0] - behind[0], x[1] - behind[1])

    def _path(self, t, x, steps):
        path, cell = [], x
        for k in range(steps):
            cell = None if cell is None else self.succ[(t + k) % self.period][cell]
            path.append(cell)
        return path

    def _track(self, t, x):
        """The distinct cells the vessel sails through after x, as far as BOW_REACH cells."""
        cells, cell, k = [], x, 0
        while len(cells) < BOW_REACH and k < 4 * BOW_REACH * self.period:
            cell = self.succ[(t + k) % self.period][cell]
            if cell is None:
                break
            if cell != (cells[-1] if cells else x):
                cells.append(cell)
            k += 1
        return cells

    @staticmethod
    def _behind(sea, t, x):
        """The distinct cell the vessel came from COURSE_CELLS cells back (or fewer), or None."""
        cells, cell, k, P = [], x, 0, sea.period
        while len(cells) < COURSE_CELLS and k < 4 * P:
            cell = sea.came_from[(t - k) % P].get(cell)
            if cell is None:
                break
            if cell != (cells[-1] if cells else x):
                cells.append(cell)
            k += 1
        return cells[-1] if cells else None


def _sign(dr, dc):
    return (int(np.sign(dr)), int(np.sign(dc)))


class Rules:
    """The rules of the road as a function of the state (cell, phase, heading, obligations).

    An obligation is (the vessel's cell in this phase, kind, h0 as a heading 0-3, freed); the
    obligations of a state are a sorted tuple of them. `fresh` gives the obligations that begin
    in a state, `advance` what one move breaks and the obligations after it; plan.py searches
    over the states these make, and sea.py steps through them. keep: the rules that count
    (default all; fewer to measure what one rule costs). What plan.py needs of the rules it
    reads from here: names, reward, advance, fresh.
    """

    names, reward = RULE_NAMES, REWARD_VIOLATION

    def __init__(self, sea, safe, keep=RULE_NAMES):
        self.sea, self.safe, self.traffic = sea, safe, Traffic(sea)
        self.mask = sum(1 << i for i, name in enumerate(RULE_NAMES) if name in set(keep))
        self._begin, self._unsafe_moves, self._near, self._moves = {}, {}, {}, {}  # worked out once

    def fresh(self, cell, phase, heading, taken=()):
        """The obligations that begin at (cell, phase, heading) with the vessels not in `taken`."""
        key = (cell, phase, heading)
        if key not in self._begin:  # a function of (cell, phase, heading): worked out once
            tr, h = self.traffic, STEPS[heading]
            kinds = [(x, encounter(cell, h, x, self._meeting_course(cell, h, phase, x),
                                   tr.path[phase][x], self.safe))
                     for x in sorted(tr.occupied[phase])]  # fmt: skip
            self._begin[key] = [(x, kind, heading if kind in ("head-on", "stand-on") else -1, False)
                                for x, kind in kinds if kind != "none"]  # fmt: skip
        return [o for o in self._begin[key] if o[0] not in taken]

    def _meeting_course(self, cell, h, phase, x):
        """The course of the vessel at x where, both on course, it would come within the safe
        distance (its course now if it never would): the aspect it meets the USV with, so that
        a vessel about to turn onto a reciprocal course is met head-on."""
        tr = self.traffic
        k = meeting(cell, h, x, tr.path[phase][x], self.safe)
        if not k:
            return tr.course[phase][x]
        return tr.course[(phase + k) % self.sea.period][tr.path[phase][x][k - 1]]

    def advance(self, cell, phase, heading, obligations, action, to, hit=False):
        """One move: action from (cell, phase, heading, obligations) ending in cell `to` (hit:
        the move met a vessel: a collision, no matter of the safe distance). Returns (next heading, next
        obligations, broken): broken the bits of RULE_NAMES."""
        nxt = (phase + 1) % self.sea.period
        heading2 = action if action < len(STEPS) else heading  # STAY keeps the heading
        bits, kept, moves = 0, [], self._moves
        for obligation in obligations:
            key = (obligation, cell, phase, action, to)
            if key not in moves:  # one obligation's verdict on one move: worked out once
                moves[key] = self._judge(obligation, cell, phase, heading2, action, to)
            bit, after = moves[key]
            bits |= bit
            if after is not None:
                kept.append(after)
        key = (to, nxt, heading2)
        if key not in self._near:  # the safe distance's bit and the encounters that may begin
            near = min((cheb(to, v) for v in self.traffic.occupied[nxt]), default=RANGE + 1)
            self._near[key] = (BIT["8"] if 0 < near < self.safe else 0), self.fresh(*key)
        bit, begin = self._near[key]
        if begin:
            taken = {o[0] for o in kept}
            kept += [o for o in begin if o[0] not in taken]
        if len(kept) > 1:
            kept.sort()
        return heading2, tuple(kept), (bits | (0 if hit else bit)) & self.mask

    def _judge(self, obligation, cell, phase, heading2, action, to):
        """(the rule's bit or 0, the obligation after the move or None if it has ended)."""
        tr, safe, nxt = self.traffic, self.safe, (phase + 1) % self.sea.period
        x, kind, h0_index, freed = obligation
        h0 = STEPS[h0_index] if h0_index >= 0 else None
        step = STEPS[action] if action < len(STEPS) else (0, 0)  # STAY: no move
        y = tr.succ[phase][x]
        hold_unsafe = kind == "stand-on" and self._unsafe(cell, phase, h0_index)
        rule = forbidden(kind, h0, freed, step, to, y, tr.bow[phase][x], hold_unsafe)
        risk = y is not None and at_risk(to, STEPS[heading2], y, tr.path[nxt][y], safe)
        ended = over(kind, h0, to, y, tr.course[nxt].get(y), risk, safe)
        after = None if ended else (y, kind, h0_index, kind == "stand-on")  # freed after a step
        return (BIT[rule] if rule else 0), after

    def _unsafe(self, cell, phase, action):
        """Whether the move `action` from (cell, phase) collides or ends within `safe` cells of
        a vessel: Rule 17(b) then frees the stand-on USV."""
        key = (cell, phase, action)
        if key not in self._unsafe_moves:
            self._unsafe_moves[key] = self._unsafe_now(cell, phase, action)
        return self._unsafe_moves[key]

    def _unsafe_now(self, cell, phase, action):
        for _, to, reward, _, hit in self.sea.outcomes(cell, phase, action):
            if reward < 0 or hit:
                return True
            nxt = (phase + 1) % self.sea.period
            if any(cheb(to, v) < self.safe for v in self.traffic.occupied[nxt]):
                return True
        return False

    def features(self, cell, heading, obligations):
        """What the agent observes of the rules: the heading one-hot, then for each kind of
        KINDS a flag, the nearest such vessel's offset / RANGE, h0 one-hot and freed: (4 + 32,)."""
        out = np.zeros(HEADINGS + len(KINDS) * 8)
        out[heading] = 1.0
        for k, kind in enumerate(KINDS):
            mine = [o for o in obligations if o[1] == kind]
            if not mine:
                continue
            x, _, h0, freed = min(mine, key=lambda o: cheb(cell, o[0]))
            base = HEADINGS + 8 * k
            out[base] = 1.0
            out[base + 1] = (x[0] - cell[0]) / RANGE
            out[base + 2] = (x[1] - cell[1]) / RANGE
            if h0 >= 0:
                out[base + 3 + h0] = 1.0
            out[base + 7] = float(freed)
        return out


N_FEATURES = HEADINGS + len(KINDS) * 8  # Rules.features' length
