"""The exact reference of a dynamic sea (beyond/plan.py) and the judge, checked against the rules.

tests/rules.py writes the sea's rules out again from their words, with none of sea.py's or
plan.py's helpers: Sea.step and Sea.outcomes are compared with its outcomes state by state,
and plan.Reference's T*, viability and V* (at the agents' discount, 0.95) with its searches, on
tiny seas where the USV must wait and T* differs from phase to phase, under every edge,
collision and STAY setting. A brute force through Sea.step checks the time-expanded search
once more on the seas of the first version of this file.
"""

import itertools
import json

import numpy as np
import pytest

from beyond import plan
from agent import Config
from rules import World
from tables import TableAgent
from beyond.sea import Sea

TINY = {
    "lane": "S....\n.....\n....G\nlane 1,1 1,3 back\n",
    "ring": "S...\n.#..\n....\n...G\nlane 0,2 0,3 1,3 1,2 loop\n",
    "ferry+current": "S....\n.....\n.#...\n....G\nlane 1,0 1,2 back\ncurrent 2,2 2,4 down\n",
}
SETTINGS = [
    {},
    {"stay": "yes"},
    {"collision": "end"},
    {"edge": "stay"},
]
# every combination of the three rules that decide how the USV can wait
ALL_SETTINGS = [
    {"edge": e, "collision": c, "stay": s}
    for e, c, s in itertools.product(("collide", "stay"), ("stay", "end"), ("no", "yes"))
]
# Tiny seas where waiting matters and T* differs from phase to phase
WAITING = {
    # a corridor crossed by a ferry: without STAY or edge="stay" some phases cannot wait at all
    "corridor": "#.##\nS..G\n#.##\nlane 0,1 2,1 back\n",
    # a ferry along the middle row: the USV waits by going there and back, or bumps
    "crossing": "S...\n....\n...G\nlane 1,0 1,3 back\n",
    # a one-way stream down column 1, a vessel entering every second step
    "stream": "S.#\n...\n#.G\nlane 0,1 2,1 oneway every 2\n",
    # two opposing streams the USV must cross (a separation scheme)
    "scheme": "S...\n....\n....\n...G\n"
              "lane 1,0 1,3 oneway every 3\nlane 2,3 2,0 oneway every 3 at 1\n",
    # a current that sets the USV onto the ferry's track: a swap on the drift's leg
    "drift legs": "S..\n...\n..G\nlane 0,1 2,1 back\ncurrent 0,1 0,1 down\n",
    # a current of p = 0.5 beside a ferry: chance decides
    "ferry+drift": "S....\n.....\n.#...\n....G\nlane 1,0 1,2 back\ncurrent 2,2 2,4 down 0.5\n",
}


def both(name, settings):
    """The sea and the rules' world of one tiny sea under one setting, or None if Sea refuses it
    (then the rules must agree that no start phase works)."""
    world = World(WAITING[name], **settings)
    try:
        return Sea(WAITING[name], **settings), world
    except ValueError as e:
        assert "in no start phase" in str(e), str(e)
        assert not any(world.viable(world.S, t) for t in range(world.P)), (
            f"{name} {settings}: Sea refuses it as doomed, but the rules find a start phase"
        )
        return None, world


def sea_outcomes(sea, cell, phase, action):
    """Sea.outcomes as the rules' {(cell, reward, ended, vessel): probability}."""
    out = {}
    for prob, u1, reward, done, hit in sea.outcomes(cell, phase, action):
        key = (u1, float(reward), bool(done), bool(hit))
        out[key] = out.get(key, 0.0) + prob
    return {k: p for k, p in out.items() if p > 0}


