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
    phase earlier, or None if it has just entered} (vessels) and {vessel cell: the (dr, dc) of
    the leg of its lane it sails on} (legs); currents {cell: (cell set to, p)}."""

    def __init__(self, text, edge="collide", collision="stay", stay="no"):
        lines = text.splitlines()
        rows = [line for line in lines if line and set(line) <= set("SG#.")]
        self.H, self.W = len(rows), len(rows[0])
        self.land = {(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "#"}
        find = lambda ch: next((r, row.index(ch)) for r, row in enumerate(rows) if ch in row)  # noqa: E731
        self.S, self.G = find("S"), find("G")
        self.edge, self.collision = edge, collision
        dr, dc = self.G[0] - self.S[0], self.G[1] - self.S[1]  # the default: toward G, rows first
        self.heading = (("up" if dr < 0 else "down") if abs(dr) >= abs(dc)
                        else ("left" if dc < 0 else "right"))  # fmt: skip
        self.actions = [UP, DOWN, LEFT, RIGHT] + ([STAY] if stay == "yes" else [])
        lanes, currents = [], []
        for line in lines[len(rows) :]:
            words = line.split("#")[0].split()
            if words[:1] == ["lane"]:
                lanes.append(words[1:])
            elif words[:1] == ["current"]:
                currents.append(words[1:])
            elif words[:1] == ["heading"]:
                self.heading = words[1]
        vessels = []  # per vessel: a function phase -> list of (cell, cell before or None, leg)
        periods = []
        for words in lanes:
            kind_at = next(i for i, w in enumerate(words) if w in ("back", "loop", "oneway"))
            points = [tuple(int(x) for x in w.split(",")) for w in words[:kind_at]]
            kind, rest = words[kind_at], words[kind_at + 1 :]
            if kind == "loop":
                points = points + points[:1]
            cells, arrive = [points[0]], [None]  # arrive[i]: the leg cells[i] is reached by
            for (r0, c0), (r1, c1) in zip(points, points[1:]):
                sr, sc = (r1 > r0) - (r1 < r0), (c1 > c0) - (c1 < c0)
                r, c = r0, c0

                def off(cell, r0=r0, c0=c0, r1=r1, c1=c1):  # from the line, times its length
                    return abs((cell[0] - r0) * (c1 - c0) - (cell[1] - c0) * (r1 - r0))

                while (r, c) != (r1, c1):  # one cell at a time, the one nearer the straight line
                    row, col = (r + sr, c), (r, c + sc)
                    if c == c1 or (r != r1 and off(row) <= off(col)):  # a tie: the row first
                        r, c = row
                    else:
                        r, c = col
                    cells.append((r, c))
                    arrive.append((sr, sc))
            if kind == "loop":
                cells.pop()
                arrive[0] = arrive.pop()
            pace = 1
            if "pace" in rest:
                pace, rest = int(rest[-1]), rest[:-2]
            if kind == "oneway":
                every, rest = int(rest[1]), rest[2:]
            starts = [int(w) for w in rest[1:]] if rest else [0]
            if kind == "back":  # coming back, each cell is reached the other way
                arrive[0] = (-arrive[1][0], -arrive[1][1])
                back = range(len(cells) - 1, 1, -1)  # the cells returned to, each from the next
                arrive = arrive + [(-arrive[i][0], -arrive[i][1]) for i in back]
                cells = cells + cells[-2:0:-1]
            n = len(cells)
            # a vessel's course at a cell: the leg it reaches its next cell by (oneway: at the
            # last cell, the leg it came by)
            legs = [arrive[(i + 1) % n] if kind != "oneway" or i + 1 < n else arrive[i]
                    for i in range(n)]  # fmt: skip
            cells = [cell for cell in cells for _ in range(pace)]  # a slow vessel holds a cell
            legs = [leg for leg in legs for _ in range(pace)]
            if kind == "oneway":
                periods.append(every)
                for j in starts:  # a vessel is i cells along at t if it entered at t - i = j (mod K)
                    vessels.append(lambda t, cells=cells, legs=legs, j=j, k=every: [
                        (cells[i], cells[i - 1] if i else None, legs[i])
                        for i in range(len(cells)) if (t - i - j) % k == 0])
            else:
                periods.append(len(cells))
                for j in starts:
                    vessels.append(lambda t, cells=cells, legs=legs, j=j: [
                        (cells[(j + t) % len(cells)], cells[(j + t - 1) % len(cells)],
                         legs[(j + t) % len(cells)])])  # fmt: skip
        self.P = math.lcm(*periods) if periods else 1
        self.vessels = [{m[0]: m[1] for v in vessels for m in v(t)} for t in range(self.P)]
        self.legs = [{m[0]: m[2] for v in vessels for m in v(t)} for t in range(self.P)]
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
# The rules of the road of beyond/colreg.py, from the words of its docstring, judged on a whole
# route as a seaman reads a passage. Geometry of its own: a cell (row, col) is the complex
# number col - row * 1j (east is +1, north is +1j); a heading is a unit complex number; its
# starboard side is the heading turned clockwise, heading * -1j; "ahead by" is the real part
# of d * conj(heading). A vessel is followed through the route by where it came from. The USV's
# course is a seaman's: a move back is a stop, a second one in a row a reversal of course.
NORTH, SOUTH, WEST, EAST = 1j, -1j, -1, 1
COMPASS = {UP: NORTH, DOWN: SOUTH, LEFT: WEST, RIGHT: EAST, STAY: 0}
NAMED = {"up": NORTH, "down": SOUTH, "left": WEST, "right": EAST}
WARNING, FAR, BOW = 4, 8, 4  # steps of warning, the farthest an encounter begins, cells of bow


def z(cell):
    return complex(cell[1], -cell[0])


def along(d, h):
    return (d * h.conjugate()).real


def apart(a, b):
    """Chebyshev distance of two points."""
    return max(abs((a - b).real), abs((a - b).imag))


def sign(d):
    return complex((d.real > 0) - (d.real < 0), (d.imag > 0) - (d.imag < 0))


class Seaman(World):
    """A whole route judged against the rules of the road: `judge(phase, actions)`."""

    def __init__(self, text, safe, **settings):
        super().__init__(text, **settings)
        self.safe, self._fleets = safe, {}

    def fleet(self, phase, steps):
        """The vessels over the route: a list per step of {name: cell}, a vessel keeping its
        name from step to step by the cell it came from (a new name when it enters)."""
        names, out, count = {}, [], 0
        for k in range(steps + 1):
            now = self.vessels[(phase + k) % self.P]
            mine = {}
            for cell, before in now.items():
                name = names.get(before) if k and before is not None else None
                if name is None:
                    name, count = count, count + 1
                mine[cell] = name
            names = mine
            out.append({name: cell for cell, name in mine.items()})
        return out

    def _fleet_for(self, phase, steps):
        """The fleet from `phase`, followed once per start phase, at least `steps` long."""
        self._phase = phase  # the route being judged sets out in this phase
        steps += 4 * WARNING * self.P
        if self._fleets.get(phase, ((), 0))[1] < steps:
            self._fleets[phase] = self.fleet(phase, 2 * steps), 2 * steps
        return self._fleets[phase][0]

    def start(self, phase, steps):
        """The USV at S in `phase`: (step, cell, course, stopped, duties), duties {vessel:
        (kind, the course when it began, whether its first move is still to come)}."""
        fleet, h = self._fleet_for(phase, steps), NAMED[self.heading]
        return 0, self.S, h, False, self._begin({}, z(self.S), h, fleet, 0)

    def move(self, phase, state, a):
        """One move of the route: (next state, the rules it broke, the gaps to the vessels
        after it, ended, hit)."""
        k, cell, h, stopped, duties = state
        fleet = self._fleet_for(phase, k + 1)
        t = (phase + k) % self.P
        ((nxt_cell, reward, ended, hit),) = self.outcomes(cell, t, a).keys()
        step = COMPASS[a]
        u2 = z(nxt_cell)
        if a == STAY:
            h2, stopped2 = h, stopped
        elif step == -h and not stopped:  # a move back: a stop, the course kept
            h2, stopped2 = h, True
        else:  # ahead, a turn, or the second move back: the course is the move's
            h2, stopped2 = step, False
        kept, broken = {}, []
        for name, (kind, h0, first) in duties.items():
            rule = self._against(kind, h0, first, name, fleet, k, cell, t, step, u2)
            if rule:
                broken.append(rule)
            if not self._clear(kind, h0, name, fleet, k + 1, u2, h2):
                kept[name] = (kind, h0, False)
        gaps = [apart(u2, z(v)) for v in fleet[k + 1].values()]
        broken += ["8" for gap in gaps if not hit and gap < self.safe]
        if not ended:
            begun = self._begin(kept, u2, h2, fleet, k + 1)
            for name in set(begun) - set(kept):  # the move that made it begin is judged by it
                rule = self._opening(begun[name][0], h, name, fleet, k, step, u2)
                if rule:
                    broken.append(rule)
            kept = begun
        return (k + 1, nxt_cell, h2, stopped2, kept), broken, gaps, ended, reward < 0 or hit

    def judge(self, phase, actions):
        """(violations, closest): violations a list of (step, rule) of the route `actions` from
        S in `phase` (a deterministic sea), closest the nearest it came to any vessel."""
        state, out, closest = self.start(phase, len(actions)), [], math.inf
        for k, a in enumerate(actions):
            state, broken, gaps, ended, _ = self.move(phase, state, a)
            out += [(k, rule) for rule in broken]
            closest = min([closest] + gaps)
            if ended:
                break
        return out, closest

    def shortest(self, phase, limit):
        """The fewest moves from S in `phase` to G with no collision and no rule broken, by a
        breadth-first search over the judge's own states (None within `limit` moves)."""
        frontier, seen = [self.start(phase, limit)], set()
        for length in range(1, limit + 1):
            grown = []
            fleet = self._fleet_for(phase, length)
            for state in frontier:
                for a in self.actions:
                    nxt, broken, _, ended, hit = self.move(phase, state, a)
                    if broken or hit:
                        continue
                    if ended:
                        return length
                    k, cell, h, stopped, duties = nxt
                    key = (cell, (phase + k) % self.P, h, stopped, tuple(sorted(
                        (str(fleet[k][n]), kind, str(h0), first)
                        for n, (kind, h0, first) in duties.items())))  # fmt: skip
                    if key not in seen:
                        seen.add(key)
                        grown.append(nxt)
            frontier = grown
        return None

    # -- what a vessel is doing
    def _future(self, name, fleet, k, n):
        """Its points at steps k + 1 .. k + n (None once it has gone)."""
        return [z(f[name]) if name in f else None for f in fleet[k + 1 : k + 1 + n]]

    def _track(self, name, fleet, k):
        """The distinct points it sails through after its point at step k."""
        here, seen = z(fleet[k][name]), []
        for f in fleet[k + 1 :]:
            if name not in f:
                break
            p = z(f[name])
            if p != (seen[-1] if seen else here):
                seen.append(p)
        return seen

    def _course(self, name, fleet, k):
        """Its course now: the leg of its lane it sails on from where it is."""
        dr, dc = self.legs[(self._phase + k) % self.P][fleet[k][name]]
        return complex(dc, -dr)

    def _meets(self, u, h, name, fleet, k):
        """The step at which, both on course, the vessel first comes within the safe distance
        in the next WARNING steps, or None if it does not."""
        points = self._future(name, fleet, k, WARNING)
        return next((k + i for i, p in enumerate(points, start=1)
                     if p is not None and apart(u + i * h, p) <= self.safe), None)

    def _risk(self, u, h, name, fleet, k):
        return self._meets(u, h, name, fleet, k) is not None

    # -- the rules
    def _begin(self, duties, u, h, fleet, k):
        duties = dict(duties)
        for name, v in fleet[k].items():
            if name in duties or apart(u, z(v)) > FAR or not self._risk(u, h, name, fleet, k):
                continue
            d, c = z(v) - u, self._course(name, fleet, k)
            ahead, right = along(d, h), along(d, h * -1j)
            if c == h:
                kind = "overtaking" if ahead > 0 else None
            elif c == -h:
                kind = "head-on" if ahead > 0 and abs(right) <= 1 else None
            elif right > 0 or (right == 0 and along(c, h * -1j) < 0):
                kind = "give-way"
            else:
                kind = "stand-on"
            if kind:
                duties[name] = (kind, h, True)
        return duties

    def _opening(self, kind, h, name, fleet, k, step, u2):
        """The rule broken by the move (from step k) that made the duty begin, or None: into the
        bow of a vessel given way to or overtaken, or to port of the course held before it."""
        if kind in ("give-way", "overtaking"):
            if name not in fleet[k]:
                return None
            bow = self._track(name, fleet, k)[:BOW]
            return ("15" if kind == "give-way" else "13") if u2 in bow else None
        return ("14" if kind == "head-on" else "17") if step == h * 1j else None

    def _against(self, kind, h0, first, name, fleet, k, cell, t, step, u2):
        """The rule the move breaks for one vessel's duty, or None."""
        port = h0 * 1j
        if kind in ("give-way", "overtaking"):
            bow = self._track(name, fleet, k)[:BOW]
            return ("15" if kind == "give-way" else "13") if u2 in bow else None
        if kind == "head-on":
            if step == port:
                return "14"
            later = fleet[k + 1].get(name)
            if later is not None:
                d = z(later) - u2
                if along(d, h0) <= 0 and along(d, h0 * -1j) >= 0:
                    return "14"  # came abeam on the starboard side: not port to port
            return None
        # standing on: the first move keeps course and speed unless that would be unsafe
        hold = next(a for a, h in COMPASS.items() if h == h0)
        (to, reward, _, hit), = self.outcomes(cell, t, hold).keys()
        unsafe = reward < 0 or hit or any(apart(z(to), z(v)) < self.safe
                                           for v in fleet[k + 1].values())  # fmt: skip
        if step == port or (first and not unsafe and step != h0):
            return "17"
        return None

    def _clear(self, kind, h0, name, fleet, k, u, h):
        """Whether the duty has ended at step k: the vessel past and clear."""
        if name not in fleet[k] or apart(u, z(fleet[k][name])) > FAR:
            return True
        d, c = z(fleet[k][name]) - u, self._course(name, fleet, k)
        if kind == "head-on":
            return along(d, h0) <= 0
        risk = self._risk(u, h, name, fleet, k)
        if kind == "overtaking":
            return along(d, c) <= -self.safe and not risk
        return along(d, c) > 0 and not risk
