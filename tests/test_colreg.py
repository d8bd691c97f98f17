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
import subprocess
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


ONE_OF_EACH = ("01_", "02_", "04_", "22_")  # head-on, give-way, stand-on, four vessels: fast tier


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=() if Path(p).name.startswith(ONE_OF_EACH) else pytest.mark.slow)
     for p in SUITE],
    ids=lambda p: Path(p).stem,
)  # fmt: skip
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


def test_the_horizon_is_long_enough_for_the_range():
    """At one speed a vessel within RANGE cells that ever comes within one cell of the USV (both
    held on course) does so within HORIZON steps: the range alone decides (colreg.HORIZON)."""
    R, steps = colreg.RANGE, [(-1, 0), (1, 0), (0, -1), (0, 1)]
    for dr, dc, h, w in itertools.product(range(-R, R + 1), range(-R, R + 1), steps, steps):
        gaps = [max(abs(dr + k * (w[0] - h[0])), abs(dc + k * (w[1] - h[1]))) for k in range(4 * R)]
        if min(gaps) <= 1:
            assert min(gaps[: colreg.HORIZON + 1]) <= 1, f"offset {(dr, dc)}, {h}, {w}: later"


@pytest.mark.slow
def test_leaving_rule_17_out_never_lengthens_the_route():
    """Rule 17 yields first where the rules conflict, so without it T*_COLREG can only be as
    short or shorter, from every start phase of every suite case: what standing on costs is
    never negative (docs/colreg.md's table)."""
    for path in SUITE:
        sea = Sea.from_file(path, rules="colreg")
        full = sea.reference().t_star_from_s
        sea.rules = colreg.Rules(sea, keep=("14", "15"))
        without = plan.Reference(sea).t_star_from_s
        assert (without <= full).all(), f"{Path(path).stem}: {without} against {full}"


def test_the_suite_files_are_what_the_script_writes(tmp_path):
    """maps/seas/imazu/ is exactly `python maps/encounters.py DIR`'s output: 21 of Imazu's 22
    cases (case 3, overtaking only, cannot be written at one speed)."""
    encounters.main([str(tmp_path)])
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == [Path(p).name for p in SUITE] and len(written) == 21
    assert not any(name.startswith("03_") for name in written)
    for name in written:
        assert (tmp_path / name).read_text() == (ROOT / "maps/seas/imazu" / name).read_text(), name


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)  # fmt: skip


@pytest.mark.slow
def test_generate_draws_held_out_encounters_with_a_compliant_route():
    """maps/generate.py --encounters K: the same sea for the same seed, K vessels, a compliant
    route from every start phase that has a route; a bad K is refused in one line."""
    first, again = (run("maps/generate.py", "--encounters", "3", "--seed", "7") for _ in range(2))
    assert first.returncode == 0 and first.stdout == again.stdout
    assert first.stdout.count("\nlane ") == 3
    ref = Sea(first.stdout, rules="colreg").reference()
    assert list(ref.s_phases) == list(ref.free_phases)
    bad = run("maps/generate.py", "--encounters", "5")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--encounters must be 1-4" in bad.stderr


@pytest.mark.slow
def test_train_with_the_rules_reports_and_records_them(tmp_path):
    """train.py --rules colreg on a suite case: the run prints the rules' line and what
    compliance costs, summary.json's sea holds the violations per start phase, and a checkpoint
    brings the rules back with --load."""
    case = "maps/seas/imazu/02_crossing_from_starboard.txt"
    out, ckpt = tmp_path / "run", tmp_path / "a.npz"
    proc = run("train.py", "--map", case, "--rules", "colreg", "--steps", "300", "--out", str(out),
               "--save", str(ckpt), "--quiet")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "rules of the road: compliant from" in proc.stdout and "T*_COLREG" in proc.stdout
    sea = json.loads((out / "summary.json").read_text())["sea"]
    assert sea["rules"] == "colreg" and len(sea["violations"]) == sea["phases"] == 12
    assert set(sea["violations"][0]) == set(RULE_NAMES) and len(sea["t_star_free"]) == 12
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
