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
course c is read ahead along its lane from where it is now: the sign, row and column, of the
leg between two waypoints that it sails on from its cell (a straight leg gives an axis; a
staircase leg, 45 degrees or steeper up to 2:1, a diagonal such as (-1, -1)); at a waypoint,
the leg it turns onto; at the last cell of a one-way lane, the leg it came by.

The USV's course is what a seaman calls its course, read off its moves on the grid:
- a move along the course keeps it; a move to either side is a turn, the new course;
- a move back against the course is a stop (a change of speed: on a grid without STAY a wait
  is a move back and a move forward), and the course stays; a second move back in a row is
  a reversal held, and the course is reversed; STAY keeps the course and the stop.
So a route's state holds its course and whether it is stopped (`steer`, 8 values). The course
at S is the sea's `heading` line, or toward G.

An encounter begins when a vessel with no obligation in force is within RANGE cells and, both
held on course (the USV one cell a step along its course, the vessel along its scripted track),
they come within `safe` cells of each other in one of the next HORIZON steps: the same warning
in time for every kind (a head-on pair closes two cells a step, so it is met twice as far off as
a crossing).
Its kind is fixed by the geometry where it begins, the USV's course and the vessel's, and stays
until the vessel is past and clear:
- overtaking: the vessel ahead on the USV's own course (it is slower: it is being closed on);
- head-on: the vessel ahead on the reciprocal course, at most one column to either side;
- give-way: any other course, the vessel on the starboard side (or dead ahead and crossing
  from starboard to port); stand-on: any other course, the vessel on the port side.
(A reciprocal course two or more columns aside is no encounter: only the safe distance binds.)

The obligation remembers h0, the USV's course when it began, and binds whatever the USV's
course does afterwards (`forbidden`):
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
The move that makes an encounter begin is judged by it too (`opening`), from the course held
before that move: it may not enter the bow of a vessel it gives way to or overtakes, nor turn
to port of that course toward a vessel met head-on or on the port side; the keeping of course
and speed binds only from the encounter's start (before it there was no risk to stand on in).
An obligation ends when the vessel is past and clear: head-on when it is abeam or astern of h0
(after the side is judged); give-way and stand-on when the USV is abaft the vessel's beam
((USV - vessel) . c < 0: it has crossed astern of it, or the vessel has crossed ahead) and no
longer at risk (on its course, it would not come within `safe` cells within HORIZON steps);
overtaking when the vessel is `safe` cells or more astern of the USV on its course and no longer
at risk; any of them when the vessel leaves the chart or is more than RANGE cells away. Only
head-on and stand-on remember h0 (-1 in the others: what they ask does not depend on it). A move
that ends within `safe` cells of a vessel (and does not meet it: that is a collision) breaks
Rule 8. A violation costs REWARD_VIOLATION.

    rules = Rules(sea)                       # the traffic read once; obligations as state
    encounter((7, 4), (-1, 0), (4, 7), (0, -1), [(4, 6), (4, 5), (4, 4)], safe=2)  # 'give-way'
"""

import numpy as np

from env import MOVES

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3  # env.py's actions, which are the USV's courses too
COURSES = 4  # UP, DOWN, LEFT, RIGHT
COURSE_STATES = 2 * COURSES  # the course part of a state: the course, + COURSES when stopped
HEADING_NAMES = ("up", "down", "left", "right")
BACK = (DOWN, UP, RIGHT, LEFT)  # the move against each course
HORIZON = 4  # an encounter begins when, both on course, the two come within `safe` cells within
# this many steps: a crossing pair starts four cells off, a head-on pair eight (it closes two a
# step)
RANGE = 2 * HORIZON  # ... and the vessel is at most this many cells away (Chebyshev)
BOW_REACH = HORIZON  # give-way, overtaking: the cells of the vessel's track ahead of its bow closed
STEPS = tuple(tuple(int(v) for v in m) for m in MOVES)  # each course's (dr, dc)
KINDS = ("head-on", "give-way", "stand-on", "overtaking")
RULES = {"head-on": "14", "give-way": "15", "stand-on": "17", "overtaking": "13"}
RULE_NAMES = ("8", "13", "14", "15", "17")  # the bits of a move's broken rules, in this order
BIT = {name: 1 << i for i, name in enumerate(RULE_NAMES)}
N_FEATURES = COURSE_STATES + len(KINDS) * 8  # Rules.features' length
REWARD_VIOLATION = -10.0  # the least penalty that makes every route with a violation worse than
# every compliant arrival at any gamma < 1: a violation at step k costs -10 gamma^k, more than
# G's 10 gamma^(T - 1) at the end of the same route can bring back


def steer(state, action):
    """The USV's course state after `action` (module docstring): a move back against the
    course is a stop and keeps it, a second one in a row reverses it; any other move is the
    course; STAY keeps both. state: course + COURSES if stopped (0 .. COURSE_STATES - 1)."""
    course, stopped = state % COURSES, state >= COURSES
    if action >= COURSES:
        return state
    if action == BACK[course] and not stopped:
        return course + COURSES
    return action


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
    """The kind of encounter that begins between the USV at cell `usv` on course `heading` and
    a vessel at `vessel` on `course` (both (dr, dc) steps; the vessel's read ahead along its
    lane from where it is now), or "none". path: the vessel's cells in the next steps
    (path[k - 1] after k steps; None once it has left the chart).

    An encounter: the vessel within RANGE cells and, the USV held on course (usv + k heading),
    the two within `safe` cells at some step k = 1 .. min(HORIZON, len(path)). Its kind: see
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


