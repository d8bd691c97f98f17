"""The rules of a dynamic sea written out again from their words alone, for the tests.

Nothing here calls sea.py or plan.py: the map, the lanes and the currents are read from the
sea's text by this module's own few lines, one step follows the order the module docstring of
sea.py gives in words, and T*, viability and V* are found by plain searches over (cell, phase).
tests/test_plan.py checks Sea.step, Sea.outcomes and plan.Reference against it.
"""

import math
from collections import deque

UP, DOWN, LEFT, RIGHT, STAY = range(5)
STEP = {UP: (-1, 0), DOWN: (1, 0), LEFT: (0, -1), RIGHT: (0, 1), STAY: (0, 0)}
HEADING = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}


class World:
    """A sea read from its text: land, S, G, and for every phase {vessel cell: its cell one
    phase earlier, or None if it has just entered}; currents {cell: (cell set to, p)}."""

    def __init__(self, text, edge="collide", collision="stay", stay="no"):
        lines = text.splitlines()
        rows = [line for line in lines if line and set(line) <= set("SG#.")]
        self.H, self.W = len(rows), len(rows[0])
        self.land = {(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "#"}
        find = lambda ch: next((r, row.index(ch)) for r, row in enumerate(rows) if ch in row)  # noqa: E731
        self.S, self.G = find("S"), find("G")
        self.edge, self.collision = edge, collision
        self.actions = [UP, DOWN, LEFT, RIGHT] + ([STAY] if stay == "yes" else [])
        lanes, currents = [], []
        for line in lines[len(rows) :]:
            words = line.split("#")[0].split()
            if words[:1] == ["lane"]:
                lanes.append(words[1:])
            elif words[:1] == ["current"]:
                currents.append(words[1:])
        vessels = []  # per vessel: a function phase -> list of (cell, cell before or None)
        periods = []
        for words in lanes:
            kind_at = next(i for i, w in enumerate(words) if w in ("back", "loop", "oneway"))
            points = [tuple(int(x) for x in w.split(",")) for w in words[:kind_at]]
            kind, rest = words[kind_at], words[kind_at + 1 :]
            if kind == "loop":
                points = points + points[:1]
            cells = [points[0]]
            for (r0, c0), (r1, c1) in zip(points, points[1:]):
                while (r0, c0) != (r1, c1):  # one cell at a time towards the next waypoint
                    r0 += (r1 > r0) - (r1 < r0)
                    c0 += (c1 > c0) - (c1 < c0)
                    cells.append((r0, c0))
            if kind == "loop":
                cells.pop()
            if kind == "oneway":
                every, rest = int(rest[1]), rest[2:]
            starts = [int(w) for w in rest[1:]] if rest else [0]
            if kind == "back":
                cells = cells + cells[-2:0:-1]
            if kind == "oneway":
                periods.append(every)
                for j in starts:  # a vessel is i cells along at t if it entered at t - i = j (mod K)
                    vessels.append(lambda t, cells=cells, j=j, k=every: [
                        (cells[i], cells[i - 1] if i else None)
                        for i in range(len(cells)) if (t - i - j) % k == 0])
            else:
                periods.append(len(cells))
                for j in starts:
                    vessels.append(lambda t, cells=cells, j=j: [
                        (cells[(j + t) % len(cells)], cells[(j + t - 1) % len(cells)])])
        self.P = math.lcm(*periods) if periods else 1
        self.vessels = [dict(m for v in vessels for m in v(t)) for t in range(self.P)]
        self.currents = {}
        for words in currents:
            (r0, c0), (r1, c1) = (tuple(int(x) for x in w.split(",")) for w in words[:2])
            dr, dc = HEADING[words[2]]
            p = float(words[3]) if len(words) > 3 else 1.0
            for r in range(min(r0, r1), max(r0, r1) + 1):
                for c in range(min(c0, c1), max(c0, c1) + 1):
                    to = (r + dr, c + dc)
                    if (r, c) not in self.land and (r, c) != self.G and self.water(to):
                        self.currents[(r, c)] = (to, p)

    def water(self, cell):
        return 0 <= cell[0] < self.H and 0 <= cell[1] < self.W and cell not in self.land

    def outcomes(self, u0, phase, action):
        """{(next cell, reward, ended, vessel hit): probability} of one step, in the words'
        order: own move, drift, the vessels move, collision (end cell, or a swap on a leg),
        goal."""
        dr, dc = STEP[action]
        m, bump = (u0[0] + dr, u0[1] + dc), False
        if not self.water(m):  # land, or off the map
            off = not (0 <= m[0] < self.H and 0 <= m[1] < self.W)
            if off and self.edge == "stay":
                m = u0
            else:
                m, bump = u0, True
                if self.collision == "end":
                    return {(u0, -10.0, True, False): 1.0}
        if m == self.G:
            return {(m, 10.0, True, False): 1.0}
        if m not in self.currents:
            legs = {m: 1.0}
        else:  # the current sets the USV on with probability p
            to, p = self.currents[m]
            legs = {to: 1.0} if p == 1.0 else {m: 1.0 - p, to: p}
        out = {}
        now = self.vessels[(phase + 1) % self.P]  # where the vessels are after the step
        for u1, prob in legs.items():
            swap = now.get(u0) == m != u0 or now.get(m) == u1 != m  # a vessel went m->u0 or u1->m
            if u1 in now or swap:
                key = (u1, -10.0, True, True)
            elif u1 == self.G:
                key = (u1, -10.0 if bump else 10.0, True, False)
            else:
                key = (u1, -10.0 if bump else 0.0, False, False)
            out[key] = out.get(key, 0.0) + prob
        return out

    def states(self):
        """Every (cell, phase) the USV can be in: water, not G, no vessel there."""
        return [((r, c), t) for r in range(self.H) for c in range(self.W) for t in range(self.P)
                if self.water((r, c)) and (r, c) != self.G and (r, c) not in self.vessels[t]]

    def t_star(self, cell, phase):
        """Fewest steps to G by outcomes that are certain and meet no collision (BFS), or None."""
        seen, queue = {(cell, phase)}, deque([(cell, phase, 0)])
        while queue:
            u, t, d = queue.popleft()
            for a in self.actions:
                for (v, reward, ended, _), prob in self.outcomes(u, t, a).items():
                    if prob < 1.0 or reward < 0:
                        continue
                    if ended:
                        return d + 1  # ended with reward >= 0: at G
                    nxt = (v, (t + 1) % self.P)
                    if nxt not in seen:
                        seen.add(nxt)
                        queue.append((*nxt, d + 1))
        return None

    def viable(self, cell, phase):
        """Whether G can be reached with a probability above 0 without a collision."""
        seen, stack = {(cell, phase)}, [(cell, phase)]
        while stack:
            u, t = stack.pop()
            for a in self.actions:
                for (v, reward, ended, _), prob in self.outcomes(u, t, a).items():
                    if prob == 0 or reward < 0:
                        continue
                    if ended:
                        return True
                    nxt = (v, (t + 1) % self.P)
                    if nxt not in seen:
                        seen.add(nxt)
                        stack.append(nxt)
        return False

    def values(self, gamma, sweeps=2000):
        """V* by value iteration over states(), as a dict; 0 beyond the end of an episode."""
        V = {s: 0.0 for s in self.states()}
        for _ in range(sweeps):
            new = {}
            for u, t in V:
                new[(u, t)] = max(
                    sum(prob * (reward + (0.0 if ended else gamma * V[(v, (t + 1) % self.P)]))
                        for (v, reward, ended, _), prob in self.outcomes(u, t, a).items())
                    for a in self.actions)
            change, V = max(abs(new[s] - V[s]) for s in V), new
            if change < 1e-12:
                break
        return V


# ----------------------------------------------------------------------------- rules of the road
# The COLREG rules of beyond/colreg.py, from the words of its docstring, in (x, y) = (column, row)
# screen coordinates (y grows downward), where the right-hand side of a direction (dx, dy) is
# (-dy, dx). A state is (cell, phase, heading), the heading one of UP..RIGHT or None.
REACH, WITHIN, CLOSE = 4, 3, 4  # the range, the horizon, and the give-way's cells ahead of the bow
UNIT = {UP: (0, -1), DOWN: (0, 1), LEFT: (-1, 0), RIGHT: (1, 0)}  # (dx, dy)


def right_of(d):
    return (-d[1], d[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def kind_of(usv, heading, vessel, course):
    """Head-on, give-way, stand-on or none, from the words; usv, vessel as (row, col) cells,
    heading and course as (dx, dy) or None."""
    if heading is None:
        return "none"
    ux, uy, vx, vy = usv[1], usv[0], vessel[1], vessel[0]
    if abs(vx - ux) > REACH or abs(vy - uy) > REACH:
        return "none"
    if all(max(abs(vx + k * course[0] - ux - k * heading[0]),
               abs(vy + k * course[1] - uy - k * heading[1])) > 1 for k in range(WITHIN + 1)):
        return "none"
    rel = (vx - ux, vy - uy)
    if course == (-heading[0], -heading[1]):
        return "head-on" if dot(rel, heading) > 0 else "none"
    if course == heading:
        return "none"
    side = dot(rel, right_of(heading))
    coming_from_right = course == (-right_of(heading)[0], -right_of(heading)[1])
    return "give-way" if side > 0 or (side == 0 and coming_from_right) else "stand-on"


class Colreg(World):
    """World with the rules of the road: which rules each move breaks, and T*_COLREG."""

    def __init__(self, text, **settings):
        super().__init__(text, **settings)
        self.courses = []  # per phase {vessel cell: its (dx, dy) to the next phase}
        for t in range(self.P):
            later = self.vessels[(t + 1) % self.P]
            phase = {}
            for cell, before in self.vessels[t].items():
                nxt = [c for c, b in later.items() if b == cell]
                d = ((nxt[0][0] - cell[0], nxt[0][1] - cell[1]) if nxt
                     else (cell[0] - before[0], cell[1] - before[1]))  # leaving: on as before
                phase[cell] = (d[1], d[0])
            self.courses.append(phase)

    def collides(self, u, t, a):
        return any(reward < 0 for (_, reward, _, _) in self.outcomes(u, t, a))

    def rules_against(self, u, t, heading, a):
        """The rules (names '14', '15', '17') that forbid action a, before Rule 2(b)."""
        if heading is None:
            return set()
        h, move = UNIT[heading], UNIT.get(a, (0, 0))
        dest = (u[0] + move[1], u[1] + move[0])
        out = set()
        for v, course in self.courses[t].items():
            kind = kind_of(u, h, v, course)
            if kind == "give-way":
                ahead = [(v[0] + k * course[1], v[1] + k * course[0]) for k in range(1, CLOSE + 1)]
                if dest in ahead:
                    out.add("15")
            elif kind == "head-on":
                to_port = move == (-right_of(h)[0], -right_of(h)[1])
                rel = (v[1] - u[1], v[0] - u[0])
                holding = move in (h, (0, 0))
                if to_port or (holding and dot(rel, right_of(h)) >= 0):
                    out.add("14")
            elif kind == "stand-on" and move != h and not self.collides(u, t, heading):
                out.add("17")
        return out

    def broken(self, u, t, heading):
        """{action: the rules it breaks}, after the rules yield: where no move is both lawful and
        free of collision, Rule 17 is let go; if still none, the moves free of collision are
        lawful (Rule 2(b)), or, if none is, every move."""
        against = {a: self.rules_against(u, t, heading, a) for a in self.actions}
        safe = {a: not self.collides(u, t, a) for a in self.actions}
        lawful = {a for a in self.actions if safe[a] and not against[a]}
        if not lawful:  # standing on yields first
            lawful = {a for a in self.actions if safe[a] and not against[a] - {"17"}}
        if not lawful:
            lawful = {a for a in self.actions if safe[a]} or set(self.actions)
        return {a: (set() if a in lawful else against[a]) for a in self.actions}

    def t_star_colreg(self, cell, phase):
        """Fewest steps from (cell, phase, no heading) to G by certain moves that neither collide
        nor break a rule, or None."""
        start = (cell, phase, None)
        seen, queue = {start}, deque([(*start, 0)])
        while queue:
            u, t, h, d = queue.popleft()
            bad = self.broken(u, t, h)
            for a in self.actions:
                if bad[a]:
                    continue
                for (v, reward, ended, _), prob in self.outcomes(u, t, a).items():
                    if prob < 1.0 or reward < 0:
                        continue
                    if ended:
                        return d + 1
                    nxt = (v, (t + 1) % self.P, h if a == STAY else a)
                    if nxt not in seen:
                        seen.add(nxt)
                        queue.append((*nxt, d + 1))
        return None
