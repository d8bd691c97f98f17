"""The training loop: act, remember, learn, and the greedy evaluation that decides convergence.

The paper's algorithm (section II-C) as one loop over env steps: choose an epsilon-greedy action,
store the transition, take a learning step, and every `eval_every` steps ask the env to judge
the greedy policy (env.judge: on a static map whether the greedy route from S is the BFS
optimum; on a dynamic sea whether it meets the exact optimum in time from every start phase).
The loop never asks which kind of env it has. train.py wraps it in a command line.

    env = GridWorld(2); agent = DQNAgent(env.obs_dim, env.n_actions, dueling=True, prioritized=True)
    history, evals, interrupted = train(env, agent); converged_at(evals)
"""

import sys
import time

import numpy as np

DEFAULT_STEPS = 80_000  # budget of env steps per run; the paper converges by 12k-27k (section IV)
EVAL_EVERY = 250  # env steps between greedy evaluations of the policy from S
PATIENCE = 8  # optimal evaluations in a row that count as converged


# ------------------------------------------------------------------------- training loop
def train(
    env,
    agent,
    steps=DEFAULT_STEPS,
    eval_every=EVAL_EVERY,
    patience=PATIENCE,
    early_stop=True,
    progress=None,
    on_eval=None,
):
    """Run `steps` env steps of training; returns (history, evals, interrupted).

    history: one dict per finished episode (Episodes.finish). evals: (env_step, optimal) per
    greedy evaluation (env.judge); with early_stop, training ends after `patience` optimal ones
    in a row.
    on_eval, if given, is called as on_eval(env_step, route, reached) at every evaluation;
    progress (a Progress) gets a line now and then. Ctrl-C ends training with interrupted True.
    """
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
            # evaluate: the env judges the greedy policy from S against its optimum
            if t % eval_every == 0:
                verdict = env.judge(agent)
                evals.append((agent.env_steps, verdict["optimal"]))
                if on_eval is not None:
                    on_eval(agent.env_steps, verdict["route"], verdict["reached"])
                streak = streak + 1 if verdict["optimal"] else 0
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
        beta = f"{h['beta']:.3f}" if h["beta"] is not None else "-"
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
