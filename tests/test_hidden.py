"""The teacher's hidden tests: `exercises.py grade` runs them, a student copy never holds them.

A sum tree earns its place by touching O(log N) nodes per leaf: an update that rebuilds every
parent, or a find that searches the cumulative sum of the leaves, gives the right numbers and
passes every test a student has, yet costs O(N). These tests count the tree's nodes that an
update or a find reads and writes, in a small and a large tree: counting is deterministic,
where timing two sizes would depend on the machine. A tree copied into a plain array first
(np.array(tree.nodes)) is not seen by the counting, so a timing of two sizes far apart, each
the best of several runs, backs it up with a wide margin (a walk grows 2.5 times from depth 8
to 20; reading every leaf, a thousand times). They also run more golden cases, drawn
with another seed than the copy's (tests/golden_hidden/, `python tests/golden.py --hidden`).
"""

import time

import numpy as np
import pytest

import golden
from standins import tree_with
from sumtree import SumTree

B = 8  # leaves updated, or values found, at once
SMALL, LARGE = 2**8, 2**16  # capacities: depth 8 and 16


class Counted(np.ndarray):
    """The tree's nodes, counting every element read or written through them: by indexing, by
    NumPy's ufuncs (+, >=, sum, cumsum) and functions (np.cumsum, np.searchsorted). A slice
    is a view and costs nothing until it is read."""

    touched = None  # a one-element list shared by the array and its views

    def __array_finalize__(self, obj):
        self.touched = getattr(obj, "touched", None)

    def _count(self, n):
        if self.touched is not None:
            self.touched[0] += int(n)

    def __getitem__(self, key):
        out = super().__getitem__(key)
        if _is_view(key):
            return out
        self._count(getattr(out, "size", 1))  # not np.size: it would count the whole array
        return np.asarray(out) if isinstance(out, np.ndarray) else out

    def __setitem__(self, key, value):
        self._count(getattr(np.ndarray.__getitem__(self, key), "size", 1))
        np.ndarray.__setitem__(self, key, value)

    def __array_ufunc__(self, ufunc, method, *inputs, out=None, **kwargs):
        if method == "at":  # np.add.at(tree, nodes, x): the nodes indexed, not the tree
            self._count(2 * getattr(np.asarray(inputs[1]), "size", 1))
            inputs = (np.asarray(inputs[0]), *inputs[1:])
        else:
            for x in inputs:
                if isinstance(x, Counted):
                    x._count(x.size)
            inputs = tuple(np.asarray(x) if isinstance(x, Counted) else x for x in inputs)
        if out is not None:
            for o in out:
                if isinstance(o, Counted):
                    o._count(o.size)
            kwargs["out"] = tuple(np.asarray(o) if isinstance(o, Counted) else o for o in out)
        return getattr(ufunc, method)(*inputs, **kwargs)

    def __array_function__(self, func, types, args, kwargs):
        return func(*_plain(args), **_plain(kwargs))

    def copy(self, *args, **kwargs):
        self._count(self.size)
        return np.asarray(self).copy(*args, **kwargs)

    def astype(self, *args, **kwargs):
        self._count(self.size)
        return np.asarray(self).astype(*args, **kwargs)

    def tolist(self):
        self._count(self.size)
        return np.asarray(self).tolist()

    def __iter__(self):
        self._count(self.size)
        return iter(np.asarray(self))


def _is_view(key):
    keys = key if isinstance(key, tuple) else (key,)
    return all(isinstance(k, slice) or k is Ellipsis or k is None for k in keys)


def _plain(x):
    """x with every Counted array in it counted whole and made a plain array."""
    if isinstance(x, Counted):
        x._count(x.size)
        return np.asarray(x)
    if isinstance(x, (list, tuple)):
        return type(x)(_plain(y) for y in x)
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    return x


def counting(tree):
    """tree with its nodes (and the two views of the children) replaced by counted ones:
    returns the counter, a one-element list."""
    touched = [0]
    nodes = tree.nodes.view(Counted)
    nodes.touched = touched
    tree.nodes = nodes
    tree._left, tree._right = nodes[0::2], nodes[1::2]
    return touched


def touched_by(capacity, action, seed=0):
    """How many nodes `action(tree, rng)` touches in a full tree of `capacity`."""
    rng = np.random.default_rng(seed)
    tree = tree_with(rng.random(capacity) + 0.1)
    touched = counting(tree)
    action(tree, rng)
    return touched[0], tree.depth


def assert_logarithmic(action, what):
    small, d_small = touched_by(SMALL, action)
    large, d_large = touched_by(LARGE, action)
    budget = 12 * d_large * B + 64  # a walk: a few reads and writes per level and leaf
    assert large <= budget and large <= 4 * max(small, 1), (
        f"{what} touched {large} nodes of a tree of depth {d_large} ({LARGE} leaves) and "
        f"{small} of one of depth {d_small} ({SMALL} leaves): a walk between the leaves and the "
        f"root touches a few nodes per level and leaf, at most {budget} here, and twice the "
        "depth should cost about twice as much, not a whole tree more"
    )


