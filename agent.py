"""The DQN / Dueling DQN agent with tree-sampled replay (paper section II-C, Eqs. 1-2).

One learning step, as the paper's algorithm lists it:
  1. sample a batch from the replay memory (uniform, or by priority from the sum tree, Eq. 5);
  2. TD target y_j = r_j + gamma * (1 - done_j) * Q(s'_j, a'; theta^-), a' = argmax Q(s'_j, .; theta^-)
     (Eq. 1, Mnih et al. 2015), or a' = argmax Q(s'_j, .; theta) with double=True
     (van Hasselt et al. 2016; the form of the paper's TD error in section II-C); with n-step
     returns (n_step > 1) r_j is a sum of n discounted rewards and gamma is gamma^n;
  3. TD error delta_j = y_j - Q(s_j, a_j; theta); loss = mean_j w_j * delta_j^2, where w_j are
     the importance-sampling weights (Eq. 6; all 1 for uniform replay); loss="huber" replaces
     delta^2 by the Huber loss, and clip_grad, if set, rescales a long gradient;
  4. backprop by hand (Eq. 2), one RMSprop step (its rate falling to lr_end if set: item 42),
     new priorities |delta_j|, target update
     (soft, theta^- <- tau theta + (1 - tau) theta^-, or a hard copy every `target_update` steps).

    agent = DQNAgent(obs_dim=2, n_actions=4, dueling=True, prioritized=True, seed=0)
    a = agent.act(obs); agent.remember(obs, a, r, next_obs, terminated); loss = agent.learn()
"""

import dataclasses
import math
import sys
from collections import deque
from dataclasses import dataclass, field, fields

if sys.version_info < (3, 10):  # Config's `int | None` would fail with a TypeError below
    version = ".".join(map(str, sys.version_info[:3]))
    sys.exit(
        f"this code needs Python 3.10 or later (it uses `int | None`); this is Python {version}"
    )

import numpy as np

from env import LONG_ROUTE, VERY_LONG_ROUTE
from network import INITS, QNetwork, RMSprop, copy_params, soft_update
from sumtree import PrioritizedReplayBuffer, ReplayBuffer

def squared_loss(delta):
    """The paper's Eq. (1) per sample: (l, dl/d delta) with l = delta^2."""
    return delta * delta, 2.0 * delta


def huber_loss(delta):
    """Huber (1964) with threshold 1, per sample: l = delta^2 / 2 if |delta| <= 1, else |delta| - 1/2.

    Its derivative is delta clipped to [-1, 1]: a large TD error pulls no harder than an error of
    1 (Mnih et al. 2015 clip the error term this way; SB3 and CleanRL's DQN use smooth_l1_loss).
    """
    abs_delta = np.abs(delta)
    loss = np.where(abs_delta <= 1.0, 0.5 * delta * delta, abs_delta - 0.5)
    return loss, np.clip(delta, -1.0, 1.0)


LOSSES = {"mse": squared_loss, "huber": huber_loss}


def clip_by_norm(g, max_norm):
    """g rescaled to L2 norm max_norm if it is longer (Pascanu et al. 2013), else g itself."""
    norm = float(np.sqrt(g @ g))
    return g * (max_norm / norm) if norm > max_norm else g


EPSILON_DECAY_STEPS = 20_000  # the epsilon decay on a map of up to 200 cells ...
EPSILON_DECAY_PER_CELL = 100  # ... and env steps per cell on a larger map (Config.for_map)
LR, HIDDEN = 3e-4, (128, 128)  # RMSprop's rate and the hidden units on a static map ...
SEA_LR, SEA_HIDDEN = 1e-3, (256, 256)  # ... and on a dynamic sea (sea.py; deviations 40)
GAMMA, LONG_GAMMA = 0.95, 0.98  # the discount (deviations 23); on a long route (item 41)
LONG_LR_END = 0.0  # on a long route the learning rate falls linearly to this over the run (42)
VERY_LONG_LR = 1e-3  # ... from this rate on a route of over 88 moves, with a double target (44)

