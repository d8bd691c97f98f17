"""The training loop: act, remember, learn, and the greedy evaluation that decides convergence.

The paper's algorithm (section II-C) as one loop over env steps: choose an epsilon-greedy action,
store the transition, take a learning step, and every `eval_every` steps follow the greedy route
from S to see whether it is the BFS optimum (on a dynamic sea, sea.py: whether the greedy policy
from S at every start phase meets the exact optimum in time, plan.judge). train.py wraps it in a
command line.

    env = GridWorld(2); agent = DQNAgent(env.obs_dim, env.n_actions, dueling=True, prioritized=True)
    history, evals, interrupted = train(env, agent, default_steps(env)); converged_at(evals)
"""

import sys
import time

import numpy as np

import plan
from env import VERY_LONG_ROUTE
from sea import Sea

DEFAULT_STEPS = 80_000  # budget of env steps per run; the paper converges by 12k-27k (section IV)
STEPS_PER_CELL = 200  # ... and on maps over 20 x 20, this many per cell (docs/deviations.md)
SEA_STEPS_PER_CELL = 375  # ... on a dynamic sea over 14 x 14: 150,000 on 20 x 20 (item 37)
BUDGET_ROUTE = VERY_LONG_ROUTE  # ... and beyond a route of 88 moves, twice the budget (item 43)
MEASURED_ROUTE = 128  # every measured map of up to this many moves is planned (README, Limits)
MEASURED_SIDE = 32  # ... and the longest side of a map they were measured on
EVAL_EVERY = 250  # env steps between greedy evaluations of the route from S
PATIENCE = 8  # optimal evaluations in a row that count as converged (docs/deviations.md, 13)


def default_steps(env):
    """The step budget of a run on `env`: DEFAULT_STEPS, or STEPS_PER_CELL per cell if more
    (SEA_STEPS_PER_CELL on a Sea, whose states are its cells times its phases); twice that on a
    shortest route of over BUDGET_ROUTE moves, whose runs converge late (docs/deviations.md, 43)."""
    per_cell = SEA_STEPS_PER_CELL if isinstance(env, Sea) else STEPS_PER_CELL
    steps = max(DEFAULT_STEPS, per_cell * env.height * env.width)
    return 2 * steps if env.shortest_path_length() > BUDGET_ROUTE else steps


def beyond_measured(env):
    """A one-line warning if env's shortest route is longer, or its map larger, than the
    defaults were shown to plan, else None."""
    length, side = env.shortest_path_length(), max(env.height, env.width)
    if length <= MEASURED_ROUTE and side <= MEASURED_SIDE:
        return None
    return (
        f"warning: the shortest route here is {length} moves on a {env.height} x {env.width} "
        f"map; the defaults are measured to plan routes of up to {MEASURED_ROUTE} moves on maps "
        f"of up to {MEASURED_SIDE} x {MEASURED_SIDE} (README, Limits): the greedy route may "
        "never reach G"
    )


# ------------------------------------------------------------------------- greedy route
def greedy_route(env, agent):
    """Follow argmax_a Q from S: (route as a list of cells, reached_goal).

    The greedy action of every open cell comes from one batched forward pass; the route stops at
    the goal, at a collision, or when it revisits a cell (a loop never reaches the goal).
    """
    rows, cols = env.free_cells()
    actions = np.zeros(env.grid.shape, dtype=np.int64)  # (H, W)
    actions[rows, cols] = np.argmax(agent.q_values(env.encode(rows, cols)), axis=1)
    position, route, seen = env.start, [env.start], {env.start}
    while True:
        position, reward, terminated = env.move(position, actions[position])
        if position == env.goal:
            return route + [position], True
        if terminated or position in seen:
            return route, False
        route.append(position)
        seen.add(position)


def is_optimal(route, reached, optimal_length):
    """Whether a greedy route (from greedy_route) reaches G in the BFS-optimal number of moves."""
    return reached and len(route) - 1 == optimal_length


def evaluate(env, agent, optimal_length=None):
    """(optimal, route, reached, metrics) of the greedy policy: on a static map the route from S
    against the BFS optimum (optimal_length, searched here if not given; metrics None); on a Sea
    plan.judge's verdict and metrics."""
    if isinstance(env, Sea):
        metrics = plan.judge(env, agent)
        return metrics["solved"], metrics["route"], metrics["reached"], metrics
    route, reached = greedy_route(env, agent)
    optimal_length = env.shortest_path_length() if optimal_length is None else optimal_length
    return is_optimal(route, reached, optimal_length), route, reached, None