@pytest.mark.ex1
def test_ex1_a_batch_update_touches_a_few_nodes_per_level():
    def update(tree, rng):
        tree.update(rng.choice(tree.capacity, B, replace=False), rng.random(B))

    assert_logarithmic(update, f"updating {B} leaves at once")


@pytest.mark.ex1
def test_ex1_one_update_touches_a_few_nodes_per_level():
    def update(tree, rng):
        for i in rng.choice(tree.capacity, B, replace=False):
            tree.update(int(i), float(rng.random()))

    assert_logarithmic(update, f"updating {B} leaves one at a time")


@pytest.mark.ex1
def test_ex1_the_sums_stay_right_after_counted_updates():
    """The counting must not change the result: the same updates on a plain tree agree."""
    rng = np.random.default_rng(3)
    p = rng.random(300)
    plain, counted = tree_with(p), tree_with(p)
    counting(counted)
    idx, new = rng.choice(300, 40, replace=False), rng.random(40)
    plain.update(idx, new)
    counted.update(idx, new)
    assert np.allclose(np.asarray(counted.nodes), plain.nodes), "the counted tree's sums differ"


@pytest.mark.ex2
def test_ex2_a_batch_find_touches_a_few_nodes_per_level():
    def find(tree, rng):
        tree.find(rng.random(B) * tree.total)

    assert_logarithmic(find, f"finding {B} values at once")


@pytest.mark.ex2
def test_ex2_one_find_touches_a_few_nodes_per_level():
    def find(tree, rng):
        for _ in range(B):
            tree.find(float(rng.random() * tree.total))

    assert_logarithmic(find, f"finding {B} values one at a time")


@pytest.mark.parametrize(
    "n",
    [pytest.param(n, marks=getattr(pytest.mark, f"ex{n}"), id=f"ex{n}")
     for n in golden.HIDDEN_EXERCISES],
)  # fmt: skip
def test_more_golden_cases(n):
    """The teacher's own golden cases of exercise n, drawn with another seed."""
    mismatch = golden.first_mismatch(n, golden.HIDDEN)
    assert not mismatch, mismatch


def full_tree(capacity, rng):
    """A SumTree of `capacity` random priorities, its sums set here level by level."""
    tree = SumTree(capacity)
    tree.nodes[tree.size : tree.size + capacity] = rng.random(capacity) + 0.1
    lo = tree.size
    while lo > 1:
        tree.nodes[lo // 2 : lo] = tree.nodes[lo : 2 * lo : 2] + tree.nodes[lo + 1 : 2 * lo : 2]
        lo //= 2
    return tree


def best_time(capacity, action, repeats=7):
    """The shortest of `repeats` runs of action(tree, rng) on a full tree of `capacity`."""
    rng = np.random.default_rng(0)
    tree, best = full_tree(capacity, rng), float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        action(tree, rng)
        best = min(best, time.perf_counter() - start)
    return best


def assert_time_grows_slowly(action, what):
    small, large = best_time(2**8, action), best_time(2**20, action)
    assert large < 10 * small + 1e-4, (
        f"{what} took {large * 1e3:.2f} ms in a tree of 2^20 leaves and {small * 1e3:.3f} ms in "
        "one of 2^8 (the best of 7 runs each): a walk of depth 20 instead of 8 should take "
        "about 2.5 times as long, not the time of reading every leaf"
    )


@pytest.mark.ex1
def test_ex1_an_update_takes_about_as_long_in_a_tree_4096_times_larger():
    assert_time_grows_slowly(
        lambda t, r: t.update(r.choice(t.capacity, B, replace=False), r.random(B)),
        f"updating {B} leaves",
    )


@pytest.mark.ex2
def test_ex2_a_find_takes_about_as_long_in_a_tree_4096_times_larger():
    assert_time_grows_slowly(lambda t, r: t.find(r.random(B) * t.total), f"finding {B} values")


def test_the_counting_catches_a_tree_that_is_read_whole():
    """The counter itself: a search over the cumulative sum reads every leaf."""
    tree = tree_with(np.ones(SMALL))
    touched = counting(tree)
    np.searchsorted(np.cumsum(tree.nodes[tree.size :]), [3.5])
    assert touched[0] >= SMALL, f"the cumulative sum of {SMALL} leaves counted {touched[0]}"
    touched[0] = 0
    SumTree.find(tree, 3.5)
    assert 0 < touched[0] <= 4 * tree.depth + 8, f"one find counted {touched[0]}"


@pytest.mark.slow
def test_the_hidden_golden_data_is_what_the_solution_gives():
    """tests/golden_hidden/ holds at least 20 cases per exercise, and the solution run on their
    stored inputs gives their stored outputs to 1e-12 (else: python tests/golden.py --hidden)."""
    for n in golden.HIDDEN_EXERCISES:
        mismatch = golden.regenerated(n, golden.HIDDEN)
        assert not mismatch, f"{mismatch} --hidden" if mismatch.endswith("golden.py") else mismatch