@pytest.mark.parametrize("settings", ALL_SETTINGS, ids=lambda s: "-".join(s.values()))
@pytest.mark.parametrize("name", list(WAITING))
def test_the_planner_and_the_step_follow_the_rules(name, settings):
    """Every outcome of every state and action, T*(S) and viability of every state, and V* at
    the agents' discount, against the rules in words (tests/rules.py)."""
    sea, world = both(name, settings)
    if sea is None:
        return
    ref = sea.reference()
    assert sea.period == world.P
    assert [set(o) for o in sea.occupied] == [set(v) for v in world.vessels], f"{name}: vessels"
    for (cell, phase), a in itertools.product(world.states(), world.actions):
        expected = world.outcomes(cell, phase, a)
        got = sea_outcomes(sea, cell, phase, a)
        assert got.keys() == expected.keys() and all(
            abs(got[k] - expected[k]) < 1e-12 for k in got
        ), f"{name} {settings}: {cell} phase {phase} action {a}: Sea {got}, the rules {expected}"
        for draw in (0.0, np.nextafter(1.0, 0.0)):  # Sea.step, the draw at each end of [0, 1)
            u1, _, reward, done, hit = play(sea, cell, phase, a, draw)
            key = (u1, float(reward), bool(done), bool(hit))
            assert key in expected, f"{name} {settings}: step from {cell} phase {phase} action " \
                                    f"{a} gave {key}, the rules allow only {expected}"  # fmt: skip
    for phase in range(sea.period):
        t = world.t_star(world.S, phase)
        got = ref.t_star_from_s[phase]
        assert (None if np.isinf(got) else int(got)) == t, (
            f"{name} {settings}, start phase {phase}: T* {got}, the rules {t}"
        )
    for (cell, phase) in world.states():
        assert ref.viable[ref.index(*cell, phase)] == world.viable(cell, phase), (
            f"{name} {settings}: {cell} phase {phase}: viable {not world.viable(cell, phase)}, "
            f"the rules {world.viable(cell, phase)}"
        )
    gamma = Config().gamma
    V, _ = ref.value_iteration(gamma)
    for s, v in world.values(gamma).items():
        got = V[ref.index(*s[0], s[1])]
        assert abs(got - v) < 1e-6, f"{name} {settings}: V*{s} {got}, the rules {v}"


def test_the_tiny_seas_need_waiting_and_differ_by_phase():
    """The seas above can tell a planner that sails through vessels or waits by bumping from
    the right one: on each deterministic one T*(S) differs between phases under some setting,
    and exceeds the static route's length (the USV must wait or go round)."""
    for name, text in WAITING.items():
        if "0.5" in text:
            continue
        spreads = []
        for settings in ALL_SETTINGS:
            world = World(text, **settings)
            times = [world.t_star(world.S, t) for t in range(world.P)]
            spreads.append(len(set(times)) > 1)
        static = Sea(text.split("lane")[0].split("current")[0]).shortest_path_length()
        longest = max(t for s in ALL_SETTINGS for w in [World(text, **s)]
                      for t in [w.t_star(w.S, k) for k in range(w.P)] if t is not None)  # fmt: skip
        assert any(spreads) and longest > static, (
            f"{name}: T* differs by phase {spreads}, longest {longest}, static route {static}"
        )


def test_a_start_phase_that_needs_a_bump_is_not_viable():
    """The corridor under the defaults (no STAY, the edge a shore): in phases 0 and 2 the only
    way to let the ferry pass is a bump (-10), so those phases are not viable, and the phases
    that are have a finite T*: viability and T* are one rule."""
    sea = Sea(WAITING["corridor"])
    ref = sea.reference()
    assert list(ref.s_phases) == [1, 3]
    assert np.isfinite(ref.t_star_from_s[ref.s_phases]).all()
    _, Q = ref.value_iteration(0.95)
    m = sea.judge(Oracle(sea, Q))
    assert m["optimal"] and m["sea"]["time_spl"] == 1.0, m
    assert m["sea"]["start_phases"] == [1, 3] and m["sea"]["t_star"] == [3, 3]
    json.dumps(m["sea"], allow_nan=False)  # no NaN, no Infinity: valid JSON


