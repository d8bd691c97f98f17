"""The DQN / Dueling DQN agent with tree-sampled replay (paper section II-C, Eqs. 1-2).

One learning step, as the paper's algorithm lists it:
  1. sample a batch from the replay memory (uniform, or by priority from the sum tree, Eq. 5);
  2. TD target y_j = r_j + gamma * (1 - done_j) * Q(s'_j, a'; theta^-), a' = argmax Q(s'_j, .; theta^-)
     (Eq. 1, Mnih et al. 2015), or a' = argmax Q(s'_j, .; theta) with double=True
     (van Hasselt et al. 2016; the form of the paper's TD error in section II-C); with n-step
     returns (n_step > 1, off by default) r_j is a sum of n discounted rewards and gamma is gamma^n;
  3. TD error delta_j = y_j - Q(s_j, a_j; theta); loss = mean_j w_j * delta_j^2, where w_j are
     the importance-sampling weights (Eq. 6; all 1 for uniform replay); loss="huber" replaces
     delta^2 by the Huber loss, and clip_grad rescales a long gradient (both off by default);
  4. backprop by hand (Eq. 2), one RMSprop step, new priorities |delta_j|, target update
     (soft, theta^- <- tau theta + (1 - tau) theta^-, or a hard copy every `target_update` steps).

    agent = DQNAgent(obs_dim=2, n_actions=4, dueling=True, prioritized=True, seed=0)
    a = agent.act(obs); agent.remember(obs, a, r, next_obs, terminated); loss = agent.learn()
"""

import dataclasses
import json
import math
import os
import sys
from collections import deque
from dataclasses import dataclass

if sys.version_info < (3, 10):  # Config's `int | None` would fail with a TypeError below
    version = ".".join(map(str, sys.version_info[:3]))
    sys.exit(
        f"this code needs Python 3.10 or later (it uses `int | None`); this is Python {version}"
    )

import numpy as np

from network import INITS, QNetwork, RMSprop, copy_params, soft_update
from sumtree import PrioritizedReplayBuffer, ReplayBuffer

CHECKPOINT_FORMAT = "usv-dqn-checkpoint-2"  # 2: RMSprop state as one flat vector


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


