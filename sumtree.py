"""The tree sampling mechanism (paper section II-B, Eqs. 5-6; Fig. 3): a sum tree and two replay memories.

Proportional prioritized experience replay (Schaul et al. 2016, "Prioritized Experience Replay"):
transition j is replayed with probability P(j) = p_j^alpha / sum_i p_i^alpha (Eq. 5), where the
priority p_j = |delta_j| + priority_eps comes from the absolute TD error, and each sampled
transition is weighted by the importance-sampling weight w_j = (N * P(j))^-beta / max_i w_i
(Eq. 6), N being the number of transitions stored.

A sum tree stores p_j^alpha in leaf j and, in every inner node, the sum of its two children, so
the root holds sum_i p_i^alpha. Sampling a value v uniformly in [0, total) and walking down from
the root (left if v < left sum, else subtract it and go right) lands on leaf j with probability
p_j^alpha / total = P(j): O(log N) per sample and per update. Here every walk and every update
runs level by level over a whole batch as NumPy operations (no Python loop per element).

    memory = PrioritizedReplayBuffer(3000, obs_dim=2, rng=np.random.default_rng(0))
    indices, batch, weights = memory.sample(64); memory.update_priorities(indices, td_errors)
"""

import numpy as np


class SumTree:
    """A binary sum tree over `capacity` leaves, stored as an array in heap order (Fig. 3).

    nodes[1] is the root, the children of node k are 2k and 2k+1, and leaf i sits at node
    size + i, where size is the smallest power of two >= capacity (leaves past `capacity` stay 0,
    so every leaf is at the same depth and the batch walks down together).
    """

    def __init__(self, capacity):
        if not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.depth = int(np.ceil(np.log2(self.capacity))) if self.capacity > 1 else 0
        self.size = 1 << self.depth  # number of leaf slots, a power of two
        self.nodes = np.zeros(2 * self.size)  # (2 * size,) float64; nodes[0] is unused
        # Views of the children: left[k] is nodes[2k] and right[k] is nodes[2k + 1], so the
        # children of a whole batch of nodes are read with one index each.
        self._left, self._right = self.nodes[0::2], self.nodes[1::2]

    @property
    def total(self):
        """The sum of all priorities (the root)."""
        return float(self.nodes[1])

    def _leaf_indices(self, indices):
        idx = np.asarray(indices)
        if (
            idx.dtype.kind not in "iu"
            or idx.min(initial=0) < 0
            or idx.max(initial=0) >= self.capacity
        ):
            raise IndexError(
                f"leaf indices must be integers in [0, {self.capacity}), got {indices!r}"
            )
        return idx

    def get(self, indices):
        """Priorities of the given leaves (a scalar or an array of indices)."""
        return self.nodes[self.size + self._leaf_indices(indices)]

    def update(self, indices, priorities):
        """Set the priorities of the given leaves and recompute every sum above them.

        Parents are recomputed from their children (not shifted by a delta), so the root never
        drifts from the sum of the leaves. A leaf repeated in one call takes its last priority.
        """
        idx = self._leaf_indices(indices)
        p = np.asarray(priorities, dtype=np.float64)
        if not (np.isfinite(p).all() and (p >= 0).all()):
            raise ValueError(f"priorities must be finite and >= 0, got {priorities!r}")
        self._set(idx, p)

    def _set(self, idx, p, dedupe=True):
        """update() without the checks: idx valid leaf indices, p finite and >= 0.

        dedupe=False skips making the last of repeated indices win (a sort), for callers whose
        repeated indices carry equal priorities.
        """
        # Every call comes to the walk of Fig. 3 below in one of two forms that the same lines
        # handle: one leaf as a Python int (every add; an int walks faster than an array of
        # one), or a batch of distinct leaves with a priority each.
        if idx.ndim == 0:
            idx = int(idx)
        else:
            p = np.broadcast_to(np.asarray(p, dtype=np.float64), idx.shape)  # (B,)
            if dedupe:  # a repeated leaf takes its last priority:
                idx, first = np.unique(idx[::-1], return_index=True)  # first of the reversed
                p = p[::-1][first]
        tree, left, right = self.nodes, self._left, self._right
        # EXERCISE 1: sum tree update, leaf to root (paper section II-B, Fig. 3)
        nodes = idx + self.size  # (B,) the leaves' node numbers (or one int)
        tree[nodes] = p
        # Walk up level by level, recomputing each parent from its two children (siblings
        # share a parent; writing the same sum twice is harmless).
        for _ in range(self.depth):
            nodes //= 2  # the parents
            tree[nodes] = left[nodes] + right[nodes]  # parent = left child + right child
        # END EXERCISE

    def find(self, values):
        """Leaf i with prefix(i) <= v < prefix(i) + leaf_i for each value v (scalar or array).

        Values are clipped to [0, total] (NaN is an error), then each walks down from the root
        (_descend): left if v < the left sum, else subtract the left sum and go right.
        The result is never a leaf of 0: a value that lands on the upper edge of a stretch of zero
        priorities (the total itself, after rounding) is walked again from the root, this time
        never entering a subtree whose sum is 0.
        """
        if not self.nodes[1] > 0:
            raise ValueError("cannot sample from a sum tree whose total priority is 0")
        v = np.clip(np.asarray(values, dtype=np.float64), 0.0, self.nodes[1])
        if np.isnan(v).any():
            raise ValueError("values to find must be numbers, not NaN")
        leaf = self._descend(v)
        empty = self.nodes[self.size + leaf] == 0
        if empty.any():  # rare: only on an edge, so the careful walk costs nothing on average
            leaf[empty] = self._descend(v[empty], skip_empty=True)
        return leaf if leaf.ndim else leaf[()]

    def _descend(self, v, skip_empty=False):
        """Walk from the root down to a leaf for each v, all at once, level by level (Fig. 3).

        v: (B,) or () values in [0, total]. At each node: left if v < the left sum, else subtract
        the left sum and go right (unless skip_empty and the right sum is 0). Returns the leaf
        numbers, of v's shape.
        """
        # EXERCISE 2: sum tree find, root to leaf (paper section II-B, Fig. 3)
        left, right = self._left, self._right
        node = np.ones(v.shape, dtype=np.int64)  # every walk starts at the root, node 1
        for _ in range(self.depth):
            left_sum = left[node]  # sum of the left subtree of each node
            go_right = v >= left_sum
            if skip_empty:
                go_right &= right[node] > 0
            v = v - left_sum * go_right  # subtract the left sum where we go right
            node = 2 * node + go_right  # the left child, or the right one
        return np.asarray(node - self.size)  # leaf numbers (a 0-d input stays a 0-d array)
        # END EXERCISE