def test_a_bump_then_a_drift_onto_g_is_no_arrival():
    """"S.G" with a current to the east along row 0: always UP bumps the edge (-10), and the
    current sets the USV on, in two steps, onto G. The step's reward is -10: no success."""
    sea = Sea("S.G\n...\ncurrent 0,0 0,1 right\n")
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 0] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    got = (m["success"], m["land_collision"], m["time_spl"], m["reached"])
    assert got == (0.0, 1.0, 0.0, False), m


def test_land_and_edge_collisions_have_their_own_rate():
    """collision="end", always LEFT from S at the west edge: every rollout ends on the shore."""
    sea = Sea("S...\n....\n...G\nlane 1,1 1,2 back\n", collision="end")
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 2] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    got = (m["success"], m["vessel_collision"], m["land_collision"], m["timeout"])
    assert got == (0.0, 0.0, 1.0, 0.0), m


CHANCE = "S..G\n....\nlane 1,0 1,3 back\ncurrent 0,1 0,2 down 0.3\n"  # the optimum succeeds 91%
DOOMED = "S.G\n...\nlane 1,0 1,2 oneway every 1\ncurrent 0,1 0,1 down 0.6\n"  # V* < 0


@pytest.mark.parametrize("text", [CHANCE, DOOMED], ids=["chance decides", "negative V*"])
def test_on_a_sea_where_chance_decides_the_optimal_policy_passes_and_a_poor_one_does_not(text):
    """The stochastic bar is relative to the optimal policy on the same draws: Q*'s greedy policy
    is solved although its success is below 98% (CHANCE) or its V* is negative (DOOMED), and
    every policy that always takes one action fails, except one that is the optimal policy."""
    sea = Sea(text)
    ref = sea.reference()
    V, Q = ref.value_iteration(0.95)
    best = plan.judge(sea, Oracle(sea, Q))
    assert best["solved"] and best["success"] == best["optimal_success"], best
    assert best["success"] < 0.98 or best["v_star"] < 0, best
    optimal = np.argmax(Q, axis=1)
    for a in range(4):
        q = np.zeros_like(Q)
        q[:, a] = 1.0
        m = plan.judge(sea, Oracle(sea, q))
        same = np.array_equal(np.full_like(optimal, a)[ref.open], optimal[ref.open])
        assert m["solved"] == same, f"always action {a}: {m}"
    json.dumps(best, allow_nan=False, default=list)


class Draw:
    """A stand-in for the sea's generator: random() returns `value` (0: drift, just below 1: no
    drift unless p = 1)."""

    def __init__(self, value):
        self.value = value

    def random(self):
        return self.value


def play(sea, cell, phase, action, draw=0.0):
    """Sea.step from (cell, phase) with the drift draw forced: (cell, phase, reward, done, hit)."""
    sea.position, sea.phase, sea.steps, sea._done, sea.rng = cell, phase, 0, False, Draw(draw)
    _, reward, terminated, _, info = sea.step(action)
    return info["position"], info["phase"], reward, terminated, info["vessel_collision"]


def brute_force_time(sea, phase, depth):
    """Fewest steps from (S, phase) to G over every action sequence up to `depth` that meets
    no collision on the way (no reward of -10), or None."""
    for d in range(1, depth + 1):
        for actions in itertools.product(range(sea.n_actions), repeat=d):
            cell, ph = sea.start, phase
            for k, a in enumerate(actions):
                cell, ph, reward, done, _ = play(sea, cell, ph, a)
                if done or reward < 0:
                    break
            if done and reward > 0 and cell == sea.goal and k == d - 1:
                return d
    return None


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: str(s) or "defaults")
@pytest.mark.parametrize("name", ["lane", "ring", "ferry+current"])
def test_time_expanded_bfs_matches_brute_force(name, settings):
    """T*(S, phi0) for every start phase equals the shortest collision-free action sequence to G."""
    sea = Sea(TINY[name], **settings)
    ref = sea.reference()
    for phase in range(sea.period):
        expected = brute_force_time(sea, phase, depth=8)
        got = ref.t_star_from_s[phase]
        got = None if np.isinf(got) else int(got)
        assert (
            got == expected
        ), f"{name} {settings}, phase {phase}: BFS {got}, brute force {expected}"