@dataclass
class Config:
    """Every hyperparameter. Paper values (section III-C) unless docs/deviations.md lists one."""

    lr: float = 3e-4  # RMSprop learning rate (paper: 1e-4; deviations, 5 and 25)
    gamma: float = 0.95  # discount factor (paper: 0.9; deviations, 23)
    n_step: int = 1  # rewards summed before bootstrapping: 1 is the paper's Eq. (1)
    hidden: tuple = (128, 128)  # units of the two hidden layers (paper: 50, 20; deviations, 4)
    batch_size: int = 64  # transitions per learning step
    memory_size: int = 20_000  # replay memory capacity N (paper: 3000; deviations, 25)
    epsilon_start: float = 0.5  # probability of a random action at the start
    epsilon_end: float = 0.05  # ... after epsilon_decay_steps env steps (linear decay)
    epsilon_decay_steps: int | None = None  # env steps of the decay; None: the map's (for_map)
    alpha: float = 0.6  # PER: how much prioritisation, 0 = uniform (Eq. 5)
    beta: float = 0.4  # PER: initial importance-sampling exponent (Eq. 6)
    beta_increment: float = 0.001  # PER: beta grows by this per sample, up to 1
    priority_eps: float = 0.01  # PER: p = (|delta| + priority_eps)^alpha
    tau: float = 0.01  # soft target update rate, used when target_update is None
    target_update: int | None = None  # hard copy every this many learning steps, if set
    learn_start: int = 500  # transitions stored before learning begins
    learn_every: int = 1  # env steps per learning step (the training loop honours it)
    loss: str = "mse"  # "mse": the paper's squared TD error, Eq. (1); or "huber"
    clip_grad: float | None = None  # rescale the gradient to at most this L2 norm, if set
    init: str = "he"  # initial weights: "he" (normal, zero biases) or "torch" (network.init_affine)
    rms_rho: float = 0.9  # RMSprop decay of the mean square
    rms_eps: float = 1e-8  # RMSprop denominator guard
    dtype: str = "float32"  # of network parameters and replay storage (deviations, 16)

    def __post_init__(self):
        self.hidden = tuple(int(h) for h in self.hidden)
        decay = self.epsilon_decay_steps
        checks = {
            "lr": self.lr > 0,
            "gamma": 0 <= self.gamma <= 1,
            "n_step": self.n_step >= 1,
            "hidden": len(self.hidden) == 2 and min(self.hidden) > 0,
            "batch_size": self.batch_size >= 1,
            "memory_size": self.memory_size >= 1,
            "epsilon_start": 0 <= self.epsilon_start <= 1,
            "epsilon_end": 0 <= self.epsilon_end <= 1,
            "epsilon_decay_steps": decay is None or decay > 0,  # None: the map's (for_map)
            "tau": 0 < self.tau <= 1,
            "target_update": self.target_update is None or self.target_update >= 1,
            "learn_start": self.learn_start >= 0,
            "learn_every": self.learn_every >= 1,
            "rms_rho": 0 <= self.rms_rho < 1,
            "loss": self.loss in LOSSES,
            "clip_grad": self.clip_grad is None or self.clip_grad > 0,
            "init": self.init in INITS,
            "dtype": self.dtype in ("float32", "float64"),
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(
                f"invalid config value(s): {', '.join(f'{b}={getattr(self, b)!r}' for b in bad)}"
            )
        if self.learn_start > self.memory_size:  # the memory would never hold enough to learn
            raise ValueError(
                f"learn_start={self.learn_start} exceeds memory_size={self.memory_size}: "
                "learning would never begin"
            )

    def for_map(self, env):
        """This Config with the settings that follow the map filled in, where left at None.

        epsilon_decay_steps: 20,000 env steps on maps of up to 200 cells (14 x 14), then 100 per
        cell (40,000 on 20 x 20): a larger sea needs longer to explore (deviations, 2 and 30).
        """
        if self.epsilon_decay_steps is not None:
            return self
        cells = env.height * env.width
        decay = max(EPSILON_DECAY_STEPS, EPSILON_DECAY_PER_CELL * cells)
        return dataclasses.replace(self, epsilon_decay_steps=decay)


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
        if cfg.epsilon_decay_steps is None:  # no map given (Config.for_map): a small map's decay
            cfg = dataclasses.replace(cfg, epsilon_decay_steps=EPSILON_DECAY_STEPS)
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
        self.env_info = None  # what a loaded checkpoint says of its observations (save)

    @property
    def epsilon(self):
        """Probability of a random action: linear from epsilon_start to epsilon_end."""
        cfg = self.config
        frac = min(1.0, self.env_steps / cfg.epsilon_decay_steps)
        return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)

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
        self.optimizer.step({"theta": g})
        self.memory.update_priorities(indices, delta)  # p_j <- |delta_j|
        self.learn_steps += 1
        if cfg.target_update is None:
            soft_update({"theta": self.target.flat}, {"theta": self.online.flat}, cfg.tau)
        elif self.learn_steps % cfg.target_update == 0:
            copy_params(self.target.params, self.online.params)
        return loss

    # ---------------------------------------------------------------- checkpoints
    def save(self, path, env_info=None):
        """Write parameters, optimizer state, config, flags and counters to an .npz file.

        env_info: what the observations were (e.g. {"obs": "onehot", "height": 12, "width": 12}),
        kept so that a loaded agent can be checked against the map it is used on; it comes back
        as `agent.env_info`. The replay memory is not saved: a loaded agent refills it before
        learning again.
        """
        arrays = {"format": np.array(CHECKPOINT_FORMAT)}
        for prefix, params in (
            ("online", self.online.params),
            ("target", self.target.params),
            ("rms_v", self.optimizer.v),
        ):
            for k, p in params.items():
                arrays[f"{prefix}/{k}"] = p
        meta = {
            "config": dataclasses.asdict(self.config),
            "obs_dim": self.obs_dim,
            "n_actions": self.n_actions,
            "dueling": self.dueling,
            "prioritized": self.prioritized,
            "double": self.double,
            "seed": self.seed,
            "env_steps": self.env_steps,
            "learn_steps": self.learn_steps,
            "beta": getattr(self.memory, "beta", None),
            "rng_state": self.rng.bit_generator.state,
            "env": env_info,
        }
        arrays["meta"] = np.array(json.dumps(meta))
        tmp = f"{path}.tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path):
        """Rebuild an agent from `save`; never unpickles. Raises ValueError on a bad file."""
        if not os.path.isfile(path):
            raise ValueError(f"{path}: no such checkpoint file")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            if str(arrays.get("format")) != CHECKPOINT_FORMAT:
                raise ValueError("missing format marker")
            meta = json.loads(str(arrays["meta"]))
            config = Config(**meta["config"])
        except Exception as e:  # a zip that is not ours, a text file, a truncated file, ...
            raise ValueError(f"{path}: not a checkpoint written by DQNAgent.save ({e})") from None
        agent = cls(
            meta["obs_dim"],
            meta["n_actions"],
            config,
            dueling=meta["dueling"],
            prioritized=meta["prioritized"],
            double=meta["double"],
            seed=meta["seed"],
        )
        for prefix, params in (
            ("online", agent.online.params),
            ("target", agent.target.params),
            ("rms_v", agent.optimizer.v),
        ):
            for k, p in params.items():
                saved = arrays.get(f"{prefix}/{k}")
                if saved is None or saved.shape != p.shape:
                    got = "missing" if saved is None else f"shape {saved.shape}"
                    raise ValueError(f"{path}: {prefix}/{k} is {got}, expected shape {p.shape}")
                p[...] = saved
        agent.env_steps, agent.learn_steps = meta["env_steps"], meta["learn_steps"]
        if meta["beta"] is not None and agent.prioritized:
            agent.memory.beta = meta["beta"]
        agent.rng.bit_generator.state = meta["rng_state"]
        agent.env_info = meta.get("env")  # None in a checkpoint written without it
        return agent
