"""The exact optimum of a dynamic sea (sea.py), and a greedy policy judged against it.

On a static map the optimum is a BFS route; on a sea it depends on when the USV sets out. The
states are (cell, phase), P phases per cell, and from them:
- time-expanded breadth-first search: T*(s), the fewest steps from state s to G without a
  collision (with a vessel, an obstacle or a shore), built one layer at a time: layer k holds
  the states with an action whose outcome is G, or a state of layer k - 1, one phase later;
- value iteration (any sea): V*(s) = max_a Q*(s, a), Q*(s, a) = sum_o p_o (r_o + gamma (1 -
  done_o) V*(s'_o)), under the env's own rewards, actions and discount (Sutton & Barto 4.4).
Both plan with Sea.outcomes, the outcomes Sea.step can have (tested), so waiting is what the env's
rules allow: STAY (stay="yes"), a move there and back, or a move off the map with edge="stay"
(no collision, reward 0). A bump is a collision (-10), never a wait: no route of T* has one.
One rule decides both what can be reached and how fast: a state is viable if G can be reached
from it without a collision (with a probability above 0), and T* counts the steps of such a
route that is certain; on a deterministic sea, viable is T* < inf. The episode limit
(max_steps) is left out: it truncates, it is not part of the MDP.

With the rules of the road on (colreg.py) the states are (cell, phase, the USV's course, the encounters
in force), those reachable from the starts (S in every phase, or every open state with
start="random"), and a move that breaks a rule is rewarded -10, so the same search gives
T*_COLREG, the fastest compliant route (T* without the rules is kept beside it), and the same
value iteration the shaped V*.

judge(sea, agent) follows the greedy policy from S at every viable start phase and reports how
each rollout ends (success: G without a collision on the way; a vessel collision; a land or edge
collision; a timeout), the share of phases with T = T*, time-SPL and the return against V*; on
a sea where chance decides it judges the policy against the optimal policy on the same draws.

    ref = Reference(sea); ref.t_star_from_s     # T*(S, phi0) for every phase phi0
    metrics = judge(sea, agent)                 # {"success": 1.0, "time_spl": 0.97, ...}
"""

import numpy as np

ROLLOUTS = 50  # greedy rollouts per start phase on a sea with stochastic currents
CLEAR = 99  # the gap to the nearest vessel recorded where there is none
SOLVED_SPL = 0.95  # a deterministic sea is solved at success 1, time-SPL >= this, and ...
SOLVED_OPTIMAL_SHARE = 0.8  # ... T = T* on at least this share of the start phases
# A sea where chance decides: on the same draws as the optimal policy (greedy on Q*), success
# at most this far below its success, and a mean return at most this far below its mean
# return: 0.2 is 1% of the range of one episode's reward, from a collision's -10 to G's +10.
SOLVED_SUCCESS_GAP = 0.02
SOLVED_RETURN_GAP = 0.2


