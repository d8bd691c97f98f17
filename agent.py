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
  4. backprop by hand (Eq. 2), one RMSprop step (its rate falling linearly to lr_end if set),
     new priorities |delta_j|, target update
     (soft, theta^- <- tau theta + (1 - tau) theta^-, or a hard copy every `target_update` steps).

    agent = DQNAgent(obs_dim=2, n_actions=4, dueling=True, prioritized=True, seed=0)
    a = agent.act(obs); agent.remember(obs, a, r, next_obs, terminated); loss = agent.learn()
"""

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from network import INITS, QNetwork, RMSprop, copy_params, soft_update
from settings import (
    ABOVE_0, AT_LEAST_0, AT_LEAST_1, IN_0_1, IN_0_1_OPEN_0, IN_0_1_OPEN_1, TWO_SIZES,
    check_fields, setting,
)  # fmt: skip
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


@dataclass
class Config:
    """Every hyperparameter, with one plain default each: the paper's value (section III-C), or
    where docs/deviations.md says why not, the project's; these are the values the built-in
    maps train with.

    Each field holds its default, a one-line help and what it accepts (settings.setting);
    train.py makes a flag of each (--memory-size for memory_size), and a checkpoint stores them.
    """

    lr: float = setting(3e-4, "RMSprop learning rate (the paper: 1e-4)", ABOVE_0)
    gamma: float = setting(0.95, "discount factor (the paper: 0.9)", IN_0_1)
    lr_end: float | None = setting(
        None, "the rate at the end of a linear decay from lr; none: a constant rate", AT_LEAST_0
    )
    lr_decay_steps: int | None = setting(
        None, "env steps of that decay (needed with lr_end)", AT_LEAST_1
    )
    n_step: int = setting(1, "rewards summed before bootstrapping; 1: Eq. (1)", AT_LEAST_1)
    hidden: tuple = setting((128, 128), "units of the two hidden layers (the paper: 50 20)",
                            TWO_SIZES)  # fmt: skip
    batch_size: int = setting(64, "transitions per learning step", AT_LEAST_1)
    memory_size: int = setting(20_000, "replay memory capacity (the paper: 3000)", AT_LEAST_1)
    epsilon_start: float = setting(0.5, "probability of a random action at the start", IN_0_1)
    epsilon_end: float = setting(0.05, "... at the end of its linear decay", IN_0_1)
    epsilon_decay_steps: int = setting(20_000, "env steps of the epsilon decay", AT_LEAST_1)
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
        "float32", "of parameters and replay (float64: for checking)", choices=("float32", "float64")
    )

    def __post_init__(self):
        if isinstance(self.hidden, list):  # a checkpoint's JSON gives a list
            self.hidden = tuple(self.hidden)
        check_fields(self)
        if (self.lr_end is None) != (self.lr_decay_steps is None):
            given, missing = ("lr_end", "lr_decay_steps") if self.lr_decay_steps is None else (
                "lr_decay_steps", "lr_end")  # fmt: skip
            raise ValueError(
                f"{given}={getattr(self, given)} needs {missing}: a decay has a length and an end"
            )
        if self.learn_start > self.memory_size:  # the memory would never hold enough to learn
            raise ValueError(
                f"learn_start={self.learn_start} exceeds memory_size={self.memory_size}: "
                "learning would never begin"
            )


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
