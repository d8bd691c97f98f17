"""The rules of the road on a sea (sea.py): COLREG encounters on the grid, and the rules as
forbidden moves, so that the fastest compliant route stays an exact search (plan.py).

The International Regulations for Preventing Collisions at Sea (COLREGs) say who keeps out of
whose way. Three of their steering rules can be written on a grid of one speed:
- Rule 14, head-on: both vessels turn to starboard and pass port to port;
- Rule 15, crossing: the vessel that has the other on its own starboard side keeps out of the way
  and avoids crossing ahead of it (Rule 16: early and substantially);
- Rule 17, standing on: the other keeps its course and speed, and acts on its own only when the
  give-way vessel alone can no longer avoid a collision.
Rule 13 (the overtaking vessel keeps out of the way) cannot arise here: every vessel and the USV
move one cell a step, so no vessel ever closes on another from astern. The sea's vessels never
give way: they are scripted, so the USV is always the one whose moves are judged.

Headings. A vessel's heading in a phase is its move to the next phase; the USV's heading is its
last move (UP, DOWN, LEFT, RIGHT as env.py's actions; STAY keeps it; before its first move it
has none, and no encounter is classified). A heading is a (row, col) step, rows growing downward.

The rules as forbidden moves, a condition on (cell, phase, heading, action) (`forbidden`):
- give-way (the USV gives way, Rule 15/16): never move into the cells ahead of the vessel's bow on
  its course, within BOW_REACH cells (as far as the encounter's range): entering one is crossing
  ahead of it while the two are in an encounter, so the USV passes astern of it, or waits;
- head-on (Rule 14): never turn to port; and never hold the course (or stop) while the vessel is
  dead ahead or to starboard, which would meet it bow to bow or pass starboard to starboard;
- stand-on (Rule 17): keep course and speed (the heading's move), unless that move collides: then
  Rule 17's last resort frees the USV of this rule.
Where the rules conflict, or leave only moves that collide, they yield in this order (`Rules`):
first Rule 17 (its (a)(ii): the stand-on vessel may act when the other does not keep out of the
way, and these vessels never do); then every rule, for the moves that do not collide (Rule 2(b),
departing from the rules to avoid immediate danger); where every move collides, every move is
allowed. A violation is a move the rules forbid when an allowed one exists; it costs
REWARD_VIOLATION.

    rules = Rules(sea)                      # the broken rules of every (cell, phase, heading, move)
    encounter((7, 4), (-1, 0), (4, 7), (0, -1))  # 'give-way': heading up, a vessel from starboard
"""

import numpy as np

from env import MOVES

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3  # env.py's actions, which are the USV's headings too
NO_HEADING = 4  # before the USV's first move
HEADINGS = 5  # UP, DOWN, LEFT, RIGHT and NO_HEADING: the heading part of a state
RANGE = 4  # an encounter is a vessel at most this many cells away (in rows or in columns) ...
HORIZON = 3  # ... whose course and the USV's come within one cell within this many steps: at one
# speed, a vessel RANGE cells away that comes within a cell at all does so within RANGE - 1 steps
BOW_REACH = RANGE  # give-way: its course ahead of the bow is closed as far as the range reaches
KINDS = ("head-on", "give-way", "stand-on", "none")
RULES = {"head-on": "14", "give-way": "15", "stand-on": "17"}  # the rule each kind binds by
RULE_NAMES = tuple(RULES.values())  # the bits of Rules.breaks, in this order
REWARD_VIOLATION = -10.0  # the least penalty that makes every route with a violation worse than
# every compliant arrival at any gamma < 1: a violation at step k costs -10 gamma^k, more than
# G's 10 gamma^(T - 1) at the end of the same route can bring back


def starboard(heading):
    """The right-hand side of a heading (dr, dc), with rows growing downward: facing up (-1, 0)
    starboard is to the right (0, 1); facing right (0, 1) it is down (1, 0)."""
    dr, dc = heading
    return (dc, -dr)


def encounter(usv, heading, vessel, vessel_heading):
    """The kind of encounter the USV at cell `usv` with `heading` is in with a vessel at
    `vessel` with `vessel_heading` (headings as (dr, dc) steps; heading None: the USV has not
    moved yet, and nothing is classified). One of KINDS.

    The geometry, rows growing downward: d = vessel - usv; the vessel is `ahead` by d . heading
    cells and to `side` = d . starboard(heading) cells to starboard (negative: to port).
    An encounter: the vessel is within RANGE cells (max(|dr|, |dc|) <= RANGE) and, both held on
    course, max(|dr|, |dc|) between them is at most 1 at some step k = 0 .. HORIZON.
    - head-on: reciprocal headings and the vessel ahead (ahead > 0);
    - give-way: crossing headings (at right angles) and the vessel on the USV's starboard side
      (side > 0), or dead ahead or astern (side = 0) and coming from starboard (heading to port);
    - stand-on: crossing headings and the vessel on the port side otherwise;
    - none: no encounter, the same heading (one speed: no overtaking), or reciprocal headings
      with the vessel abeam or astern (passing or gone).
    """
    # EXERCISE 12: classify an encounter on the grid (COLREG Rules 14, 15 and 17)
    if heading is None:
        return "none"
    (ur, uc), (vr, vc), (hr, hc), (wr, wc) = usv, vessel, heading, vessel_heading
    if max(abs(vr - ur), abs(vc - uc)) > RANGE:
        return "none"
    close = any(max(abs(vr + k * wr - ur - k * hr), abs(vc + k * wc - uc - k * hc)) <= 1
                for k in range(HORIZON + 1))  # fmt: skip
    if not close:
        return "none"
    sr, sc = starboard(heading)
    ahead, side = (vr - ur) * hr + (vc - uc) * hc, (vr - ur) * sr + (vc - uc) * sc
    if (wr, wc) == (-hr, -hc):
        return "head-on" if ahead > 0 else "none"
    if (wr, wc) == (hr, hc):
        return "none"
    from_starboard = side > 0 or (side == 0 and (wr, wc) == (-sr, -sc))
    return "give-way" if from_starboard else "stand-on"
    # END EXERCISE