class Reference:
    """The sea as arrays over states s = (r * W + c) * P + phase, and its exact optimum.

    next: (S, A, 2) next state of each of the (at most two) outcomes; prob, reward, done,
    arrive (G reached with +10), vessel (a vessel hit), land (an obstacle or the edge hit): the
    same shape. T: (S,) T*(s) (inf: G cannot be reached without a collision, or only by
    chance). viable: (S,) G is reachable without a collision with a probability above 0.
    """

    def __init__(self, sea):
        H, W, P, A = sea.height, sea.width, sea.period, sea.n_actions
        self.sea, self.n_states = sea, H * W * P
        self.breaks = None  # with the rules on: (S, A, 2) the rules each outcome breaks
        S = self.n_states
        self.next = np.zeros((S, A, 2), dtype=np.int64)
        self.prob = np.zeros((S, A, 2))
        self.reward = np.zeros((S, A, 2))
        self.done = np.ones((S, A, 2), dtype=bool)  # land and G: nothing follows
        self.arrive = np.zeros((S, A, 2), dtype=bool)
        self.vessel = np.zeros((S, A, 2), dtype=bool)  # the outcome is a collision with a vessel
        self.land = np.zeros((S, A, 2), dtype=bool)  # ... with an obstacle or the edge
        self.open = np.zeros(S, dtype=bool)  # a state the USV can be in: open water, no vessel
        self.gap = np.full((S, A, 2), CLEAR, dtype=np.int64)  # the nearest vessel after it
        for r in range(H):
            for c in range(W):
                if sea.grid[r, c] or (r, c) == sea.goal:
                    continue
                for phase in range(P):
                    s = self.index(r, c, phase)
                    self.open[s] = (r, c) not in sea.occupied[phase]
                    for a in range(A):
                        outcomes = sea.outcomes((r, c), phase, a)
                        for k, (p, cell, rew, done, hit) in enumerate(outcomes):
                            self.next[s, a, k] = self.index(*cell, (phase + 1) % P)
                            self.prob[s, a, k], self.reward[s, a, k] = p, rew
                            self.done[s, a, k], self.vessel[s, a, k] = done, hit
                            self.arrive[s, a, k] = done and rew > 0  # G's +10, the one reward > 0
                            self.land[s, a, k] = rew < 0 and not hit
                            self.gap[s, a, k] = min((max(abs(cell[0] - v[0]), abs(cell[1] - v[1]))
                                                     for v in sea.occupied[(phase + 1) % P]),
                                                    default=CLEAR)  # fmt: skip
        self._values, self._optimal = {}, {}  # gamma -> (V*, Q*); judge's optimal rollouts
        if sea.rules is not None:
            s_free = self.index(*sea.start, np.arange(P))
            self.t_free_from_s = self.time_expanded_bfs(certain=True)[s_free]  # T*, rules or not
            self.free_phases = np.flatnonzero(np.isfinite(self.time_expanded_bfs(False)[s_free]))
            self._with_rules(sea)
        self.T = self.time_expanded_bfs(certain=True)
        self.viable = np.isfinite(self.time_expanded_bfs(certain=False)) & self.open
        s_states = self.index(*sea.start, np.arange(P))
        self.s_phases = np.flatnonzero(self.viable[s_states])  # start phases from which S works
        if len(self.s_phases) == 0:
            raise ValueError(
                f"{sea.source}: in no start phase can the USV get from S to G without a "
                "collision, whatever it does"
            )
        self.t_star_from_s = self.T[s_states]  # (P,) T*(S, phi0); inf at phases not viable
        viable = np.flatnonzero(self.viable)
        self.starts = np.stack(self.state_of(viable), axis=1)  # (n, 3): row, col, phase
        if self.breaks is not None:  # (n, 4): and the state's number
            self.starts = np.column_stack([self.starts[:, :3], viable])

    def _with_rules(self, sea):
        """The states with what the rules remember: (base, course, obligations), base the
        (cell, phase) number of the arrays above, those reachable from the starts, numbered in
        the order they are found (states, and ids the other way). Every array is re-indexed by
        these states, the next state is what colreg.Rules.advance makes of the move (an outcome
        that ends the episode points back at its own state: nothing follows it), and an outcome
        that breaks a rule is rewarded REWARD_VIOLATION (a collision's -10 stays -10). The
        searches below then find the fastest compliant route: they use no outcome below 0."""
        A, P, W, rules = sea.n_actions, sea.period, sea.width, sea.rules
        self.states, self.ids = [], {}

        def number(base, course, obligations):
            key = (int(base), int(course), obligations)
            if key not in self.ids:
                self.ids[key] = len(self.states)
                self.states.append(key)
            return self.ids[key]

        def fresh(base, course):
            cell, phase = (base // P // W, base // P % W), base % P
            return number(base, course, tuple(sorted(rules.fresh(cell, phase, course))))

        h0 = sea.start_heading
        self.start_ids = np.array([fresh(self.index(*sea.start, t), h0) for t in range(P)])
        if sea.random_start:
            for base in np.flatnonzero(self.open):
                for course in range(rules.courses):  # under way on any course
                    fresh(base, course)
        nxt, breaks, i = [], [], 0
        # Python lists for the walk below: a list's item is read many times faster than an array's
        prob, to_of, hit_of, done_of = (getattr(self, name).tolist()
                                        for name in ("prob", "next", "vessel", "done"))  # fmt: skip
        outcomes = [(a, k) for a in range(A) for k in range(2)]
        while i < len(self.states):
            base, course, obligations = self.states[i]
            cell, phase = (base // P // W, base // P % W), base % P
            row_next, row_breaks = [[i, i] for _ in range(A)], [[0, 0] for _ in range(A)]
            for a, k in outcomes:
                if prob[base][a][k] == 0:
                    continue
                to = to_of[base][a][k]
                c2, obl2, bits = rules.advance(cell, phase, course, obligations, a,
                                               (to // P // W, to // P % W),
                                               hit_of[base][a][k])  # fmt: skip
                row_breaks[a][k] = bits
                if not done_of[base][a][k]:
                    row_next[a][k] = number(to, c2, obl2)
            nxt.append(row_next)
            breaks.append(row_breaks)
            i += 1
        bases = np.array([b for b, _, _ in self.states])
        for name in ("prob", "reward", "done", "arrive", "vessel", "land", "gap"):
            setattr(self, name, getattr(self, name)[bases])  # (S, A, 2)
        self.open, self.bases = self.open[bases], bases
        self.courses = np.array([c for _, c, _ in self.states])  # (S,): read by state_of
        self.next, self.breaks = np.array(nxt), np.array(breaks)  # (S, A, 2) each
        self.reward = np.where(self.breaks > 0, np.minimum(self.reward, rules.reward), self.reward)
        self.rule_names, self.n_states = rules.names, len(self.states)

    def left_out(self):
        """{start phase: why it is left out of the judgement}: the phases from which no route
        sets out from S without a collision, and with the rules on those from which a route
        does but no compliant one (a vessel within the safe distance of S, or every route
        breaking a rule)."""
        sea, out = self.sea, {}
        free = self.free_phases.tolist() if self.breaks is not None else self.s_phases.tolist()
        for phase in sorted(set(range(sea.period)) - set(free)):
            out[phase] = "no route from S without a collision"
        for phase in sorted(set(free) - set(self.s_phases.tolist())):
            gaps = [max(abs(sea.start[0] - v[0]), abs(sea.start[1] - v[1]))
                    for t in (phase, phase + 1) for v in sea.occupied[t % sea.period]]  # fmt: skip
            near = gaps and min(gaps) < sea.rules.safe
            out[phase] = ("a vessel within the safe distance of S" if near
                          else "every route from S breaks a rule of the road")  # fmt: skip
        return dict(sorted(out.items()))

    def index(self, r, c, phase, course=None):
        """The state's number. With the rules on: the state of a start at (r, c) in `phase`
        (at S with the sea's start heading, elsewhere with the course state `course`) and the
        encounters that begin there; arrays of phases give arrays."""
        s = (r * self.sea.width + c) * self.sea.period + phase
        if self.breaks is None:
            return s
        if (r, c) == self.sea.start and course is None:
            return self.start_ids[phase]
        rules, P, W = self.sea.rules, self.sea.period, self.sea.width
        begin = tuple(sorted(rules.fresh((r, c), int(phase), int(course))))
        return self.ids[(int(s), int(course), begin)]

    def state_of(self, s):
        """(row, col, phase) of state numbers s, and the course state with the rules on."""
        s = np.asarray(s)
        P, W = self.sea.period, self.sea.width
        if self.breaks is None:
            return [s // P // W, s // P % W, s % P]
        base = self.bases[s]
        return [base // P // W, base // P % W, base % P, self.courses[s]]

    def time_expanded_bfs(self, certain=True):
        """T(s), steps to G, one BFS layer per sweep; inf where G is never reached.

        Only outcomes without a collision count (reward >= 0): a bump is no wait. certain=True:
        T*, through outcomes of probability 1 only (a deterministic sea's every outcome).
        certain=False: through any outcome of probability above 0 (viability: G can be reached
        without a collision at all, if chance allows).
        """
        T = np.full(self.n_states, np.inf)
        usable = (self.prob >= 1.0 if certain else self.prob > 0.0) & (self.reward >= 0)
        for k in range(1, self.n_states + 1):
            # an outcome that arrives now takes 1 step; one into layer k - 1 takes k
            reach = self.arrive | (~self.done & (T[self.next] == k - 1))
            layer = (usable & reach).any(axis=(1, 2)) & np.isinf(T)
            if not layer.any():
                return T
            T[layer] = k
        return T

    def value_iteration(self, gamma, tol=1e-10):
        """(V*, Q*): V* (S,), Q* (S, A) for discount gamma, swept until a change below tol."""
        if gamma not in self._values:
            V = np.zeros(self.n_states)
            for _ in range(100_000):
                Q = (self.prob * (self.reward + gamma * ~self.done * V[self.next])).sum(axis=2)
                V, change = Q.max(axis=1), np.max(np.abs(Q.max(axis=1) - V))
                if change < tol:
                    break
            self._values[gamma] = V, Q
        return self._values[gamma]


class Greedy:
    """argmax_a Q(s, a) of `agent`, indexed like an (S,) array of actions but worked out for a
    state only when a rollout first reaches it: one batched forward pass per step over the
    rollouts' new states, instead of one over every state (86,000 with the rules on) for the
    few hundred a judgement visits."""

    def __init__(self, sea, agent):
        self.obs = sea._state_obs.reshape(-1, sea.obs_dim)  # (S, obs_dim), in state order
        self.agent, self.known = agent, np.full(len(self.obs), -1, dtype=np.int64)

    def __getitem__(self, s):
        new = np.unique(np.asarray(s)[self.known[s] < 0])
        if new.size:
            self.known[new] = np.argmax(self.agent.q_values(self.obs[new]), axis=1)
        return self.known[s]


def rollouts(ref, actions, starts, rng, max_steps):
    """Follow `actions` (S,) from each state of `starts` (n,) until done or max_steps.

    Returns (outcome, steps, rewards, broken, closest): outcome (n,) how each rollout ended, one of
    OUTCOMES (a vessel hit counts before a bump earlier on; a bump before reaching G makes it no
    success); steps (n,); rewards (T, n), the reward of every rollout at every step (0 once
    it has ended), which judge discounts; broken (n, rules), how many moves of each rollout broke
    each of the sea's rules (no columns with the rules off); closest (n,), the closest approach
    to a vessel (Chebyshev cells; CLEAR if none came near). A deterministic rollout that
    returns to a state it has visited loops for ever and is stopped there (a timeout, or a land
    collision if it bumped on the way).
    """
    n = len(starts)
    s, alive = starts.copy(), np.ones(n, dtype=bool)
    arrived, vessel, land = (np.zeros(n, dtype=bool) for _ in range(3))
    steps, rewards = np.zeros(n, dtype=np.int64), []
    closest = np.full(n, CLEAR, dtype=np.int64)
    names = ref.rule_names if ref.breaks is not None else ()
    broken, bit = np.zeros((n, len(names)), dtype=np.int64), np.arange(len(names))
    seen = np.zeros((n, ref.n_states), dtype=bool) if not ref.sea.stochastic else None
    rows = np.arange(n)
    for _ in range(max_steps):
        if seen is not None:
            alive &= ~seen[rows, s]
            seen[rows, s] = True
        if not alive.any():
            break
        a = actions[s]
        k = (rng.random(n) >= ref.prob[s, a, 0]).astype(np.int64)  # which outcome: drift or not
        r, done = ref.reward[s, a, k], ref.done[s, a, k]
        rewards.append(np.where(alive, r, 0.0))
        steps += alive
        arrived |= alive & ref.arrive[s, a, k]
        vessel |= alive & ref.vessel[s, a, k]
        land |= alive & ref.land[s, a, k]
        closest = np.where(alive, np.minimum(closest, ref.gap[s, a, k]), closest)
        if ref.breaks is not None:
            broken += alive[:, None] & (ref.breaks[s, a, k][:, None] >> bit & 1).astype(bool)
        s = np.where(alive, ref.next[s, a, k], s)
        alive &= ~done
    outcome = np.select([vessel, land, arrived], [1, 2, 0], default=3)
    return outcome, steps, np.array(rewards).reshape(-1, n), broken, closest


OUTCOMES = ("success", "vessel_collision", "land_collision", "timeout")  # rollouts' codes 0-3


def judge(sea, agent, gamma=None):
    """The greedy policy from S at every viable start phase, against the exact optimum.

    Returns {"phases": how many start phases; "success", "vessel_collision", "land_collision",
    "timeout": shares of the rollouts that end so (they add up to 1; success is G without a
    collision on the way); "optimal_share": share of phases with T = T*, "time_spl": mean over
    phases of success * T* / max(T, T*) (None on a stochastic sea); "return", "v_star": mean
    discounted return and mean V*(S, phi0); on a stochastic sea also "optimal_success" and
    "optimal_return", the optimal policy's on the same draws; "solved": the bars of SOLVED_*;
    with the rules on also "violations" (per start phase, {rule: moves that broke it}),
    "compliant" (the share of rollouts that broke none) and "closest" (per start phase, the
    closest approach to a vessel in cells, None if none came near), and "solved" asks for no
    violation (the safe distance, Rule 8, among them);
    "route": the greedy route from S in the first start phase}. No value is NaN or infinite.
    """
    ref = sea.reference()
    gamma = agent.config.gamma if gamma is None else gamma
    phases = ref.s_phases
    n = ROLLOUTS if sea.stochastic else 1
    starts = np.repeat(ref.index(*sea.start, phases), n)  # (phases * n,)
    V, Q = ref.value_iteration(gamma)

    def play(actions):
        rng = np.random.default_rng(0)  # the same draws at every evaluation, for every policy
        outcome, steps, rewards, broken, closest = rollouts(ref, actions, starts, rng,
                                                            sea.max_steps)  # fmt: skip
        ret = ((gamma ** np.arange(len(rewards)))[:, None] * rewards).sum(axis=0)
        return outcome, steps, float(ret.mean()), broken, closest

    actions = Greedy(sea, agent)
    outcome, steps, mean_return, broken, closest = play(actions)
    metrics = {"phases": len(phases)}
    metrics.update({name: float((outcome == code).mean()) for code, name in enumerate(OUTCOMES)})
    metrics.update({"return": mean_return, "v_star": float(V[ref.index(*sea.start, phases)].mean()),
                    "optimal_share": None, "time_spl": None})  # fmt: skip
    if sea.stochastic:
        key = (gamma, sea.max_steps)
        if key not in ref._optimal:  # greedy on Q*: what the best policy achieves on these draws
            best, _, best_return, _, _ = play(np.argmax(Q, axis=1))
            ref._optimal[key] = float((best == 0).mean()), best_return
        metrics["optimal_success"], metrics["optimal_return"] = ref._optimal[key]
        metrics["solved"] = bool(
            metrics["success"] >= metrics["optimal_success"] - SOLVED_SUCCESS_GAP
            and metrics["return"] >= metrics["optimal_return"] - SOLVED_RETURN_GAP
        )
    else:
        t_star = ref.t_star_from_s[phases]  # finite: a viable phase has a route of T*
        success = outcome == 0
        metrics["optimal_share"] = float((success & (steps == t_star)).mean())
        metrics["time_spl"] = float((success * t_star / np.maximum(steps, t_star)).mean())
        metrics["solved"] = bool(
            metrics["success"] == 1.0
            and metrics["time_spl"] >= SOLVED_SPL
            and metrics["optimal_share"] >= SOLVED_OPTIMAL_SHARE
        )
    if ref.breaks is not None:  # the rules of the road: a route is compliant when it breaks none
        per_phase = broken.reshape(len(phases), n, -1).sum(axis=1)  # (phases, rules)
        metrics["violations"] = [dict(zip(ref.rule_names, map(int, row))) for row in per_phase]
        metrics["compliant"] = float((broken.sum(axis=1) == 0).mean())
        near = closest.reshape(len(phases), n).min(axis=1)  # (phases,)
        metrics["closest"] = [int(g) if g < CLEAR else None for g in near]
        metrics["solved"] = metrics["solved"] and metrics["compliant"] == 1.0
    metrics["route"], metrics["reached"] = route_of_actions(sea, actions, phases[0])
    return metrics


def solved_bar(stochastic, rules=False):
    """judge's bar for "solved", in words (what a run prints beside its verdict)."""
    compliant = ", and no rule of the road broken on any rollout" if rules else ""
    if stochastic:
        return (f"success at most {SOLVED_SUCCESS_GAP:.0%} below the optimal policy's and a mean "
                f"return at most {SOLVED_RETURN_GAP:g} below its, on the same {ROLLOUTS} rollouts "
                f"per start phase{compliant}")  # fmt: skip
    star = "T*_COLREG" if rules else "T*"
    return (f"success from every start phase, time-SPL >= {SOLVED_SPL} and T = {star} from at "
            f"least {SOLVED_OPTIMAL_SHARE:.0%} of them{compliant}")  # fmt: skip


def route_of_actions(sea, actions, phase):
    """(cells from S, reached G) following `actions` from (S, phase) with no drift drawn."""
    ref, cell, route = sea.reference(), sea.start, [sea.start]
    s, seen = ref.index(*sea.start, phase), set()
    while s not in seen and len(route) <= sea.max_steps:
        seen.add(s)
        a = actions[s]
        k = int(ref.prob[s, a, 0] < 0.5)  # the likelier outcome
        nxt, done, arrive = ref.next[s, a, k], ref.done[s, a, k], ref.arrive[s, a, k]
        r, c = ref.state_of(nxt)[:2]
        cell = (int(r), int(c))
        route.append(cell)
        if done:
            return route, bool(arrive)
        s = nxt
    return route, False
