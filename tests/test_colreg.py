"""The rules of the road (beyond/colreg.py) judged on whole routes, and the fastest compliant
route (plan.py).

tests/rules.py's Seaman reads the rules' words again, in its own geometry (complex numbers,
north up), follows each vessel through a whole route and judges it as a seaman would: from the
start of an encounter to its end, the side a head-on vessel is passed on, crossing ahead at any
heading, the closest approach. Here: the routes that escaped the former per-move rules are
violations; the exact optimum's route from every start phase of every Imazu case passes the
Seaman's judge; on tiny seas the shortest route the Seaman accepts is T*_COLREG; and planner
mutants (an obligation dropped after a turn, the first move unjudged, the passing side read
from the current move, the safe distance ignored) fail.
"""

import glob
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from beyond import colreg, plan
from beyond.colreg import DOWN, LEFT, RIGHT, RULE_NAMES, UP
from beyond.sea import STAY, Sea
from motion import Lookout
from rules import Seaman
from tables import policy

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "maps"))
import encounters  # noqa: E402

SUITE = sorted(glob.glob(str(ROOT / "maps" / "seas" / "imazu" / "*.txt")))
FORMER = ROOT / "tests" / "fixtures" / "former_imazu"  # the suite before it was rebuilt
JOG = ROOT / "tests" / "fixtures" / "jog_imazu"  # and the one whose on-line targets jogged
MOVES = {"U": UP, "D": DOWN, "L": LEFT, "R": RIGHT, "S": STAY}
SEVEN = "...G...\n" + ".......\n" * 5 + "...S...\nlane 3,6 3,0 oneway every 8 at 0\n"
HEAD_ON_9X7 = "...G...\n" + ".......\n" * 7 + "...S...\nlane 1,3 7,3 oneway every 12 at 0\n"
# Routes that the rules as one-move conditions let through (what a seaman calls a violation),
# each with the safe distances it is one at
ESCAPES = {
    "a port turn beside a vessel from starboard, then ahead of its bow": (
        SEVEN, 7, "U U L U U U U R", (1, 2)),
    "the former case 02, the same from phase 11": (
        (FORMER / "02_crossing_from_starboard.txt").read_text(), 11, "U U U L U U U U U R",
        (1, 2)),
    "a head-on jog and back-off": (HEAD_ON_9X7, 0, "U L U D U U U U U U U R", (1, 2)),
    "the first move to port, head-on": (
        (FORMER / "01_head-on.txt").read_text(), 5, "L U U U U U U U U R", (1, 2)),
    "the former case 12's jog": (
        (FORMER / "12_head-on_to_starboard_and_crossing_from_port.txt").read_text(), 0,
        "U U R L U U U U U U", (1, 2)),
    # read from the last move, not the course: a stop, a jog and the move that starts it
    "a port side-step with the head-on target dead ahead": (
        (JOG / "01_head-on.txt").read_text(), 3, "U D L R U U U U U U", (1, 2)),
    "a back-off into the track of a vessel from starboard": (
        (JOG / "02_crossing_from_starboard.txt").read_text(), 17, "U U U U U U D D U U U U", (2,)),
    "the same at a safe distance of one, a step later": (
        (JOG / "02_crossing_from_starboard.txt").read_text(), 18, "U U U U U U D D U U U U", (1,)),
    "the same ahead of the 45 degree target": (
        (JOG / "07_overtaking_and_crossing_from_starboard.txt").read_text(), 17,
        "U U U U U D U U U U", (2,)),
    "a stop that hides the risk, then across the bow": (
        (JOG / "02_crossing_from_starboard.txt").read_text(), 19, "U U U U D U U U U U", (2,)),
    "across the bow on the move that starts the encounter": (SEVEN, 5, "U U L U U U U R", (2,)),
    "two port turns before the head-on target": (
        Path(SUITE[0]).read_text(), 0, "L U L U U U U U U U R R", (1, 2)),
}  # fmt: skip


def tiny(kinds, size=7, period=10):
    """A small encounter sea: the courses of maps/encounters.py on a size x size chart."""
    return encounters.encounter_sea("tiny", kinds, size=size, period=period)[0]


