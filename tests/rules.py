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