def at_risk(usv, heading, vessel, path, safe):
    """Whether, the USV held on course (usv + k heading) and the vessel on its path (path[k - 1]
    after k steps), the two come within `safe` cells in one of the next HORIZON steps (a vessel
    within the safe distance now but drawing away is no risk)."""
    return any(v is not None and cheb((usv[0] + k * heading[0], usv[1] + k * heading[1]), v) <= safe
               for k, v in enumerate(path[:HORIZON], start=1))  # fmt: skip


def forbidden(kind, h0, freed, step, to, vessel_after, bow, hold_unsafe):
    """The rule one obligation says the USV's move breaks ("13", "14", "15", "17"), or None.

    kind, h0, freed: the obligation (its kind, the USV's course when it began, and for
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
    course, the two would still come within `safe` cells within HORIZON steps."""
    if vessel is None or cheb(usv, vessel) > RANGE:
        return True
    d = (vessel[0] - usv[0], vessel[1] - usv[1])
    if kind in ("give-way", "stand-on"):  # the USV abaft the vessel's beam, and clear
        return dot(d, course) > 0 and not risk
    if kind == "overtaking":  # the vessel `safe` cells or more astern on its course, and clear
        return dot(d, course) <= -safe and not risk
    return dot(d, h0) <= 0  # head-on: the vessel abeam or astern of the course held


def opening(kind, course, step, to, bow):
    """The rule broken by the move that makes an encounter of `kind` begin, or None: what the
    obligation forbids of a move once the USV is free to act (`forbidden` with h0 the course
    held before the move, freed, and no vessel yet to pass abeam): entering the bow of a vessel
    given way to or overtaken, or a turn to port of that course."""
    return forbidden(kind, course, True, step, to, None, bow, False)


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
                self.course[t][x] = sea.leg[t][x]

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


