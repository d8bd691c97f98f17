"""The training loop: act, remember, learn, and the greedy evaluation that decides convergence.

The paper's algorithm (section II-C) as one loop over env steps: choose an epsilon-greedy action,
store the transition, take a learning step, and every `eval_every` steps follow the greedy route
from S to see whether it is the BFS optimum. train.py wraps it in a command line.

    history, evals, interrupted = train(GridWorld(2), DQNAgent(2, 4, dueling=True, prioritized=True), 80_000)
    converged_at(evals, patience=8)
"""

import sys
import time

import numpy as np

DEFAULT_STEPS = 80_000  # budget of env steps per run; the paper converges by 12k-27k (section IV)
STEPS_PER_CELL = 200  # ... and on maps over 20 x 20, this many per cell (docs/deviations.md)


def default_steps(env):
    """The step budget of a run on `env`: 80,000 up to 20 x 20, then 200 per cell."""
    return max(DEFAULT_STEPS, STEPS_PER_CELL * env.height * env.width)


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


# ------------------------------------------------------------------------- training loop
class Progress:
    """A live line on a terminal (rewritten in place), periodic plain lines otherwise."""

    def __init__(self, quiet, every_steps):
        self.quiet, self.every = quiet, every_steps
        self.tty = sys.stderr.isatty()
        self.last_time, self.last_step = time.perf_counter(), 0

    def due(self, step):
        """Whether a line is due now: every 0.25 s on a terminal, every `every` steps otherwise."""
        if self.quiet:
            return False
        if self.tty:
            return time.perf_counter() - self.last_time > 0.25
        return step - self.last_step >= self.every

    def write(self, text, step):
        if self.tty:
            sys.stderr.write("\r" + text[:150].ljust(150))
        else:
            sys.stderr.write(text + "\n")
        self.last_time, self.last_step = time.perf_counter(), step

    def close(self):
        if self.tty and not self.quiet:
            sys.stderr.write("\n")


def train(
    env, agent, steps, eval_every=250, patience=8, early_stop=True, progress=None, on_eval=None
):
    """Run `steps` env steps of training; returns (history, evals, interrupted).

    on_eval, if given, is called as on_eval(env_step, route, reached) at every evaluation.

    history: one dict per finished episode ("loss" is the IS-weighted loss the optimizer sees,
    "td_mse" the plain mean delta^2, comparable between uniform and prioritized replay).
    evals: (env_step, optimal) per greedy evaluation.
    """
    optimal_length = env.shortest_path_length()
    history, evals = [], []
    cfg = agent.config
    start_step, t0 = agent.env_steps, time.perf_counter()
    obs, _ = env.reset(seed=agent.seed)
    ep_return, ep_losses, ep_td, ep_start = 0.0, [], [], time.perf_counter()
    streak, interrupted = 0, False
    try:
        for t in range(1, steps + 1):
            action = agent.act(obs)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            agent.remember(obs, action, reward, next_obs, terminated, truncated)
            if agent.env_steps % cfg.learn_every == 0:
                loss = agent.learn()
                if loss is not None:
                    ep_losses.append(loss)
                    ep_td.append(agent.last_td_mse)
            obs, ep_return = next_obs, ep_return + reward
            if terminated or truncated:
                now = time.perf_counter()
                history.append(
                    {
                        "episode": len(history) + 1,
                        "env_steps": agent.env_steps,
                        "return": ep_return,
                        "length": env.steps,
                        "loss": float(np.mean(ep_losses)) if ep_losses else None,
                        "td_mse": float(np.mean(ep_td)) if ep_td else None,
                        "epsilon": agent.epsilon,
                        "beta": getattr(agent.memory, "beta", None),
                        "seconds": now - ep_start,
                        "reached_goal": bool(terminated and reward > 0),
                    }
                )
                obs, _ = env.reset()
                ep_return, ep_losses, ep_td, ep_start = 0.0, [], [], now
            if t % eval_every == 0:
                route, reached = greedy_route(env, agent)
                optimal = is_optimal(route, reached, optimal_length)
                evals.append((agent.env_steps, optimal))
                if on_eval is not None:
                    on_eval(agent.env_steps, route, reached)
                streak = streak + 1 if optimal else 0
                if early_stop and streak >= patience:
                    break
            step = agent.env_steps - start_step
            if progress is not None and history and progress.due(step):  # format only when due
                h = history[-1]
                rate = t / (time.perf_counter() - t0)
                beta = h["beta"] if h["beta"] is not None else "-"
                loss = h["loss"] if h["loss"] is not None else float("nan")
                progress.write(
                    f"episode {len(history)}  step {agent.env_steps}  eps {agent.epsilon:.3f}  "
                    f"beta {beta}  return {h['return']:.0f}  length {h['length']}  "
                    f"loss {loss:.4f}  {rate:.0f} steps/s",
                    step,
                )
    except KeyboardInterrupt:
        interrupted = True
    return history, evals, interrupted


def converged_at(evals, patience):
    """Env step of the first evaluation of the final unbroken optimal run, if >= patience long."""
    run = 0
    for _, optimal in reversed(evals):
        if not optimal:
            break
        run += 1
    return evals[len(evals) - run][0] if run >= patience else None