TINY = {
    "head-on": tiny([180]),
    "crossing from starboard": tiny([-90]),
    "crossing from port": tiny([90]),
    "overtaking": tiny([encounters.SLOW]),
    "head-on down a straight lane": HEAD_ON_9X7,
}


def env_violations(text, phase, actions, **settings):
    """Step the Sea with the rules on through `actions` from S in `phase`: the rules it counts."""
    sea = Sea(text, rules="colreg", **settings)
    sea.reset(options={"phase": phase})
    found = []
    for a in actions:
        _, _, terminated, truncated, info = sea.step(a)
        found += info["violations"]
        if terminated or truncated:
            break
    return found


@pytest.mark.parametrize(
    "name, safe",
    [pytest.param(n, safe, marks=() if safe == ESCAPES[n][3][0] else pytest.mark.slow)
     for n in ESCAPES for safe in ESCAPES[n][3]],
)  # fmt: skip
def test_the_escapes_of_one_move_are_violations(name, safe):
    """Each route that escaped a reading of the rules move by move (the last move as the
    course, the move that starts an encounter unjudged) breaks a rule of an encounter, by the
    Sea's count, the Seaman's and the Lookout's, at the safe distances it is one at."""
    text, phase, route, _ = ESCAPES[name]
    actions = [MOVES[m] for m in route.split()]
    counted = env_violations(text, phase, actions, safe=safe)
    judged, _ = Seaman(text, safe).judge(phase, actions)
    seen = Lookout(text, safe).judge(phase, actions)
    assert counted, f"{name}: the Sea counts no violation of {route} from phase {phase}"
    assert judged, f"{name}: the Seaman finds no violation of {route} from phase {phase}"
    assert seen, f"{name}: the Lookout finds no violation of {route} from phase {phase}"
    for who, rules in (("the Sea", counted), ("the Seaman", [r for _, r in judged]),
                       ("the Lookout", [r for _, r in seen])):  # fmt: skip
        assert set(rules) - {"8"}, f"{name}: {who} finds only the safe distance broken ({rules})"


def test_a_vessel_leaving_the_chart_is_read_by_the_leg_it_sails():
    """A vessel about to leave the chart on the reciprocal course two columns to port is no
    encounter: its course is the leg it sails, not the jog behind it, and a route passing it
    breaks no rule (the Sea, the Seaman and the Lookout)."""
    text, route = (JOG / "01_head-on.txt").read_text(), "R U U U U U U U U L"
    actions = [MOVES[m] for m in route.split()]
    assert env_violations(text, 9, actions) == []
    assert Seaman(text, 2).judge(9, actions)[0] == [] and Lookout(text, 2).judge(9, actions) == []


def optimal_route(sea, phase):
    """A fastest compliant route from S in `phase`: at each state a move whose outcome breaks no
    rule, does not collide, and leads one step nearer G by T*_COLREG."""
    ref = sea.reference()
    s, actions = ref.start_ids[phase], []
    while True:
        for a in range(sea.n_actions):
            ok = ref.prob[s, a, 0] == 1 and ref.reward[s, a, 0] >= 0
            if ok and ref.arrive[s, a, 0] and ref.T[s] == 1:
                return actions + [a]
            if ok and not ref.done[s, a, 0] and ref.T[ref.next[s, a, 0]] == ref.T[s] - 1:
                actions.append(a)
                s = ref.next[s, a, 0]
                break
        else:
            raise AssertionError(f"no move of T* from state {ref.states[s]}")


