"""The exact reference of a dynamic sea (plan.py), checked against brute-force enumeration.

The brute force knows nothing of plan.py: it plays action sequences through Sea.step itself,
with the current's draw forced one way or the other, so it checks the planner's model of the env
as well as its search.
"""

import itertools

import numpy as np
import pytest

import plan
from sea import Sea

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


class Draw:
    """A stand-in for the sea's generator: random() returns `value` (0: drift, 1: no drift)."""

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


def brute_force_value(sea, cell, phase, gamma, depth):
    """max over action sequences of the expected discounted return, `depth` steps deep (expectimax
    over the drift's two outcomes, each played through Sea.step)."""
    if depth == 0:
        return 0.0
    best = -np.inf
    p = sea.currents.get(cell, (cell, 0.0))[1]
    for a in range(sea.n_actions):
        total = 0.0
        for draw, prob in ((0.0, p), (1.0, 1.0 - p)):
            if prob == 0:
                continue
            nxt, ph, reward, done, _ = play(sea, cell, phase, a, draw)
            future = 0.0 if done else brute_force_value(sea, nxt, ph, gamma, depth - 1)
            total += prob * (reward + gamma * future)
        best = max(best, total)
    return best


def test_value_iteration_matches_expectimax_on_a_stochastic_sea():
    """V*(S, phi0) from value iteration against a depth-7 expectimax through Sea.step, gamma 0.3:
    the truncation error is below 0.3^7 * 10 / 0.7 < 0.004."""
    text = "S...\n....\n...G\nlane 1,1 1,2 back\ncurrent 0,0 0,3 down 0.4\n"
    sea = Sea(text)
    V, Q = sea.reference().value_iteration(0.3)
    for phase in range(sea.period):
        expected = brute_force_value(sea, sea.start, phase, 0.3, depth=7)
        got = V[sea.reference().index(*sea.start, phase)]
        assert abs(got - expected) < 4e-3, f"phase {phase}: VI {got:.5f}, expectimax {expected:.5f}"
    assert np.allclose(V, Q.max(axis=1))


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


class Oracle:
    """An agent whose Q-values are a table over states (what plan.judge asks of an agent)."""

    def __init__(self, sea, q, gamma=0.95):
        self.q, self.obs = q, sea._state_obs.reshape(-1, sea.obs_dim)
        self.config = type("Config", (), {"gamma": gamma})

    def q_values(self, obs):
        assert np.array_equal(obs, self.obs), "judge asks for every state in state order"
        return self.q


@pytest.mark.parametrize("name", list(TINY))
def test_judge_gives_q_star_full_marks(name):
    """Greedy on Q* succeeds from every phase in T* steps and earns exactly V*(S, phi0): the
    time optimum and the reward optimum agree (the only reward on the way is -10)."""
    sea = Sea(TINY[name])
    _, Q = sea.reference().value_iteration(0.95)
    m = plan.judge(sea, Oracle(sea, Q))
    assert (m["success"], m["optimal_share"], m["time_spl"], m["solved"]) == (1.0, 1.0, 1.0, True)
    assert m["return"] == pytest.approx(m["v_star"], abs=1e-9)


def test_judge_counts_an_always_right_policy_as_timeouts():
    """Always RIGHT on the lane sea: along row 0 to the edge, then -10 bumps for ever: every
    phase is a timeout (a deterministic loop), none a success."""
    sea = Sea(TINY["lane"])
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 3] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    assert (m["success"], m["timeout"], m["time_spl"], m["solved"]) == (0.0, 1.0, 0.0, False)


def test_judge_counts_vessel_collisions():
    """Always DOWN from S = (0,0): the USV enters (1,0) on the step from phase phi0 to phi0 + 1;
    the vessel (cycle (1,0) (1,1) (1,2) (1,1)) is there at phase 0, so phi0 = 3 collides. The
    other three phases go on to (2,0) and bump the edge for ever: timeouts."""
    sea = Sea("S....\n.....\n....G\nlane 1,0 1,2 back\n")
    q = np.zeros((sea.reference().n_states, 4))
    q[:, 1] = 1.0
    m = plan.judge(sea, Oracle(sea, q))
    assert m["phases"] == 4
    assert (m["vessel_collision"], m["timeout"], m["success"]) == (0.25, 0.75, 0.0)