class Rules:
    """The rules of the road as a function of the state (cell, phase, course, obligations).

    course: the USV's course state (`steer`). An obligation is (the vessel's cell in this
    phase, kind, h0 as a course 0-3, freed); the obligations of a state are a sorted tuple of
    them. `fresh` gives the obligations that begin in a state, `advance` what one move breaks
    and the obligations after it; plan.py searches over the states these make, and sea.py steps
    through them. keep: the rules that count (default all; fewer to measure what one rule
    costs). What plan.py needs of the rules it reads from here: names, reward, courses (the
    courses a random start may be under way on), advance, fresh.
    """

    names, reward, courses = RULE_NAMES, REWARD_VIOLATION, COURSES

    def __init__(self, sea, safe, keep=RULE_NAMES):
        self.sea, self.safe, self.traffic = sea, safe, Traffic(sea)
        self.mask = sum(1 << i for i, name in enumerate(RULE_NAMES) if name in set(keep))
        self._begin, self._unsafe_moves, self._near, self._moves = {}, {}, {}, {}  # worked out once

    def fresh(self, cell, phase, course, taken=()):
        """The obligations that begin at (cell, phase, course) with the vessels not in `taken`."""
        key = (cell, phase, course % COURSES)
        if key not in self._begin:  # a function of (cell, phase, course): worked out once
            tr, c = self.traffic, key[2]
            kinds = [(x, encounter(cell, STEPS[c], x, tr.course[phase][x], tr.path[phase][x],
                                   self.safe))
                     for x in sorted(tr.occupied[phase])]  # fmt: skip
            self._begin[key] = [(x, kind, c if kind in ("head-on", "stand-on") else -1, False)
                                for x, kind in kinds if kind != "none"]  # fmt: skip
        return [o for o in self._begin[key] if o[0] not in taken]

    def advance(self, cell, phase, course, obligations, action, to, hit=False):
        """One move: action from (cell, phase, course, obligations) ending in cell `to` (hit:
        the move met a vessel: a collision, no matter of the safe distance). Returns (next
        course state, next obligations, broken): broken the bits of RULE_NAMES."""
        nxt = (phase + 1) % self.sea.period
        course2 = steer(course, action)
        bits, kept, moves = 0, [], self._moves
        for obligation in obligations:
            key = (obligation, cell, phase, action, to, course2)
            if key not in moves:  # one obligation's verdict on one move: worked out once
                moves[key] = self._judge(obligation, cell, phase, course2, action, to)
            bit, after = moves[key]
            bits |= bit
            if after is not None:
                kept.append(after)
        key = (to, nxt, course2 % COURSES)
        if key not in self._near:  # the safe distance's bit and the encounters that may begin
            near = min((cheb(to, v) for v in self.traffic.occupied[nxt]), default=RANGE + 1)
            self._near[key] = (BIT["8"] if 0 < near < self.safe else 0), self.fresh(*key)
        bit, begin = self._near[key]
        if begin and not hit and to != self.sea.goal:  # no encounter begins once the route ends
            taken = {o[0] for o in kept}
            new = [o for o in begin if o[0] not in taken]
            bits |= self._opened(new, cell, phase, course, action, to)
            kept += new
        if len(kept) > 1:
            kept.sort()
        return course2, tuple(kept), (bits | (0 if hit else bit)) & self.mask

    def _opened(self, new, cell, phase, course, action, to):
        """The bits the move breaks for the encounters it makes begin (`opening`)."""
        key = (tuple(new), cell, phase, course % COURSES, action, to)
        if key not in self._moves:
            tr, nxt, bits = self.traffic, (phase + 1) % self.sea.period, 0
            step = STEPS[action] if action < COURSES else (0, 0)
            for y, kind, _, _ in new:
                x = self.sea.came_from[nxt].get(y)  # the vessel's cell before the move
                bow = tr.bow[phase].get(x, frozenset())
                rule = opening(kind, STEPS[course % COURSES], step, to, bow)
                bits |= BIT[rule] if rule else 0
            self._moves[key] = bits
        return self._moves[key]

    def _judge(self, obligation, cell, phase, course2, action, to):
        """(the rule's bit or 0, the obligation after the move or None if it has ended)."""
        tr, safe, nxt = self.traffic, self.safe, (phase + 1) % self.sea.period
        x, kind, h0_index, freed = obligation
        h0 = STEPS[h0_index] if h0_index >= 0 else None
        step = STEPS[action] if action < COURSES else (0, 0)  # STAY: no move
        y = tr.succ[phase][x]
        hold_unsafe = kind == "stand-on" and self._unsafe(cell, phase, h0_index)
        rule = forbidden(kind, h0, freed, step, to, y, tr.bow[phase][x], hold_unsafe)
        c2 = STEPS[course2 % COURSES]
        risk = y is not None and at_risk(to, c2, y, tr.path[nxt][y], safe)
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

    def features(self, cell, course, obligations):
        """What the agent observes of the rules: the course state one-hot, then for each kind
        of KINDS a flag, the nearest such vessel's offset / RANGE, h0 one-hot and freed:
        (8 + 32,)."""
        out = np.zeros(N_FEATURES)
        out[course] = 1.0
        for k, kind in enumerate(KINDS):
            mine = [o for o in obligations if o[1] == kind]
            if not mine:
                continue
            x, _, h0, freed = min(mine, key=lambda o: cheb(cell, o[0]))
            base = COURSE_STATES + 8 * k
            out[base] = 1.0
            out[base + 1] = (x[0] - cell[0]) / RANGE
            out[base + 2] = (x[1] - cell[1]) / RANGE
            if h0 >= 0:
                out[base + 3 + h0] = 1.0
            out[base + 7] = float(freed)
        return out
