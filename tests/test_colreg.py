"""The rules of the road (beyond/colreg.py) on the sea, and the fastest compliant route (plan.py).

tests/rules.py writes the rules again from their words (its own coordinates, its own reading of
the lanes, its own search over (cell, phase, heading)); here every move's broken rules and T*_COLREG
from S in every phase are compared with it on tiny seas of each kind of encounter, and planner
mutants (a rule ignored, starboard and port swapped, the heading taken from the next move) must
disagree with it. Then the Imazu suite (maps/seas/imazu/): a compliant route from every start phase
that has a route at all, T*_COLREG >= T*, and the optimal policy of the shaped rewards compliant.
"""

import glob
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from beyond import colreg, plan
from beyond.colreg import DOWN, LEFT, NO_HEADING, RIGHT, RULE_NAMES, UP
from beyond.sea import STAY, Sea
from rules import Colreg

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "maps"))
import encounters  # noqa: E402

SUITE = sorted(glob.glob(str(ROOT / "maps" / "seas" / "imazu" / "*.txt")))
# Tiny seas of 5 x 5, each vessel meeting the USV's track (S bottom middle, G top middle)
TINY = {
    "head-on": encounters.encounter_sea("t", [("head-on", 2, 0)], size=5, period=6),
    "head-on to starboard": encounters.encounter_sea("t", [("head-on", 2, 1)], size=5, period=6),
    "give-way": encounters.encounter_sea("t", [("give-way", 2, 0)], size=5, period=6),
    "stand-on": encounters.encounter_sea("t", [("stand-on", 2, 0)], size=5, period=6),
    "both sides": encounters.encounter_sea("t", [("give-way", 3, 0), ("stand-on", 1, 0)], 5, 6),
}
SETTINGS = [{}, {"stay": "yes"}, {"edge": "stay", "collision": "end"}]


def broken_of(sea, world, r, c, t, heading):
    """Sea's and the rewrite's broken rules of every action at one state, as sets of names."""
    bits = sea.rules.breaks[r, c, t, heading]
    mine = [{n for i, n in enumerate(RULE_NAMES) if bits[a] >> i & 1} for a in range(sea.n_actions)]
    theirs = world.broken((r, c), t, None if heading == NO_HEADING else heading)
    return mine, [theirs[a] for a in range(sea.n_actions)]


def disagreement(text, settings):
    """The first state where Sea's rules or T*_COLREG differ from the rewrite's, or None."""
    sea, world = Sea(text, rules="colreg", **settings), Colreg(text, **settings)
    for (r, c), t in world.states():
        for heading in range(colreg.HEADINGS):
            mine, theirs = broken_of(sea, world, r, c, t, heading)
            if mine != theirs:
                return f"at {(r, c)} phase {t} heading {heading}: {mine} against the words' {theirs}"
    ref = sea.reference()
    for t in range(sea.period):
        expected = world.t_star_colreg(world.S, t)
        got = ref.t_star_from_s[t]
        if (expected is None) != (not np.isfinite(got)) or (expected and expected != got):
            return f"T*_COLREG from S in phase {t}: {got} against the words' {expected}"
    return None


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: "-".join(s.values()) or "plain")
@pytest.mark.parametrize("name", list(TINY))
def test_the_rules_and_t_star_colreg_agree_with_their_words(name, settings):
    """Every move's broken rules, at every (cell, phase, heading), and T*_COLREG from S at every
    phase, are what tests/rules.py finds from the rules' words."""
    assert disagreement(TINY[name], settings) is None, disagreement(TINY[name], settings)


def test_the_tiny_seas_bind_every_rule():
    """The comparison above means something: on the tiny seas each rule forbids some move, and
    T*_COLREG is longer than T* from S in some phase."""
    seen, costlier = set(), False
    for text in TINY.values():
        sea = Sea(text, rules="colreg")
        seen |= {n for i, n in enumerate(RULE_NAMES) if (sea.rules.breaks >> i & 1).any()}
        ref = sea.reference()
        costlier |= bool((ref.t_star_from_s > ref.t_free_from_s).any())
    assert seen == set(RULE_NAMES), f"rules never binding on the tiny seas: {set(RULE_NAMES) - seen}"
    assert costlier, "compliance never costs a step on the tiny seas: they test too little"


def swapped_sides(heading):
    dr, dc = heading
    return (-dc, dr)  # port, where starboard belongs


def ignore_give_way(original):
    def encounter(*args):
        kind = original(*args)
        return "none" if kind == "give-way" else kind

    return encounter


def heading_from_next_move(original):
    def forbidden(usv, heading, action, vessels, hold_collides):
        return original(usv, action if action < 4 else heading, action, vessels, hold_collides)

    return forbidden