def seaman_passes(text, safe, differ=(), left_out=(), **settings):
    """Problems with the optimum's routes from every start phase: a phase without a compliant
    route that plan.Reference.left_out does not name (or that `left_out` does not expect), a
    route of other than T*_COLREG moves, a rule broken by the Seaman's judge, and one broken by
    the Lookout's but in the start phases `differ` names (there the two judges differ)."""
    sea, judge = Sea(text, rules="colreg", safe=safe, **settings), Seaman(text, safe, **settings)
    lookout, ref, problems = Lookout(text, safe, **settings), sea.reference(), []
    missing = set(ref.free_phases.tolist()) - set(ref.s_phases.tolist())
    named = {p for p, why in ref.left_out().items() if why != "no route from S without a collision"}
    if missing != named or missing != set(left_out):
        problems.append(f"no compliant route from phases {sorted(missing)}: {ref.left_out()}")
    for phase in ref.s_phases:
        actions = optimal_route(sea, phase)
        if len(actions) != ref.t_star_from_s[phase] or ref.t_star_from_s[phase] < ref.t_free_from_s[phase]:
            problems.append(f"phase {phase}: {len(actions)} moves, T* {ref.t_free_from_s[phase]}")
        broken, closest = judge.judge(int(phase), actions)
        seen = lookout.judge(int(phase), actions)
        route = " ".join("UDLRS"[a] for a in actions)
        if broken or closest < safe:
            problems.append(f"phase {phase}: {route} breaks {broken}, closest {closest}")
        if bool(seen) != (int(phase) in differ):
            problems.append(f"phase {phase}: {route}, the Lookout finds {seen}")
    return problems


FAST = ("01_",)  # head-on: the fast tier (the rest in the slow one)
ENCOUNTERS = sorted(glob.glob(str(ROOT / "maps" / "seas" / "encounters" / "heldout_*.txt")))
# Where the judges differ on the optimum's route: it wanders off the published course (up, S to
# G) and back, so that the Seaman reads an encounter from a course other than the Lookout's
# frame: a turn to port of up toward a vessel from port that, by the Seaman's course when the
# encounter began, is no turn to port; a vessel met while the USV runs west, by its course a
# crossing, in the published frame head-on.
DIFFER = {"04": {22}, "05": {19}, "08": {19}, "10": {21}, "13": {19, 20, 21},
          "17": {0, 20, 21, 22}, "heldout_2": {21}, "heldout_3": {20, 21, 22},
          "heldout_4": {21}}  # fmt: skip
LEFT_OUT = {"19": {21, 23}, "20": {17, 18, 19, 20}, "21": {21}, "heldout_4": {23}}  # no route


def key(path):
    stem = Path(path).stem
    return stem if stem.startswith("heldout") else stem[:2]


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=() if Path(p).name.startswith(FAST) else pytest.mark.slow)
     for p in SUITE + ENCOUNTERS],
    ids=lambda p: Path(p).stem,
)  # fmt: skip
def test_the_optimum_keeps_the_rules_by_both_judges(path):
    """From every start phase of the Imazu case or held-out encounter sea: a compliant route
    exists wherever a route does, but from the phases named with their reason; T*_COLREG >= T*;
    the optimum's route breaks no rule by the Seaman's judge and keeps the default safe
    distance, and none by the Lookout's but in the phases where the two are known to differ."""
    k = key(path)
    problems = seaman_passes(Path(path).read_text(), colreg_default_safe(),
                             DIFFER.get(k, ()), LEFT_OUT.get(k, ()))  # fmt: skip
    assert not problems, "\n".join(problems[:5])


PUBLISHED = {"head-on": "head-on", "overtaking": "overtaking", "crossing from port": "stand-on",
             "crossing from starboard": "give-way"}  # fmt: skip


def kinds_at_the_start(number):
    """[(published kind, the kind it begins as)] of every encounter that begins along the
    optimum's route from every start phase of Imazu case `number`."""
    text = Path(SUITE[number - 1]).read_text()
    courses, lane_of = encounters.IMAZU[number - 1][1], encounters.lanes_by_cell(text)
    sea, out = Sea(text, rules="colreg"), []
    for phase in sea.reference().s_phases:
        actions, before = optimal_route(sea, int(phase)), set()
        sea.reset(options={"phase": int(phase)})
        t, ended = int(phase), False
        while True:
            now = {lane_of[(t, x)]: kind for x, kind, _, _ in sea.obligations}
            out += [(PUBLISHED[encounters.published_kind(courses[j])], now[j])
                    for j in now if j not in before]  # fmt: skip
            before = set(now)
            if ended or not actions:
                break
            _, _, ended, _, info = sea.step(actions.pop(0))
            t = info["phase"]
            ended = ended or not actions
    return out