# ------------------------------------------------------------------------- training loop
def train(
    env,
    agent,
    steps,
    eval_every=EVAL_EVERY,
    patience=PATIENCE,
    early_stop=True,
    progress=None,
    on_eval=None,
):
    """Run `steps` env steps of training; returns (history, evals, interrupted).

    history: one dict per finished episode (Episodes.finish). evals: (env_step, optimal) per
    greedy evaluation; with early_stop, training ends after `patience` optimal ones in a row.
    on_eval, if given, is called as on_eval(env_step, route, reached) at every evaluation;
    progress (a Progress) gets a line now and then. Ctrl-C ends training with interrupted True.
    """
    optimal_length = env.shortest_path_length()  # the BFS once, not at every evaluation
    episodes, evals, streak = Episodes(agent), [], 0
    obs, _ = env.reset(seed=agent.seed)
    try:
        for t in range(1, steps + 1):
            # act and store (section II-C): epsilon-greedy action, the transition into memory
            action = agent.act(obs)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            agent.remember(obs, action, reward, next_obs, terminated, truncated)
            # learn: sample a batch (by priority with PER), TD target, one gradient step
            if agent.env_steps % agent.config.learn_every == 0:
                episodes.add_loss(agent.learn())
            episodes.add_reward(reward)
            obs = next_obs
            if terminated or truncated:
                episodes.finish(env.steps, reached_goal=terminated and reward > 0)
                obs, _ = env.reset()
            # evaluate: the greedy route from S, against the BFS optimum
            if t % eval_every == 0:
                optimal, route, reached, _ = evaluate(env, agent, optimal_length)
                evals.append((agent.env_steps, optimal))
                if on_eval is not None:
                    on_eval(agent.env_steps, route, reached)
                streak = streak + 1 if optimal else 0
                if early_stop and streak >= patience:
                    break
            if progress is not None:
                progress.update(t, agent, episodes.history)
    except KeyboardInterrupt:
        return episodes.history, evals, True
    return episodes.history, evals, False


class Episodes:
    """The record of finished episodes: return, length, mean loss, epsilon, beta, seconds."""

    def __init__(self, agent):
        self.agent, self.history = agent, []
        self._begin()

    def _begin(self):
        self.ret, self.losses, self.td, self.start = 0.0, [], [], time.perf_counter()

    def add_reward(self, reward):
        self.ret += reward

    def add_loss(self, loss):
        """A learning step's loss (None before learn_start) and its unweighted mean delta^2."""
        if loss is not None:
            self.losses.append(loss)
            self.td.append(self.agent.last_td_mse)

    def finish(self, length, reached_goal):
        """Close an episode. "loss" is the IS-weighted loss the optimizer sees, "td_mse" the plain
        mean delta^2, comparable between uniform and prioritized replay."""
        now, agent = time.perf_counter(), self.agent
        self.history.append(
            {
                "episode": len(self.history) + 1,
                "env_steps": agent.env_steps,
                "return": self.ret,
                "length": length,
                "loss": float(np.mean(self.losses)) if self.losses else None,
                "td_mse": float(np.mean(self.td)) if self.td else None,
                "epsilon": agent.epsilon,
                "beta": getattr(agent.memory, "beta", None),
                "seconds": now - self.start,
                "reached_goal": bool(reached_goal),
            }
        )
        self._begin()


class Progress:
    """A live line on a terminal (rewritten in place), periodic plain lines otherwise."""

    def __init__(self, quiet, every_steps):
        self.quiet, self.every = quiet, every_steps
        self.tty = sys.stderr.isatty()
        self.t0 = self.last_time = time.perf_counter()
        self.last_step = 0

    def due(self, step):
        """Whether a line is due now: every 0.25 s on a terminal, every `every` steps otherwise."""
        if self.quiet:
            return False
        if self.tty:
            return time.perf_counter() - self.last_time > 0.25
        return step - self.last_step >= self.every

    def update(self, t, agent, history):
        """A line about the latest episode after t steps of this run, if one is due."""
        if not history or not self.due(t):
            return
        h = history[-1]
        beta = h["beta"] if h["beta"] is not None else "-"
        loss = h["loss"] if h["loss"] is not None else float("nan")
        rate = t / (time.perf_counter() - self.t0)
        self.write(
            f"episode {len(history)}  step {agent.env_steps}  eps {agent.epsilon:.3f}  "
            f"beta {beta}  return {h['return']:.0f}  length {h['length']}  "
            f"loss {loss:.4f}  {rate:.0f} steps/s",
            t,
        )

    def write(self, text, step):
        if self.tty:
            sys.stderr.write("\r" + text[:150].ljust(150))
        else:
            sys.stderr.write(text + "\n")
        self.last_time, self.last_step = time.perf_counter(), step

    def close(self):
        if self.tty and not self.quiet:
            sys.stderr.write("\n")


def converged_at(evals, patience=PATIENCE):
    """Env step of the first evaluation of the final unbroken optimal run, if >= patience long."""
    run = 0
    for _, optimal in reversed(evals):
        if not optimal:
            break
        run += 1
    return evals[len(evals) - run][0] if run >= patience else None