MUTANTS = {
    "rule 15 ignored": ("encounter", ignore_give_way),
    "starboard and port swapped": ("starboard", lambda original: swapped_sides),
    "heading from the next move": ("forbidden", heading_from_next_move),
}


@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_every_planner_mutant_disagrees_with_the_words(mutant, monkeypatch):
    """A planner with one mistake finds other forbidden moves or another T*_COLREG than the rules'
    words on at least one tiny sea."""
    name, make = MUTANTS[mutant]
    monkeypatch.setattr(colreg, name, make(getattr(colreg, name)))
    found = [disagreement(text, {}) for text in TINY.values()]
    assert any(found), f"the mutant '{mutant}' agrees with the words on every tiny sea"


@pytest.mark.parametrize(
    "vessel, course, expected, why",
    [
        ((4, 7), (0, -1), "give-way", "westbound from the starboard side: the USV keeps out"),
        ((4, 1), (0, 1), "stand-on", "eastbound from the port side: the USV stands on"),
        ((4, 4), (1, 0), "head-on", "southbound, dead ahead, reciprocal"),
        ((4, 5), (1, 0), "head-on", "reciprocal one column to starboard: passing within one cell"),
        ((4, 6), (1, 0), "none", "reciprocal two columns off: they pass two cells apart"),
        ((8, 4), (1, 0), "none", "reciprocal but astern: going away"),
        ((6, 4), (-1, 0), "none", "the same heading: one speed, no overtaking"),
        ((5, 4), (0, -1), "give-way", "dead ahead, crossing from starboard to port"),
        ((5, 4), (0, 1), "stand-on", "dead ahead, crossing from port to starboard"),
        ((3, 8), (0, -1), "give-way", "at the edge of the range: 4 rows and 4 columns away"),
        ((2, 8), (0, -1), "none", "one row beyond the range, though held on course it would meet"),
        ((4, 6), (0, 1), "none", "within range but going away east: the courses never close"),
    ],
)
def test_encounters_of_a_usv_heading_up(vessel, course, expected, why):
    """The USV at (7, 4) heading up (rows grow downward: up is row - 1, starboard is col + 1)."""
    assert colreg.encounter((7, 4), (-1, 0), vessel, course) == expected, why


def test_starboard_with_rows_growing_downward():
    """Heading east (0, 1), starboard is south (1, 0): a vessel coming north from below is on
    the USV's starboard side, and the USV gives way."""
    assert colreg.starboard((0, 1)) == (1, 0)
    assert colreg.encounter((3, 3), (0, 1), (6, 5), (-1, 0)) == "give-way"
    assert colreg.encounter((3, 3), (0, 1), (0, 5), (1, 0)) == "stand-on"


def test_no_heading_no_encounter():
    """Before its first move the USV has no course: nothing is classified."""
    assert colreg.encounter((7, 4), None, (6, 4), (1, 0)) == "none"


def test_the_rules_by_hand():
    """At (7, 4) heading up: a give-way vessel's bow cells are closed; head-on forbids the port
    turn and holding on; standing on forbids everything but holding on."""
    give_way = [((4, 7), (0, -1))]  # its bow cells (4, 6) .. (4, 3)
    assert colreg.forbidden((5, 4), UP, UP, give_way, False) == {"15"}, "(4, 4) is ahead of its bow"
    assert colreg.forbidden((5, 4), UP, RIGHT, give_way, False) == set()
    head_on = [((4, 4), (1, 0))]
    assert colreg.forbidden((7, 4), UP, LEFT, head_on, False) == {"14"}, "a turn to port"
    assert colreg.forbidden((7, 4), UP, UP, head_on, False) == {"14"}, "bow to bow"
    assert colreg.forbidden((7, 4), UP, RIGHT, head_on, False) == set(), "a turn to starboard"
    port_side = [((4, 3), (1, 0))]  # one column to port: holding on passes port to port
    assert colreg.forbidden((7, 4), UP, UP, port_side, False) == set()
    stand_on = [((4, 1), (0, 1))]
    assert colreg.forbidden((7, 4), UP, RIGHT, stand_on, False) == {"17"}
    assert colreg.forbidden((7, 4), UP, DOWN, stand_on, True) == set(), "Rule 17's last resort"
    assert colreg.forbidden((7, 4), NO_HEADING, LEFT, head_on, False) == set()