def forbidden(usv, heading, action, vessels, hold_collides):
    """The rules that forbid `action` to the USV at `usv` with `heading` (an action 0-3 or
    NO_HEADING) among `vessels` [(cell, heading as (dr, dc))]: a set of RULE_NAMES.
    hold_collides: whether the heading's own move collides (Rule 17's last resort)."""
    # EXERCISE 12: the moves each encounter's rule forbids (COLREG Rules 14, 15 and 17)
    if heading == NO_HEADING:
        return set()
    h = tuple(MOVES[heading])
    step = tuple(MOVES[action]) if action < len(MOVES) else (0, 0)  # STAY: no move
    to = (usv[0] + step[0], usv[1] + step[1])
    sr, sc = starboard(h)
    broken = set()
    for cell, course in vessels:
        kind = encounter(usv, h, cell, course)
        if kind == "give-way":
            bow = {(cell[0] + k * course[0], cell[1] + k * course[1])
                   for k in range(1, BOW_REACH + 1)}  # fmt: skip
            if to in bow:
                broken.add(RULES[kind])
        elif kind == "head-on":
            side = (cell[0] - usv[0]) * sr + (cell[1] - usv[1]) * sc  # > 0: to starboard
            if step == (-sr, -sc) or (step in (h, (0, 0)) and side >= 0):  # a turn to port
                broken.add(RULES[kind])
        elif kind == "stand-on" and step != h and not hold_collides:
            broken.add(RULES[kind])
    return broken
    # END EXERCISE


def vessel_headings(sea):
    """[{a vessel's cell in phase t: its heading (dr, dc)}] for every phase t: its move to the
    next phase, or, for a vessel that leaves its one-way lane after this phase, its last move."""
    P, headings = sea.period, []
    for t in range(P):
        after = {before: cell for cell, before in sea.came_from[(t + 1) % P].items() if before}
        phase = {}
        for cell in sea.occupied[t]:
            nxt = after.get(cell) or _leaving(cell, sea.came_from[t][cell])
            phase[cell] = (nxt[0] - cell[0], nxt[1] - cell[1])
        headings.append(phase)
    return headings


def _leaving(cell, before):
    """The cell a vessel leaving its lane would sail to next: on along its last move."""
    return (2 * cell[0] - before[0], 2 * cell[1] - before[1])


class Rules:
    """Which rules each move breaks, for every state of a sea with the rules on.

    breaks: (H, W, P, HEADINGS, A) int, bit i set where the move breaks RULE_NAMES[i] and is not
    allowed; 0 where the move is allowed (no rule forbids it, or Rule 2(b) frees it: see the
    module docstring). A move that collides is never a violation unless a rule also forbids it.
    keep: the rules that bind (default all; fewer to measure what one rule costs). What plan.py
    needs of the rules it reads from here: names, headings, no_heading, reward, next_heading.
    """

    names, headings, no_heading, reward = RULE_NAMES, HEADINGS, NO_HEADING, REWARD_VIOLATION

    def __init__(self, sea, keep=RULE_NAMES):
        H, W, P, A = sea.height, sea.width, sea.period, sea.n_actions
        self.breaks = np.zeros((H, W, P, HEADINGS, A), dtype=np.int64)
        headings, keep = vessel_headings(sea), set(keep)
        for r in range(H):
            for c in range(W):
                if sea.grid[r, c] or (r, c) == sea.goal:
                    continue
                for t in range(P):
                    collides = [any(o[2] < 0 for o in sea.outcomes((r, c), t, a)) for a in range(A)]
                    near = [(v, h) for v, h in headings[t].items()
                            if max(abs(v[0] - r), abs(v[1] - c)) <= RANGE]  # fmt: skip
                    for heading in range(HEADINGS):
                        hold = heading < len(MOVES) and collides[heading]
                        bits = [_bits(forbidden((r, c), heading, a, near, hold) & keep)
                                for a in range(A)]  # fmt: skip
                        allowed = [not b and not x for b, x in zip(bits, collides)]
                        if not any(allowed):  # Rule 17 yields first: (a)(ii) lets it act
                            allowed = [not b & ~STAND_ON and not x for b, x in zip(bits, collides)]
                        if not any(allowed):  # Rule 2(b): moves that do not collide, or any
                            allowed = [not x for x in collides] if not all(collides) else [True] * A
                        for a in range(A):
                            self.breaks[r, c, t, heading, a] = 0 if allowed[a] else bits[a]

    @staticmethod
    def next_heading(heading, action):
        """The USV's heading after `action`: the move's direction; STAY keeps the heading."""
        return action if action < len(MOVES) else heading


STAND_ON = 1 << RULE_NAMES.index("17")  # Rule 17's bit


def _bits(rules):
    return sum(1 << i for i, name in enumerate(RULE_NAMES) if name in rules)