def test_step_draws_only_from_the_listed_outcomes():
    """For every state and action of a sea with a p = 0.5 current, Sea.step's outcome under
    either draw is one of Sea.outcomes' (the planner's model is the env)."""
    sea = Sea("S....\n.#...\n....G\nlane 0,2 2,2 back\ncurrent 1,0 1,4 left 0.5\n", stay="yes")
    for r, c, phase, a in itertools.product(range(3), range(5), range(sea.period), range(5)):
        if sea.grid[r, c] or (r, c) == sea.goal or (r, c) in sea.occupied[phase]:
            continue
        listed = {
            (cell, rew, done, hit) for _, cell, rew, done, hit in sea.outcomes((r, c), phase, a)
        }
        for draw in (0.0, 1.0):
            cell, ph, rew, done, hit = play(sea, (r, c), phase, a, draw)
            assert ph == (phase + 1) % sea.period
            assert (cell, rew, done, hit) in listed, f"{(r, c)} phase {phase} action {a}"


def test_a_sea_without_traffic_has_the_static_bfs_optimum():
    """No lanes, no currents: one phase, and T* is the BFS route length of env.py."""
    sea = Sea("S..#\n.#..\n...G\n# nothing moves here\n")
    assert sea.period == 1
    assert sea.reference().t_star_from_s[0] == sea.shortest_path_length() == 5


Oracle = TableAgent  # Q-values a table over states: what plan.judge asks of an agent


@pytest.mark.parametrize("name", list(TINY))
def test_judge_gives_q_star_full_marks(name):
    """Greedy on Q* succeeds from every phase in T* steps and earns exactly V*(S, phi0): the
    time optimum and the reward optimum agree (the only reward on the way is -10)."""
    sea = Sea(TINY[name])
    _, Q = sea.reference().value_iteration(0.95)
    m = plan.judge(sea, Oracle(sea, Q))
    assert (m["success"], m["optimal_share"], m["time_spl"], m["solved"]) == (1.0, 1.0, 1.0, True)
    assert m["return"] == pytest.approx(m["v_star"], abs=1e-9)


def test_judge_counts_an_always_right_policy_as_land_collisions():
    """Always RIGHT on the lane sea: along row 0 to the edge, then -10 bumps for ever (a
    deterministic loop): every phase ends on the shore, none is a success or a timeout."""
    sea = Sea(TINY["lane"])
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 3] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    assert (m["success"], m["land_collision"], m["timeout"], m["time_spl"], m["solved"]) == (
        0.0, 1.0, 0.0, 0.0, False)  # fmt: skip


def test_judge_counts_a_loop_without_a_bump_as_a_timeout():
    """DOWN in row 0 and UP below it on the lane sea: from S down to (1,0), left of the
    ferry's track, and up again for ever, never bumping: every phase is a timeout."""
    sea = Sea(TINY["lane"])
    q = np.zeros((sea.reference().n_states, 4))
    for s in range(sea.reference().n_states):
        row = s // sea.period // sea.width
        q[s, 1 if row == 0 else 0] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    got = (m["success"], m["vessel_collision"], m["land_collision"], m["timeout"])
    assert got == (0.0, 0.0, 0.0, 1.0), m


def test_judge_counts_vessel_collisions():
    """Always DOWN from S = (0,0): the USV enters (1,0) on the step from phase phi0 to phi0 + 1;
    the vessel (cycle (1,0) (1,1) (1,2) (1,1)) is there at phase 0, so phi0 = 3 collides. The
    other three phases go on to (2,0) and bump the edge for ever: land collisions."""
    sea = Sea("S....\n.....\n....G\nlane 1,0 1,2 back\n")
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 1] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    assert m["phases"] == 4
    assert (m["vessel_collision"], m["land_collision"], m["success"]) == (0.25, 0.75, 0.0)