# What a Config field accepts: (test, the words an error message uses).
ABOVE_0 = (lambda v: v > 0, "above 0")
AT_LEAST_0 = (lambda v: v >= 0, "0 or more")
AT_LEAST_1 = (lambda v: v >= 1, "1 or more")
IN_0_1 = (lambda v: 0 <= v <= 1, "between 0 and 1")
IN_0_1_OPEN_0 = (lambda v: 0 < v <= 1, "above 0 and at most 1")
IN_0_1_OPEN_1 = (lambda v: 0 <= v < 1, "at least 0 and below 1")
TWO_SIZES = (lambda v: len(v) == 2 and min(v) > 0, "two sizes above 0")


def _passes(test, value):
    """test(value), with a value of the wrong type (a string for a rate, say) failing it."""
    try:
        return bool(test(value))
    except TypeError:
        return False


def setting(default, help, check=None, choices=None):
    """A Config field: its default, a one-line help (train.py's --help), and what it accepts.

    A field whose default is None also accepts None (the flag's value "none").
    """
    return field(default=default, metadata={"help": help, "check": check, "choices": choices})


@dataclass
class Config:
    """Every hyperparameter: the paper's value (section III-C) unless docs/deviations.md says why not.

    Each field holds its default, a one-line help and what it accepts (setting); train.py makes
    a flag of each (--memory-size for memory_size), and a checkpoint stores them all.
    """

    lr: float | None = setting(
        None, "RMSprop learning rate; none: the map's, 3e-4, or 1e-3 on a sea or a route over 88 "
        "moves (deviations 5, 40, 44)",
        ABOVE_0,
    )  # fmt: skip
    gamma: float | None = setting(
        None, "discount factor; none: 0.95, or 0.98 on a route over 44 moves (deviations 23, 41)",
        IN_0_1,
    )
    lr_end: float | None = setting(
        None, "RMSprop rate at the end of a linear decay from lr; none: no decay, or 0 on a "
        "route over 44 moves (deviations 42)", AT_LEAST_0,
    )  # fmt: skip
    lr_decay_steps: int | None = setting(
        None, "env steps of that decay; none: the run's --steps or budget", AT_LEAST_1
    )
    n_step: int = setting(1, "rewards summed before bootstrapping; 1: Eq. (1)", AT_LEAST_1)
    hidden: tuple | None = setting(
        None, "units of the two hidden layers; none: the map's, 128 128 or on a sea 256 256 "
        "(deviations 4, 40)", TWO_SIZES,
    )  # fmt: skip
    batch_size: int = setting(64, "transitions per learning step", AT_LEAST_1)
    memory_size: int = setting(20_000, "replay memory capacity (deviations 25)", AT_LEAST_1)
    epsilon_start: float = setting(0.5, "probability of a random action at the start", IN_0_1)
    epsilon_end: float = setting(0.05, "... at the end of its linear decay", IN_0_1)
    epsilon_decay_steps: int | None = setting(
        None, "env steps of the epsilon decay; none: the map's (Config.for_map)", AT_LEAST_1
    )
    alpha: float = setting(0.6, "PER: how much prioritisation, 0 = uniform (Eq. 5)", AT_LEAST_0)
    beta: float = setting(0.4, "PER: initial importance-sampling exponent (Eq. 6)", IN_0_1)
    beta_increment: float = setting(0.001, "PER: beta grows by this per batch, to 1", AT_LEAST_0)
    priority_eps: float = setting(0.01, "PER: p_j = |delta_j| + priority_eps", ABOVE_0)
    tau: float = setting(0.01, "soft target update rate (unless target_update)", IN_0_1_OPEN_0)
    target_update: int | None = setting(
        None, "a hard target copy every this many learning steps instead", AT_LEAST_1
    )
    learn_start: int = setting(500, "transitions stored before learning begins", AT_LEAST_0)
    learn_every: int = setting(1, "env steps per learning step", AT_LEAST_1)
    loss: str = setting("mse", "the squared TD error of Eq. (1), or Huber", choices=tuple(LOSSES))
    clip_grad: float | None = setting(None, "rescale the gradient to at most this L2 norm", ABOVE_0)
    init: str = setting("he", "initial weights (network.init_affine)", choices=INITS)
    rms_rho: float = setting(0.9, "RMSprop decay of the mean square", IN_0_1_OPEN_1)
    rms_eps: float = setting(1e-8, "RMSprop denominator guard", ABOVE_0)
    dtype: str = setting(
        "float32", "of parameters and replay (deviations 16)", choices=("float32", "float64")
    )

    def __post_init__(self):
        self.hidden = None if self.hidden is None else tuple(int(h) for h in self.hidden)
        bad = []
        for f in fields(self):
            value, meta = getattr(self, f.name), f.metadata
            check, choices = meta["check"], meta["choices"]
            if value is None and f.default is None:
                continue  # None: the field's own default (the map's decay, no clipping, ...)
            if choices is not None and value not in choices:
                bad.append(f"{f.name}={value!r} (one of {', '.join(choices)})")
            elif check is not None and not _passes(check[0], value):
                bad.append(f"{f.name}={value!r} (must be {check[1]})")
        if bad:
            raise ValueError(f"invalid config value(s): {'; '.join(bad)}")
        if self.lr_decay_steps is not None and self.lr_end is None:
            raise ValueError(
                f"lr_decay_steps={self.lr_decay_steps} has no effect without lr_end: "
                "give lr_end, the rate the decay ends at"
            )
        if self.learn_start > self.memory_size:  # the memory would never hold enough to learn
            raise ValueError(
                f"learn_start={self.learn_start} exceeds memory_size={self.memory_size}: "
                "learning would never begin"
            )

    def for_map(self, env, steps=None):
        """This Config with the settings that follow the map filled in, where left at None.

        steps: the run's budget of env steps (train.py's --steps or loop.default_steps): a
        long route's learning rate decays over it, so without it the agent refuses to be built.

        epsilon_decay_steps: 20,000 env steps on maps of up to 200 cells (14 x 14), then 100 per
        cell (40,000 on 20 x 20): a larger sea needs longer to explore (deviations, 2 and 30).
        lr and hidden: 3e-4 and 128 x 128, or on a dynamic sea (env.dynamic) 1e-3 and 256 x 256:
        there the values of one cell differ from phase to phase by a few steps' wait (item 40).
        gamma: 0.95, or 0.98 on a shortest route of over env.LONG_ROUTE = 44 moves: at 0.95 the
        value of S there is below 1 (10 * 0.95**45 = 0.99), and a detour hardly changes it (41).
        lr_end: on such a route the learning rate falls linearly from lr to 0 over the run: at a
        constant rate the noise of the gradient steps is larger than the value a detour costs,
        and the greedy route comes and goes (42). lr_decay_steps: the run's steps, if lr_end is set.
        On a route of over env.VERY_LONG_ROUTE = 88 moves lr starts at 1e-3, and the run takes
        the double-DQN target (double_for_map): far from G the values start too high, and the
        TD errors that bring them down are small, so both the error and the step are changed (44).
        """
        sea = getattr(env, "dynamic", False)
        cells = env.height * env.width
        route = env.shortest_path_length()
        long_route, very_long_route = route > LONG_ROUTE, route > VERY_LONG_ROUTE
        filled = {
            "gamma": LONG_GAMMA if long_route else GAMMA,
            "epsilon_decay_steps": max(EPSILON_DECAY_STEPS, EPSILON_DECAY_PER_CELL * cells),
            "lr": SEA_LR if sea else VERY_LONG_LR if very_long_route else LR,
            "hidden": SEA_HIDDEN if sea else HIDDEN,
            "lr_end": LONG_LR_END if long_route else None,
        }
        config = self._fill(filled)
        if config.lr_end is None:
            return config
        return config._fill({"lr_decay_steps": steps})

    def without_map(self):
        """This Config with what follows the map filled in, where left at None, as on a small
        static map (an agent built without Config.for_map)."""
        return self._fill(
            {"gamma": GAMMA, "epsilon_decay_steps": EPSILON_DECAY_STEPS, "lr": LR, "hidden": HIDDEN}
        )

    def _fill(self, values):
        """This Config with the fields of `values` that are None here set to their values."""
        values = {k: v for k, v in values.items() if getattr(self, k) is None}
        return dataclasses.replace(self, **values) if values else self


