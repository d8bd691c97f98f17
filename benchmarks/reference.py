"""The per-sample sum tree and prioritized memory of most PER tutorials: the benchmark's reference.

benchmarks/speed.py times our batched SumTree and PrioritizedReplayBuffer against these; a test
(tests/test_benchmark.py) checks that both compute the same leaves, or the ratio would be void.

    ref = ReferenceSumTree(1024); ref.update(3, 0.5); leaf = ref.find(0.25)
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from sumtree import PrioritizedReplayBuffer


class ReferenceSumTree:
    """The sum tree of most PER tutorials: a Python loop per sample and per level.

    Heap layout with the root at 0 and children 2k+1, 2k+2; an update propagates the change
    up one node at a time, a find descends one value at a time. Same answers as SumTree.
    """

    def __init__(self, capacity):
        self.capacity = capacity
        self.tree = np.zeros(2 * capacity - 1)

    def update(self, index, priority):
        node = index + self.capacity - 1
        change = priority - self.tree[node]
        self.tree[node] = priority
        while node != 0:
            node = (node - 1) // 2
            self.tree[node] += change

    def find(self, value):
        node = 0
        while True:
            left = 2 * node + 1
            if left >= len(self.tree):
                return node - (self.capacity - 1)
            if value < self.tree[left]:
                node = left
            else:
                value -= self.tree[left]
                node = left + 1


class ReferencePrioritizedBuffer(PrioritizedReplayBuffer):
    """The prioritized memory of most PER tutorials, on ReferenceSumTree.

    As in the widely copied tutorial code (e.g. MorvanZhou's and rlcode's): sample() loops over
    the batch, drawing one value per segment, descending the tree for it, computing its weight
    and copying its transition; update_priorities() loops over the batch, propagating one
    change at a time. The weights are normalised by the batch maximum, as ours, so both
    memories return the same kind of batch.
    """

    def __init__(self, capacity, obs_dim, **kwargs):
        super().__init__(capacity, obs_dim, **kwargs)
        self.ref = ReferenceSumTree(capacity)

    def add(self, obs, action, reward, next_obs, done):
        i = super().add(obs, action, reward, next_obs, done)
        self.ref.update(i, self.max_priority)
        return i

    def sample(self, batch_size):
        total = self.ref.tree[0]
        segment = total / batch_size
        indices = np.empty(batch_size, dtype=np.int64)
        w = np.empty(batch_size)
        fields = {
            "obs": self.obs,
            "action": self.action,
            "reward": self.reward,
            "next_obs": self.next_obs,
            "done": self.done,
        }
        batch = {k: np.empty((batch_size, *a.shape[1:]), a.dtype) for k, a in fields.items()}
        for j in range(batch_size):
            v = self.rng.uniform(segment * j, segment * (j + 1))
            i = self.ref.find(v)
            prob = self.ref.tree[i + self.capacity - 1] / total
            w[j] = np.power(self.n_stored * prob, -self.beta)
            indices[j] = i
            for key, array in fields.items():
                batch[key][j] = array[i]
        w /= w.max()
        self.beta = min(1.0, self.beta + self.beta_increment)
        return indices, batch, w

    def update_priorities(self, indices, td_errors):
        p = np.power(np.abs(td_errors) + self.priority_eps, self.alpha)
        for i, pi in zip(indices, p):
            self.ref.update(int(i), float(pi))
        self.max_priority = max(self.max_priority, float(np.max(p)))
