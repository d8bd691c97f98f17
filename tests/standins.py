"""Stand-ins for the lab's tests: simple versions of the pieces an exercise needs but does not
write, so that each exercise is graded on its own code only (tests/test_exercises.py,
tests/golden.py)."""

import math

import numpy as np

from sumtree import SumTree


def tree_with(priorities):
    """A SumTree whose leaves and inner sums are set here (not by SumTree.update)."""
    p = np.asarray(priorities, dtype=float)
    tree = SumTree(len(p))
    tree.nodes[tree.size : tree.size + len(p)] = p
    for node in range(tree.size - 1, 0, -1):
        tree.nodes[node] = tree.nodes[2 * node] + tree.nodes[2 * node + 1]
    return tree


class StandInTree:
    """A sum tree that is only a list of leaves (O(N) per call), for the exercise 3 tests.

    Its layout is SumTree's: `size` leaf slots, the smallest power of two >= capacity, with leaf
    i at nodes[size + i] and the slots past `capacity` left at 0.
    """

    def __init__(self, capacity):
        self.capacity = capacity
        self.size = 1 << math.ceil(math.log2(capacity)) if capacity > 1 else 1
        self.nodes = np.zeros(2 * self.size)  # only the leaves are kept; inner nodes stay 0

    @property
    def total(self):
        return float(self.nodes[self.size :].sum())

    def update(self, indices, priorities):
        self.nodes[self.size + np.asarray(indices)] = priorities

    def _set(self, idx, p, dedupe=True):
        self.update(idx, p)

    def _leaf_indices(self, indices):
        return np.asarray(indices)

    def get(self, indices):
        return self.nodes[self.size + np.asarray(indices)]

    def find(self, values):
        return np.searchsorted(np.cumsum(self.nodes[self.size :]), values, side="right")


class Traffic:
    """A stand-in for a Sea with what Sea.settle reads, built by hand from the vessels' tracks,
    so that exercise 10 needs neither exercise 9 nor the sea's own set-up.

    tracks: one list of cells per vessel, its cell at phase 0, 1, ...; the sea's period is the
    least common multiple of their lengths, and a vessel's cell at phase k is track[k % len].
    """

    def __init__(self, tracks, goal):
        self.period = math.lcm(*(len(t) for t in tracks))
        self.goal = tuple(goal)
        cells = [[tuple(t[k % len(t)]) for k in range(self.period)] for t in tracks]
        self.occupied = [{c[k] for c in cells} for k in range(self.period)]  # phase -> cells
        self.came_from = [{c[k]: c[k - 1] for c in cells} for k in range(self.period)]

    def settle(self, u0, u1, phase, reward=0.0, via=None):
        from beyond.sea import Sea

        return tuple(Sea.settle(self, u0, u1, phase, reward, via))


def ferry():
    """One vessel on row 1 of a 3 x 5 sea going (1,1) -> (1,2) -> (1,3) -> (1,2) -> (1,1) ...
    (phases 0-3), and G at (2,4)."""
    return Traffic([[(1, 1), (1, 2), (1, 3), (1, 2)]], goal=(2, 4))