class ReplayBuffer:
    """Uniform experience replay (Mnih et al. 2015): a circular memory D of transitions.

    Arrays are preallocated; the oldest transition is overwritten once `capacity` are stored.
    """

    def __init__(self, capacity, obs_dim, rng=None, dtype=np.float64):
        if not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.dtype = np.dtype(dtype)  # of observations, rewards, done flags and weights
        self.obs = np.zeros((capacity, obs_dim), self.dtype)  # (capacity, obs_dim)
        self.action = np.zeros(capacity, dtype=np.int64)  # (capacity,)
        self.reward = np.zeros(capacity, self.dtype)  # (capacity,)
        self.next_obs = np.zeros((capacity, obs_dim), self.dtype)  # (capacity, obs_dim)
        self.done = np.zeros(capacity, self.dtype)  # (capacity,) 1.0 where the episode terminated
        self.position = 0  # where the next transition goes
        self.n_stored = 0

    def __len__(self):
        return self.n_stored

    def add(self, obs, action, reward, next_obs, done):
        """Store one transition e_t = (s_t, a_t, r_t, s_{t+1}, done); returns its index."""
        i = self.position
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.done[i] = float(done)
        self.position = (i + 1) % self.capacity
        self.n_stored = min(self.n_stored + 1, self.capacity)
        return i

    def _batch(self, indices):
        return {
            "obs": self.obs.take(indices, axis=0),  # (B, obs_dim)
            "action": self.action[indices],  # (B,)
            "reward": self.reward[indices],  # (B,)
            "next_obs": self.next_obs.take(indices, axis=0),  # (B, obs_dim)
            "done": self.done[indices],  # (B,)
        }

    def _check_sample(self, batch_size):
        if not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
        if self.n_stored == 0:
            raise ValueError("cannot sample from an empty replay memory")

    def sample(self, batch_size):
        """Uniform sample with replacement: (indices, batch, weights), weights all 1."""
        self._check_sample(batch_size)
        indices = self.rng.integers(0, self.n_stored, size=batch_size)  # (B,)
        return indices, self._batch(indices), np.ones(batch_size, self.dtype)

    def update_priorities(self, indices, td_errors):
        """Uniform replay has no priorities: nothing to do."""


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay on a sum tree (Schaul et al. 2016; paper Eqs. 5-6).

    Leaf j holds p_j^alpha with p_j = |delta_j| + priority_eps, so P(j) = leaf_j / total is
    Eq. (5); priority_eps keeps every transition sampleable after its TD error reaches 0.
    """

    def __init__(
        self,
        capacity,
        obs_dim,
        alpha=0.6,
        beta=0.4,
        beta_increment=0.001,
        priority_eps=0.01,
        rng=None,
        dtype=np.float64,
    ):
        super().__init__(capacity, obs_dim, rng, dtype)
        if alpha < 0 or not 0 <= beta <= 1 or beta_increment < 0 or priority_eps <= 0:
            raise ValueError(
                "need alpha >= 0, 0 <= beta <= 1, beta_increment >= 0 and priority_eps > 0, got "
                f"alpha={alpha}, beta={beta}, beta_increment={beta_increment}, "
                f"priority_eps={priority_eps}"
            )
        self.alpha = alpha
        self.beta = beta
        self.beta_increment = beta_increment
        self.priority_eps = priority_eps
        self.tree = SumTree(capacity)
        self.max_priority = 1.0  # the largest leaf value p^alpha so far; new transitions get it

    def add(self, obs, action, reward, next_obs, done):
        """Store a transition with the largest priority seen so far: replayed at least once."""
        i = super().add(obs, action, reward, next_obs, done)
        self.tree._set(np.asarray(i), self.max_priority)  # valid by construction: no checks
        return i

    def sample(self, batch_size):
        """Stratified proportional sample: one draw in each of B equal segments of [0, total).

        weights: (B,) importance-sampling weights, Eq. (6), normalised so that max w = 1. beta
        is used, then grows by beta_increment (annealed to 1, Schaul et al. 2016 section 3.4).
        """
        self._check_sample(batch_size)
        total = self.tree.total
        segment = total / batch_size
        values = self.rng.random(batch_size)  # (B,) one uniform draw per segment ...
        values += np.arange(batch_size)  # ... shifted into segment j ...
        values *= segment  # ... and scaled to [j * segment, (j + 1) * segment)
        indices = self.tree.find(values)  # (B,)
        # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
        priority = self.tree.nodes[self.tree.size + indices]  # (B,) p_j^alpha, from the leaves
        P = priority / total  # Eq. (5): P(j) = p_j^alpha / sum_i p_i^alpha
        w = (self.n_stored * P) ** -self.beta  # Eq. (6): w_j = (N * P(j))^-beta ...
        w /= w.max()  # ... / max_i w_i, over the batch
        # END EXERCISE
        self.beta = min(1.0, self.beta + self.beta_increment)
        return indices, self._batch(indices), w.astype(self.dtype, copy=False)

    def update_priorities(self, indices, td_errors):
        """New priorities from a learning step's TD errors: leaf j <- (|delta_j| + priority_eps)^alpha."""
        delta = np.asarray(td_errors, dtype=np.float64)
        if not np.isfinite(delta).all():
            raise ValueError("TD errors must be finite to become priorities")
        # EXERCISE 3: priorities and importance-sampling weights (paper section II-B, Eqs. 5-6)
        p = (np.abs(delta) + self.priority_eps) ** self.alpha  # p_j^alpha, p_j <- |delta_j| (II-C)
        # END EXERCISE
        # p is finite and > 0 by construction; a transition sampled twice has one TD error.
        self.tree._set(self.tree._leaf_indices(indices), p, dedupe=False)
        self.max_priority = max(self.max_priority, float(p.max(initial=0.0)))