def test_a_move_that_collides_is_never_demanded():
    """Rule 2(b): where every move that does not collide is forbidden, they are all allowed."""
    text = "G..\n...\n...\n...\nS..\nlane 1,2 3,2 oneway every 6\n"
    sea = Sea(text, rules="colreg")
    for r, c, t, h in itertools.product(range(5), range(3), range(6), range(5)):
        if (r, c) == (0, 0) or (r, c) in sea.occupied[t]:
            continue
        safe = [all(o[2] >= 0 for o in sea.outcomes((r, c), t, a)) for a in range(4)]
        lawful = [safe[a] and not sea.rules.breaks[r, c, t, h, a] for a in range(4)]
        assert any(lawful) or not any(safe), f"no lawful move at {(r, c)} phase {t} heading {h}"


def test_step_reward_heading_and_violations():
    """Sea.step with the rules on: a move breaking Rule 14 costs -10 without ending the episode,
    info names the rule, and the heading is the last move (STAY keeps it)."""
    sea = Sea.from_file(SUITE[0], rules="colreg", stay="yes")  # head-on, S at (8, 4)
    ref, P = sea.reference(), sea.period
    phase = next(p for p in range(P)  # holding on at (7, 4) breaks Rule 14 but collides with nothing
                 if sea.rules.breaks[7, 4, (p + 1) % P, UP, UP]
                 and sea.outcomes((7, 4), (p + 1) % P, UP)[0][2] == 0)  # fmt: skip
    obs, info = sea.reset(options={"phase": phase})
    assert info["heading"] == NO_HEADING and obs[-5:].tolist() == [0, 0, 0, 0, 1]
    obs, reward, done, _, info = sea.step(UP)  # to (7, 4): now heading up, the vessel ahead
    assert (info["heading"], info["violations"], reward) == (UP, [], 0.0)
    obs, reward, done, _, info = sea.step(UP)  # holding on, bow to bow
    assert info["violations"] == ["14"] and reward == colreg.REWARD_VIOLATION and not done
    s = ref.index(*info["position"], info["phase"], info["heading"])
    assert np.array_equal(obs, sea._state_obs.reshape(ref.n_states, -1)[s])
    _, _, _, _, info = sea.step(STAY)
    assert info["heading"] == UP, "STAY keeps the heading"


def test_rules_off_leave_the_sea_as_it_was():
    """Without --rules the state, the observation and the rewards have no heading."""
    plain, ruled = Sea(TINY["give-way"]), Sea(TINY["give-way"], rules="colreg")
    assert plain.rules is None and plain.reference().breaks is None
    assert ruled.obs_dim == plain.obs_dim + colreg.HEADINGS
    assert "heading" not in plain.reset(seed=0)[1]


class Policy:
    """An agent whose greedy action at every state is given (plan.judge asks for q_values)."""

    def __init__(self, sea, actions):
        self.table, self.sea = np.eye(sea.n_actions)[actions], sea
        self.config = type("C", (), {"gamma": 0.95})

    def q_values(self, obs):
        return self.table


@pytest.mark.parametrize("path", SUITE, ids=lambda p: Path(p).stem)
def test_the_suite_has_a_compliant_route_and_the_shaped_optimum_keeps_the_rules(path):
    """Imazu case: from every start phase with a route at all there is a compliant one,
    T*_COLREG >= T*, and greedy on Q* of the shaped rewards reaches G from every start phase
    in T*_COLREG steps, breaking no rule (so the -10 of a violation is enough)."""
    sea = Sea.from_file(path, rules="colreg")
    ref = sea.reference()
    assert list(ref.s_phases) == list(ref.free_phases), "a start phase with no compliant route"
    free, star = ref.t_free_from_s[ref.s_phases], ref.t_star_from_s[ref.s_phases]
    assert np.isfinite(star).all() and (star >= free).all()
    _, Q = ref.value_iteration(0.95)
    m = plan.judge(sea, Policy(sea, np.argmax(Q, axis=1)), gamma=0.95)
    assert m["success"] == 1.0 and m["compliant"] == 1.0 and m["optimal_share"] == 1.0, m


def test_the_judge_counts_violations_per_start_phase(tmp_path):
    """Always UP on the head-on case breaks Rule 14 (or collides) from the phases where the
    vessel comes; the judge counts it per start phase and the sea is not solved."""
    sea = Sea.from_file(SUITE[0], rules="colreg")
    verdict = sea.judge(Policy(sea, np.zeros(sea.reference().n_states, dtype=int)))["sea"]
    assert len(verdict["violations"]) == verdict["phases"] == len(verdict["t_star_free"])
    assert sum(v["14"] for v in verdict["violations"]) > 0 and not verdict["solved"]
    assert verdict["compliant"] < 1.0 and verdict["rules"] == "colreg"
    json.loads(json.dumps(verdict))
