"""A second judge of the rules of the road, for the tests: relative motion over a whole route.

tests/rules.py's Seaman steps a route through the rules' own states (a course, duties that begin
and end). This judge reads no course and keeps no state: it looks at the whole route at once, the
USV's cells and each vessel's cells step by step, in the frame the Imazu table is published in
(the own ship bound from S to G along the line L between them), and asks of each vessel the
question COLREG asks in words:
- head-on (Rule 14), a vessel whose track meets the line on the reciprocal course: the USV never
  moves to port of L while it is ahead and close, and its track passes down the USV's port side
  (where it first comes abeam, it is to port);
- give-way (Rule 15), a vessel crossing from starboard: the USV passes astern of it, never
  across its track ahead (never on a cell of its track the vessel has still to reach, BOW cells
  on);
- overtaking (Rule 13), a vessel on L's course: the same, clear of it until past;
- stand-on (Rule 17), a vessel crossing from port: while it is at risk, the first move keeps L
  (course and speed) unless that move is unsafe, and no move turns to port of L, toward it;
- and the safe distance (Rule 8): after every move at least `safe` cells from every vessel.
"Close" is the words' risk of collision: the vessel within FAR cells and, the USV going on along L
one cell a step and the vessel along its track, the two within `safe` cells in one of the next
WARNING steps; the move that brings a vessel close is judged with the moves after it. A vessel is
past when it is abeam or astern (head-on), when the USV is abaft its beam and no longer close
(crossing), or `safe` cells astern and no longer close (overtaking).
"""

from rules import STAY, STEP, World

WARNING, FAR, BOW = 4, 8, 4


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def gap(a, b):
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def sign(d):
    return ((d[0] > 0) - (d[0] < 0), (d[1] > 0) - (d[1] < 0))