def double_for_map(env, given=None):
    """Whether a run on `env` takes the double-DQN target: `given` if not None (train.py's
    --double or --no-double), else on a shortest route of over env.VERY_LONG_ROUTE = 88 moves.
    There the max in Eq. (1) leaves the values far from G too high for most of a run, by more
    than a detour costs (van Hasselt et al. 2016; experiments/horizon.py; deviations, item 44)."""
    if given is not None:
        return bool(given)
    return env.shortest_path_length() > VERY_LONG_ROUTE


class DQNAgent:
    """DQN (Mnih et al. 2015) with optional dueling head, prioritized replay and double target."""

    def __init__(
        self,
        obs_dim,
        n_actions,
        config=None,
        *,
        dueling=False,
        prioritized=False,
        double=False,
        seed=0,
    ):
        cfg = config if config is not None else Config()
        cfg = cfg.without_map()  # no map given (Config.for_map): a small static map's settings
        if cfg.lr_end is not None and cfg.lr_decay_steps is None:
            raise ValueError(f"lr_end={cfg.lr_end} needs lr_decay_steps, the steps of the decay "
                             "(Config.for_map(env, steps) fills in the run's steps)")
        self.config = cfg
        self.obs_dim, self.n_actions = int(obs_dim), int(n_actions)
        self.dueling, self.prioritized, self.double, self.seed = dueling, prioritized, double, seed
        self.rng = np.random.default_rng(seed)
        net = (obs_dim, n_actions, cfg.hidden, dueling, self.rng, cfg.dtype, cfg.init)
        self.online, self.target = QNetwork(*net), QNetwork(*net)
        copy_params(self.target.params, self.online.params)
        # RMSprop and the target update work on the flat parameter vector (network.QNetwork):
        # the same formulas, element by element, in a few NumPy calls instead of one per array.
        self.optimizer = RMSprop({"theta": self.online.flat}, cfg.lr, cfg.rms_rho, cfg.rms_eps)
        if prioritized:
            self.memory = PrioritizedReplayBuffer(
                cfg.memory_size,
                obs_dim,
                cfg.alpha,
                cfg.beta,
                cfg.beta_increment,
                cfg.priority_eps,
                self.rng,
                cfg.dtype,
            )
        else:
            self.memory = ReplayBuffer(cfg.memory_size, obs_dim, self.rng, cfg.dtype)
        self._recent = deque()  # (obs, action, reward) of the steps not yet stored (n-step)
        self.env_steps = 0  # transitions remembered
        self.learn_steps = 0  # learning steps taken
        self.last_td_mse = None  # mean delta^2 of the latest batch, without the IS weights
        self._rows = np.arange(cfg.batch_size)  # (B,) row index for picking Q(s_j, a_j)

    @property
    def epsilon(self):
        """Probability of a random action: linear from epsilon_start to epsilon_end."""
        cfg = self.config
        frac = min(1.0, self.env_steps / cfg.epsilon_decay_steps)
        return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)

    @property
    def learning_rate(self):
        """RMSprop's rate: lr, or linear from lr to lr_end over lr_decay_steps env steps."""
        cfg = self.config
        if cfg.lr_end is None:
            return cfg.lr
        frac = min(1.0, self.env_steps / cfg.lr_decay_steps)
        return cfg.lr + frac * (cfg.lr_end - cfg.lr)

    def q_values(self, obs_batch):
        """Q(s, .; theta): (B, n_actions) for obs_batch: (B, obs_dim)."""
        return self.online.forward(np.asarray(obs_batch).reshape(-1, self.obs_dim))

    def act(self, obs, greedy=False):
        """epsilon-greedy: a random action with probability epsilon, else argmax_a Q(s, a)."""
        # EXERCISE 7: epsilon-greedy action choice (paper section II-C)
        if not greedy and self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.n_actions))
        return int(np.argmax(self.q_values(obs)[0]))
        # END EXERCISE

    def remember(self, obs, action, reward, next_obs, terminated, truncated=False):
        """Store a transition. `terminated` (not truncated) marks a state that never bootstraps.

        With n_step = n > 1 the stored transition is (s_t, a_t, R_t, s_t+n, done), where
        R_t = r_t + gamma r_t+1 + ... + gamma^(n-1) r_t+n-1 (n-step returns, Sutton & Barto
        section 7.1; Rainbow, Hessel et al. 2018): a step waits until n steps have followed it.
        At a terminal state the waiting steps are stored with their shorter returns (nothing
        follows to bootstrap from); at a truncation they are dropped, having no s_t+n.
        """
        self.env_steps += 1
        self._recent.append((obs, action, reward))
        if len(self._recent) == self.config.n_step:
            self._store_oldest(next_obs, terminated)
        while terminated and self._recent:
            self._store_oldest(next_obs, True)
        if truncated:
            self._recent.clear()

    def _store_oldest(self, next_obs, done):
        """Store the oldest waiting step with the discounted sum of the rewards after it."""
        obs, action, _ = self._recent[0]
        ret = sum(self.config.gamma**k * r for k, (_, _, r) in enumerate(self._recent))
        self.memory.add(obs, action, ret, next_obs, done)
        self._recent.popleft()

    def td_target(self, reward, next_obs, done):
        """y = r + gamma * (1 - done) * Q(s', a'; theta^-), Eq. (1); double picks a' online."""
        # EXERCISE 8: TD target with terminal masking, and its double-DQN form (paper Eq. 1)
        q_next = self.target.forward(next_obs)  # (B, n_actions), theta^-
        if self.double:
            a_next = np.argmax(self.online.forward(next_obs), axis=1)  # a' by theta (van Hasselt)
        else:
            a_next = np.argmax(q_next, axis=1)  # a' = argmax_a' Q(s', a'; theta^-)
        rows = np.arange(len(reward))
        gamma_n = self.config.gamma**self.config.n_step  # gamma, or gamma^n after n rewards
        return reward + gamma_n * (1.0 - done) * q_next[rows, a_next]  # (B,)
        # END EXERCISE

    def learn(self):
        """One learning step on a sampled batch; returns the loss, or None before learn_start."""
        cfg = self.config
        if len(self.memory) < max(cfg.learn_start, 1):
            return None
        indices, batch, w = self.memory.sample(cfg.batch_size)
        # The target comes first: backward() uses the cache of the latest online forward.
        y = self.td_target(batch["reward"], batch["next_obs"], batch["done"])  # (B,)
        q = self.online.forward(batch["obs"])  # (B, n_actions)
        rows, a = self._rows, batch["action"]
        delta = y - q[rows, a]  # TD error delta_j
        l_j, dl_j = LOSSES[cfg.loss](delta)  # per-sample loss l(delta_j) and its derivative, (B,)
        B = len(delta)
        loss = float(w @ l_j) / B  # Eq. (1): mean_j w_j l(delta_j), weighted by Eq. (6)
        self.last_td_mse = float((delta * delta).sum()) / B  # unweighted: comparable across replays
        if not math.isfinite(loss):
            raise FloatingPointError(
                f"loss became {loss} at learning step {self.learn_steps + 1} "
                f"(env step {self.env_steps}); try a smaller learning rate"
            )
        dq = np.zeros_like(q)  # (B, n_actions): only Q(s_j, a_j) enters the loss
        dq[rows, a] = (-1.0 / B) * (w * dl_j)  # Eq. (2): dL/dQ(s_j, a_j) = -w_j l'(delta_j) / B
        g = self.online.flatten(self.online.backward(dq))  # dL/dtheta, the order of online.flat
        if cfg.clip_grad is not None:
            g = clip_by_norm(g, cfg.clip_grad)
        self.optimizer.lr = self.learning_rate
        self.optimizer.step({"theta": g})
        self.memory.update_priorities(indices, delta)  # p_j <- |delta_j|
        self.learn_steps += 1
        if cfg.target_update is None:
            soft_update({"theta": self.target.flat}, {"theta": self.online.flat}, cfg.tau)
        elif self.learn_steps % cfg.target_update == 0:
            copy_params(self.target.params, self.online.params)
        return loss