@pytest.mark.slow
def test_encounters_begin_as_the_published_kind():
    """Along the optimum's routes from every start phase of the 22 cases, the encounters with
    each target begin as the kind the published table gives it, most of the time: from other
    phases than 0 a target may be met after it has crossed the own ship's course (a vessel from
    port, then on the starboard bow: give-way), and that share is measured here."""
    pairs = [pair for number in range(1, 23) for pair in kinds_at_the_start(number)]
    for kind in PUBLISHED.values():
        begun = [b for published, b in pairs if published == kind]
        share = sum(b == kind for b in begun) / len(begun)
        assert share >= 0.85, f"{kind}: {share:.0%} of {len(begun)} encounters begin as {kind}"


def test_a_phase_without_a_compliant_route_is_named_with_its_reason():
    """Case 20's overtaken target enters beside S: from the phases it is there no route keeps
    the safe distance, and plan.Reference.left_out says so, as does Sea.judge (summary.json's
    sea section); without the rules none is left out."""
    sea = Sea(Path(SUITE[19]).read_text(), rules="colreg")
    assert sea.reference().left_out() == {
        t: "a vessel within the safe distance of S" for t in (17, 18, 19, 20)}
    assert Sea(Path(SUITE[19]).read_text()).reference().left_out() == {}
    agent = policy(sea, np.zeros(sea.reference().n_states, dtype=int))  # the sea's, any policy
    left = sea.judge(agent)["sea"]["left_out"]
    assert left == {str(t): "a vessel within the safe distance of S" for t in (17, 18, 19, 20)}


def colreg_default_safe():
    from beyond.sea import SeaConfig

    return SeaConfig.safe


@pytest.mark.parametrize(
    "name, safe",
    [pytest.param(n, s, marks=() if (n, s) == ("head-on", 2) else pytest.mark.slow)
     for n in TINY for s in (1, 2)],
)  # fmt: skip
def test_on_tiny_seas_the_seamans_shortest_route_is_t_star_colreg(name, safe):
    """From every start phase the Seaman's own search (over its own states: cell, step, heading,
    duties) finds a compliant route of T*_COLREG moves and none shorter: the planner is neither
    looser nor stricter than the words."""
    assert not t_star_disagreements(TINY[name], safe), t_star_disagreements(TINY[name], safe)


def t_star_disagreements(text, safe, phases=None):
    """The start phases where the Seaman's shortest compliant route is not T*_COLREG."""
    sea, judge = Sea(text, rules="colreg", safe=safe), Seaman(text, safe)
    ref, out = sea.reference(), []
    for phase in ref.s_phases if phases is None else phases:
        best = judge.shortest(int(phase), int(ref.t_star_from_s[phase]) + 1)
        if best != ref.t_star_from_s[phase]:
            out.append(f"phase {phase}: the Seaman's {best}, T*_COLREG {ref.t_star_from_s[phase]}")
    return out