class Lookout(World):
    """`judge(phase, actions)`: [(move number, rule)] of the route from S in `phase`."""

    def __init__(self, text, safe, **settings):
        super().__init__(text, **settings)
        self.safe = safe
        dr, dc = self.G[0] - self.S[0], self.G[1] - self.S[1]  # L: the axis G is farther along
        self.L = (sign((dr, 0)) if abs(dr) >= abs(dc) else sign((0, dc)))
        self.port = (-self.L[1], self.L[0])  # L turned a quarter to the left
        # (rows grow downward: facing up (-1, 0), port is (0, -1))

    def route(self, phase, actions):
        """The USV's cells u[0..n] and the moves' steps, until the route ends."""
        u, steps = [self.S], []
        for k, a in enumerate(actions):
            ((cell, reward, ended, hit),) = self.outcomes(u[-1], (phase + k) % self.P, a).keys()
            u.append(cell)
            steps.append(STEP[a])
            if ended:
                break
        return u, steps

    def tracks(self, phase, n):
        """Each vessel's cells at steps 0 .. n + the look-ahead (None before it enters or after
        it leaves), each vessel followed by the cell it came from."""
        horizon = n + 4 * (WARNING + BOW) + 2 * self.P
        followed, out = {}, []
        for k in range(horizon + 1):
            now = self.vessels[(phase + k) % self.P]
            mine = {}
            for cell, before in now.items():
                j = followed.get(before) if k and before is not None else None
                if j is None:
                    j = len(out)
                    out.append([None] * k)
                out[j].append(cell)
                mine[cell] = j
            for j, cells in enumerate(out):
                if len(cells) < k + 1:
                    cells.append(None)
            followed = mine
        return out

    def kind(self, phase, cells):
        """The kind of a vessel's encounters, from its course where its track comes nearest the
        line from S to G (the published frame: the own ship on L)."""
        seen = [(k, c) for k, c in enumerate(cells) if c is not None]
        off = [abs(dot((c[0] - self.S[0], c[1] - self.S[1]), self.port)) for _, c in seen]
        k, cell = seen[off.index(min(off))]
        c = self.legs[(phase + k) % self.P][cell]  # its lane's leg there
        if c == self.L:
            return "overtaking"
        if c == (-self.L[0], -self.L[1]):
            return "head-on"
        return "give-way" if dot(c, self.port) > 0 else "stand-on"  # from starboard: to port

    def close(self, u, cells, k):
        """The vessel within FAR cells at step k and, the USV on along L, within `safe` cells in
        one of the next WARNING steps."""
        v = cells[k]
        if v is None or gap(u, v) > FAR:
            return False
        return any(cells[k + i] is not None
                   and gap((u[0] + i * self.L[0], u[1] + i * self.L[1]), cells[k + i]) <= self.safe
                   for i in range(1, WARNING + 1))  # fmt: skip

    def ahead_of_bow(self, cell, cells, k):
        """Whether `cell` is one of the next BOW cells the vessel has still to reach after k."""
        if cells[k] is None:  # not on the chart yet: no track ahead of it to cross
            return False
        ahead = []
        for v in cells[k + 1 :]:
            if v is None or len(ahead) == BOW:
                break
            if v != (ahead[-1] if ahead else cells[k]):
                ahead.append(v)
        return cell in ahead

    def past(self, kind, u, cells, k):
        v = cells[k]
        if v is None or gap(u, v) > FAR:
            return True
        d = (v[0] - u[0], v[1] - u[1])
        if kind == "head-on":
            return dot(d, self.L) <= 0
        course = sign(next(((w[0] - v[0], w[1] - v[1]) for w in cells[k + 1 :]
                            if w is not None and w != v), (0, 0)))  # fmt: skip
        if kind == "overtaking":
            return dot(d, course) <= -self.safe and not self.close(u, cells, k)
        return dot(d, course) > 0 and not self.close(u, cells, k)

    def judge(self, phase, actions):
        u, steps = self.route(phase, actions)
        n, out = len(steps), []
        fleet = self.tracks(phase, n)
        for m in range(n):  # Rule 8 after every move (a collision is no matter of distance)
            (_, reward, _, hit), = self.outcomes(u[m], (phase + m) % self.P, actions[m]).keys()
            if not hit and any(v[m + 1] is not None and 0 < gap(u[m + 1], v[m + 1]) < self.safe
                               for v in fleet):  # fmt: skip
                out.append((m, "8"))
        for cells in fleet:
            if all(c is None for c in cells[: n + 1]):
                continue
            kind = self.kind(phase, cells)
            k = 0
            while k < n:  # an encounter that would begin where the route ends is none
                if not self.close(u[k], cells, k) or self.past(kind, u[k], cells, k):
                    k += 1  # no risk, or already past: no encounter begins
                    continue
                start = k  # close from step `start`: judged from the move into it on
                end = next((j for j in range(start + 1, n + 1) if self.past(kind, u[j], cells, j)),
                           None)  # fmt: skip
                last = n if end is None else end
                out += self._encounter(kind, u, steps, cells, start, last, phase, actions)
                k = last + 1 if end is not None else n + 1
        return sorted(set(out))

    def _encounter(self, kind, u, steps, cells, start, end, phase, actions):
        """The breaches of one encounter, close from step `start` until past at step `end`."""
        out = []
        first = start - 1 if start and cells[start - 1] is not None else start
        moves = range(first, end)  # the move into `start` (the vessel on the chart), on until past
        if kind in ("give-way", "overtaking"):
            rule = "15" if kind == "give-way" else "13"
            out += [(m, rule) for m in moves if self.ahead_of_bow(u[m + 1], cells, m)]
        elif kind == "head-on":
            out += [(m, "14") for m in moves if steps[m] == self.port]
            v = cells[end]
            if v is not None and end <= len(steps) and dot((v[0] - u[end][0], v[1] - u[end][1]),
                                                           self.L) <= 0:  # fmt: skip
                if dot((v[0] - u[end][0], v[1] - u[end][1]), self.port) <= 0:
                    out.append((end - 1, "14"))  # abeam to starboard: not port to port
        else:
            out += [(m, "17") for m in moves if steps[m] == self.port]
            if start < len(steps) and steps[start] != self.L and not self._unsafe(
                    u, cells, start, phase):  # fmt: skip
                out.append((start, "17"))
        return out

    def _unsafe(self, u, cells, k, phase):
        """Whether going on along L from step k would collide or end within `safe` cells."""
        hold = next(a for a, s in STEP.items() if s == self.L and a != STAY)
        ((to, reward, _, hit),) = self.outcomes(u[k], (phase + k) % self.P, hold).keys()
        return reward < 0 or hit or any(gap(to, v) < self.safe for v in self.vessels[
            (phase + k + 1) % self.P])  # fmt: skip