def move_disagreements(text, safe, limit=None):
    """States of the planner where a move's broken rules differ from the Seaman's verdict on
    that move from the same state (its duties rebuilt from the planner's obligations)."""
    sea, judge = Sea(text, rules="colreg", safe=safe), Seaman(text, safe)
    ref, P, W, out = sea.reference(), sea.period, sea.width, []
    fleet = judge._fleet_for(0, 2 * P)
    for s, (base, course, obligations) in enumerate(ref.states[:limit]):
        cell, k = (base // P // W, base // P % W), base % P + P  # a step of phase base % P
        names = {v: n for n, v in fleet[k].items()}
        c, stopped = COMPASS_OF[course % 4], course >= 4
        duties = {names[x]: (kind, COMPASS_OF[h0] if h0 >= 0 else c, not freed)
                  for x, kind, h0, freed in obligations}  # fmt: skip
        for a in range(sea.n_actions):
            if ref.prob[s, a, 0] != 1:
                continue
            _, broken, _, _, _ = judge.move(0, (k, cell, c, stopped, duties), a)
            mine = {n for i, n in enumerate(RULE_NAMES) if ref.breaks[s, a, 0] >> i & 1}
            if mine != set(broken):
                out.append(f"{ref.states[s]} move {'UDLRS'[a]}: {sorted(mine)}, the Seaman's "
                           f"{sorted(set(broken))}")  # fmt: skip
    return out


COMPASS_OF = {UP: 1j, DOWN: -1j, LEFT: -1, RIGHT: 1}


@pytest.mark.parametrize(
    "name, safe",
    [pytest.param(n, s, marks=() if (n, s) == ("head-on", 1) else pytest.mark.slow)
     for n in TINY for s in (1, 2)],
)  # fmt: skip
def test_every_move_of_every_state_is_judged_as_the_seaman_judges_it(name, safe):
    """At every state the planner reaches on a tiny sea, each move breaks the rules the Seaman
    says it breaks from the same state: the rules agree move by move, not only on the optimum."""
    problems = move_disagreements(TINY[name], safe)
    assert not problems, f"{len(problems)} moves disagree, e.g.\n" + "\n".join(problems[:5])


def dropped_after_a_turn(original):
    def advance(self, cell, phase, heading, obligations, action, to, hit=False):
        h2, kept, bits = original(self, cell, phase, heading, obligations, action, to, hit)
        if action < 4 and action != heading:  # a turn forgets what was in force
            kept = tuple(sorted(o for o in self.fresh(to, (phase + 1) % self.sea.period, h2)))
        return h2, kept, bits

    return advance


def first_move_unjudged(original):
    def fresh(self, cell, phase, heading, taken=()):
        return [] if cell == self.sea.start else original(self, cell, phase, heading, taken)

    return fresh


def side_from_the_move(original):
    def forbidden(kind, h0, freed, step, to, vessel_after, bow, hold_unsafe):
        if kind != "head-on":
            return original(kind, h0, freed, step, to, vessel_after, bow, hold_unsafe)
        if step == (-colreg.starboard(h0)[0], -colreg.starboard(h0)[1]):
            return "14"
        h = step if step != (0, 0) else h0  # the side read from this move, not the encounter's
        if vessel_after is not None:
            d = (vessel_after[0] - to[0], vessel_after[1] - to[1])
            if colreg.dot(d, h) <= 0 and colreg.dot(d, colreg.starboard(h)) >= 0:
                return "14"
        return None

    return forbidden


MUTANTS = {
    "an obligation dropped after a turn": (colreg.Rules, "advance", dropped_after_a_turn),
    "the first move unjudged": (colreg.Rules, "fresh", first_move_unjudged),
    "the passing side read from the current move": (colreg, "forbidden", side_from_the_move),
    "the safe distance ignored": (colreg, "BIT", lambda bit: {**bit, "8": 0}),
}
MUTANT_SEAS = [SUITE[0], SUITE[1], SUITE[11]]  # head-on, crossing from starboard, three targets


@pytest.mark.slow
@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_every_planner_mutant_fails_the_seaman(mutant, monkeypatch):
    """A planner with one mistake lets an escape of one move through again, or plans, on a
    tiny sea or a suite case, a route the Seaman calls a violation, or a T*_COLREG other than
    the Seaman's shortest compliant route."""
    owner, name, make = MUTANTS[mutant]
    monkeypatch.setattr(owner, name, make(getattr(owner, name)))
    for text, phase, route, safes in ESCAPES.values():
        for safe in safes:
            if not env_violations(text, phase, [MOVES[m] for m in route.split()], safe=safe):
                return  # an escape the mutant lets through again
    if move_disagreements(HEAD_ON_9X7, 1) or move_disagreements(TINY["crossing from port"], 1):
        return
    for text in TINY.values():
        for safe in (1, 2):
            if seaman_passes(text, safe) or t_star_disagreements(text, safe):
                return
    for path in MUTANT_SEAS:
        if seaman_passes(Path(path).read_text(), 2):
            return
    pytest.fail(f"the mutant '{mutant}' passes the Seaman on every sea tried")


def test_step_reward_course_violations_and_observation():
    """Sea.step with the rules on: a port turn in a head-on encounter costs -10 without ending
    the episode and info names Rule 14; the course starts toward G, a turn is the new course,
    STAY keeps it, and the observation is the state's row of the table (the course and the
    encounter in force among its features)."""
    sea = Sea(HEAD_ON_9X7, rules="colreg", stay="yes")
    obs, info = sea.reset(options={"phase": 0})
    assert info["course"] == UP and sea.obligations and sea.obligations[0][1] == "head-on"
    feats = obs[-colreg.N_FEATURES :]
    assert feats[UP] == 1 and feats[colreg.COURSE_STATES] == 1, "course up, a head-on in force"
    obs, reward, done, _, info = sea.step(LEFT)
    assert info["violations"] == ["14"] and reward == colreg.REWARD_VIOLATION and not done
    assert info["course"] == LEFT
    s = sea.reference().ids[(sea._base(), sea.course, sea.obligations)]
    assert np.array_equal(obs, sea._state_obs[s])
    _, _, _, _, info = sea.step(STAY)
    assert info["course"] == LEFT, "STAY keeps the course"


def test_a_move_back_is_a_stop_and_a_second_one_a_reversal():
    """A seaman's course on the grid (colreg.steer): a move back against the course keeps the
    course and marks a stop; the move ahead again is under way on it; two moves back in a row
    reverse it; a move to the side is a turn whatever came before; STAY keeps both."""
    stopped = colreg.COURSES  # added to a course when stopped
    assert colreg.steer(UP, DOWN) == UP + stopped
    assert colreg.steer(UP + stopped, UP) == UP
    assert colreg.steer(UP + stopped, DOWN) == DOWN
    assert colreg.steer(UP + stopped, LEFT) == LEFT
    assert colreg.steer(RIGHT, LEFT) == RIGHT + stopped
    assert colreg.steer(RIGHT + stopped, STAY) == RIGHT + stopped
    assert colreg.steer(LEFT, UP) == UP


def test_a_heading_line_and_its_errors():
    """`heading right` sets the USV's course at S; a bad heading line is refused in one line;
    the safe distance without the rules is refused."""
    sea = Sea(SEVEN + "heading right\n", rules="colreg")
    assert sea.reset(options={"phase": 0})[1]["course"] == RIGHT
    with pytest.raises(ValueError, match="heading up|down|left|right"):
        Sea(SEVEN + "heading north\n")
    with pytest.raises(ValueError, match="safe distance"):
        Sea(SEVEN, safe=3)


def test_rules_off_leave_the_sea_as_it_was():
    """Without --rules the state, the observation and the rewards have no course or encounter."""
    plain, ruled = Sea(TINY["head-on"]), Sea(TINY["head-on"], rules="colreg")
    assert plain.rules is None and plain.reference().breaks is None
    assert ruled.obs_dim == plain.obs_dim + colreg.N_FEATURES
    assert "course" not in plain.reset(seed=0)[1]


def test_the_judge_counts_violations_and_the_closest_approach(tmp_path):
    """Always UP on the head-on case breaks Rule 14 or the safe distance (or collides) from the
    phases where the vessel comes; the judge counts it per start phase, reports the closest
    approach per phase, and the sea is not solved."""
    sea = Sea.from_file(SUITE[0], rules="colreg")
    verdict = sea.judge(policy(sea, np.zeros(sea.reference().n_states, dtype=int)))["sea"]
    assert len(verdict["violations"]) == verdict["phases"] == len(verdict["closest"])
    assert sum(v["14"] + v["8"] for v in verdict["violations"]) > 0 and not verdict["solved"]
    assert min(c for c in verdict["closest"] if c is not None) <= 1
    json.loads(json.dumps(verdict))


def test_the_optimum_of_the_shaped_rewards_keeps_the_rules():
    """Greedy on Q* of the shaped rewards (a violation -10) reaches G from every start phase of
    a suite case in T*_COLREG steps breaking no rule: -10 is enough to make the rules win."""
    sea = Sea.from_file(SUITE[1], rules="colreg")
    _, Q = sea.reference().value_iteration(0.95)
    m = plan.judge(sea, policy(sea, np.argmax(Q, axis=1)), gamma=0.95)
    assert m["success"] == 1.0 and m["compliant"] == 1.0 and m["optimal_share"] == 1.0, m


@pytest.mark.slow
def test_the_suite_files_are_what_the_script_writes(tmp_path):
    """maps/seas/imazu/ is exactly `python maps/encounters.py DIR`'s output: Imazu's 22 cases."""
    encounters.main([str(tmp_path)])
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == [Path(p).name for p in SUITE] and len(written) == 22
    for name in written:
        assert (tmp_path / name).read_text() == (ROOT / "maps/seas/imazu" / name).read_text(), name


@pytest.mark.parametrize("number", range(1, 23))
def test_each_case_has_the_published_targets_meeting_the_own_ship(number):
    """Case N has as many lanes as the published table has targets, each on a track of its own;
    every lane begins and ends at the chart's edge; from phase 0, held on course, every target
    comes within one cell of the USV at the centre within one step of the published meeting
    time, and its encounter begins as the published kind; no vessel passes through S or G or
    next to them, but those that sail beside the own ship's line or at 2:1 (within one cell)."""
    name, courses = encounters.IMAZU[number - 1]
    text = Path(SUITE[number - 1]).read_text()
    lanes = [line for line in text.splitlines() if line.startswith("lane")]
    assert len(lanes) == len(courses), f"case {number}: {len(lanes)} lanes, {len(courses)} targets"
    sea, last, mid = Sea(text), encounters.SIZE - 1, encounters.SIZE // 2
    tracks = [frozenset(map(tuple, track)) for track in sea.tracks]
    assert len(set(tracks)) == len(tracks), f"case {number}: two targets sail one track"
    for track in sea.tracks:
        for end in (track[0], track[-1]):
            assert set(end) & {0, last}, f"case {number}: a lane ends at {tuple(end)}, in open water"
    meeting = {v for t in range(mid - 1, mid + 2) for v in sea.occupied[t]
               if max(abs(v[0] - (last - t)), abs(v[1] - mid)) <= 1}  # fmt: skip
    assert len(meeting) >= len(courses), f"case {number}: not every target meets the USV"
    kinds = encounters.classified(text)
    KIND = {"head-on": "head-on", "overtaking": "overtaking", "crossing from port": "stand-on",
            "crossing from starboard": "give-way"}  # fmt: skip
    for j, course in enumerate(courses):
        published = KIND[encounters.published_kind(course)]
        assert kinds.get(j) == published, (
            f"case {number}: the target on course {course} begins as {kinds.get(j)}, "
            f"published {published}")
        fine = course in (180, encounters.SLOW) or encounters.GRID_COURSE[course][0] == -2
        alone = Sea("\n".join([ln for ln in text.splitlines() if not ln.startswith("lane")]
                               + [lanes[j]]) + "\n")  # fmt: skip
        nearest = min(max(abs(v[0] - c[0]), abs(v[1] - c[1])) for c in (sea.start, sea.goal)
                      for cells in alone.occupied for v in cells)  # fmt: skip
        assert nearest >= (1 if fine else 2), (
            f"case {number}: the target on course {course} passes {nearest} cell from S or G")


def test_staircase_and_slow_lanes():
    """A 45 degree segment is walked as a staircase, a row step then a column step, and a lane
    with `pace 2` holds each cell two steps (its vessel's course read over its next cells)."""
    text = "G....\n.....\n.....\n.....\n....S\nlane 4,0 0,4 oneway every 10\n"
    sea = Sea(text)
    assert [tuple(c) for c in sea.tracks[0][:4]] == [(4, 0), (3, 0), (3, 1), (2, 1)]
    slow = Sea("G....\n.....\n.....\n.....\n....S\nlane 0,2 4,2 oneway every 10 pace 2\n")
    cells = [sorted(slow.occupied[t]) for t in range(4)]
    assert cells == [[(0, 2)], [(0, 2)], [(1, 2)], [(1, 2)]], cells
    tr = colreg.Traffic(Sea(text))
    assert tr.course[1][(3, 0)] == (-1, 1), "a staircase's course is its diagonal"


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


@pytest.mark.slow
def test_generate_draws_held_out_encounters_with_a_compliant_route():
    """maps/generate.py --encounters K: the same sea for the same seed, K vessels, a compliant
    route from every start phase that has a route; a bad K is refused in one line."""
    first, again = (run("maps/generate.py", "--encounters", "3", "--seed", "7") for _ in range(2))
    assert first.returncode == 0 and first.stdout == again.stdout, first.stderr
    assert first.stdout.count("\nlane ") == 3
    ref = Sea(first.stdout, rules="colreg").reference()
    assert list(ref.s_phases) == list(ref.free_phases)
    bad = run("maps/generate.py", "--encounters", "5")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--encounters must be 1-3" in bad.stderr


@pytest.mark.slow
def test_train_with_the_rules_reports_and_records_them(tmp_path):
    """train.py --rules colreg on a suite case: the run prints the rules' line, the closest
    approach and what compliance costs, summary.json's sea holds the violations per start
    phase, and a checkpoint brings the rules back with --load."""
    case = "maps/seas/imazu/02_crossing_from_starboard.txt"
    out, ckpt = tmp_path / "run", tmp_path / "a.npz"
    # a constant rate: with the rules on the rate falls to 0 over the run, and a checkpoint whose
    # rate has reached 0 is refused more steps
    proc = run("train.py", "--map", case, "--rules", "colreg", "--steps", "300", "--lr-end", "none",
               "--out", str(out), "--save", str(ckpt), "--quiet")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "rules of the road: compliant from" in proc.stdout and "T*_COLREG" in proc.stdout
    assert "closest approach" in proc.stdout
    sea = json.loads((out / "summary.json").read_text())["sea"]
    assert sea["rules"] == "colreg" and len(sea["violations"]) == sea["phases"] == 24
    assert set(sea["violations"][0]) == set(RULE_NAMES) and len(sea["closest"]) == 24
    again = run("train.py", "--load", str(ckpt), "--map", case, "--steps", "1", "--out",
                str(tmp_path / "again"), "--quiet")  # fmt: skip
    assert again.returncode == 0 and "rules of the road" in again.stdout, again.stderr
    static = run("train.py", "--map", "2", "--rules", "colreg")
    assert static.returncode == 2 and "applies only to a dynamic sea" in static.stderr


@pytest.mark.slow
def test_the_chapters_sample_output_is_what_the_command_prints(tmp_path):
    """docs/colreg.md quotes two lines of its command's run (seed 0, the rules' line and the
    verdict): train.py prints both on this code."""
    doc = (ROOT / "docs" / "colreg.md").read_text()
    quoted = [line for line in doc.splitlines() if line.startswith(("rules of the road:", "solved ("))]
    assert len(quoted) == 2, "docs/colreg.md no longer quotes the run's two lines"
    proc = run("train.py", "--map", "maps/seas/imazu/02_crossing_from_starboard.txt", "--rules",
               "colreg", "--quiet", "--out", str(tmp_path / "run"))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    printed = proc.stdout.splitlines()
    for line in quoted:
        assert line in printed, f"docs/colreg.md quotes {line!r}; the run printed {printed[-8:]}"


def suite_judges(spec, policy):
    """experiments/colreg_suite.second_judges of `policy` ("up": UP from every state; "optimum":
    greedy on Q*_COLREG) on the sea `spec`, its three columns as sets of start phases."""
    sys.path.insert(0, str(ROOT / "experiments"))
    from colreg_suite import second_judges

    sea = Sea.from_file(str(spec), rules="colreg", safe=2)
    ref = sea.reference()
    actions = (np.zeros(len(ref.next), dtype=int) if policy == "up"
               else np.argmax(ref.value_iteration(0.95)[1], axis=1))  # fmt: skip
    return [set(map(int, column.split())) for column in second_judges(sea, str(spec), actions)]


def test_the_suite_judges_each_learned_route_again_by_the_seaman_and_the_lookout():
    """Holding straight up on Imazu 1 passes the head-on vessel starboard to starboard from
    every start phase that meets it (not 9-16, when it is elsewhere): both judges flag exactly
    those, and none of them is the optimum's own route."""
    met = set(range(0, 9)) | set(range(17, 24))
    assert suite_judges(SUITE[0], "up") == [met, met, set()]


@pytest.mark.slow
def test_the_suite_names_where_the_lookout_flags_the_optimum_itself():
    """On Imazu 4 the exact optimum passes the Seaman from every phase; the Lookout flags it
    from phase 22 alone (DIFFER), and the suite's table names that as the optimum's own route."""
    assert suite_judges(SUITE[3], "optimum") == [set(), DIFFER["04"], DIFFER["04"]]
