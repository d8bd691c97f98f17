"""The act halves of the teacher's hidden tests (tests/test_hidden.py): a student copy never
holds them. Each runs the student's sum tree and returns plain data: how many of its nodes an
update or a find touched, or nothing but the time the trusted side measures around the call.

    touched, depth = touched_by(2**8, "batch_update")
"""

import numpy as np

from standins import tree_with
from sumtree import SumTree

B = 8  # leaves updated, or values found, at once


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


def update_batch(tree, rng):
    tree.update(rng.choice(tree.capacity, B, replace=False), rng.random(B))


def update_one_by_one(tree, rng):
    for i in rng.choice(tree.capacity, B, replace=False):
        tree.update(int(i), float(rng.random()))


def find_batch(tree, rng):
    tree.find(rng.random(B) * tree.total)


def find_one_by_one(tree, rng):
    for _ in range(B):
        tree.find(float(rng.random() * tree.total))


ACTIONS = {f.__name__: f for f in (update_batch, update_one_by_one, find_batch, find_one_by_one)}


def touched_by(capacity, action, seed=0):
    """How many nodes ACTIONS[action](tree, rng) touches in a full tree of `capacity`, and the
    tree's depth."""
    rng = np.random.default_rng(seed)
    tree = tree_with(rng.random(capacity) + 0.1)
    touched = counting(tree)
    ACTIONS[action](tree, rng)
    return touched[0], tree.depth


def counted_and_plain_updates():
    """The nodes of two trees of the same 300 priorities after the same 40 updates, one of them
    counted: the counting must not change the sums."""
    rng = np.random.default_rng(3)
    p = rng.random(300)
    plain, counted = tree_with(p), tree_with(p)
    counting(counted)
    idx, new = rng.choice(300, 40, replace=False), rng.random(40)
    plain.update(idx, new)
    counted.update(idx, new)
    return np.asarray(counted.nodes).copy(), plain.nodes.copy()


def counter_on_a_whole_read():
    """What the counter counts for a search over the cumulative sum of 2^8 leaves, and for
    one find of the solution's walk."""
    tree = tree_with(np.ones(2**8))
    touched = counting(tree)
    np.searchsorted(np.cumsum(tree.nodes[tree.size :]), [3.5])
    whole = touched[0]
    touched[0] = 0
    SumTree.find(tree, 3.5)
    return whole, touched[0], tree.depth


_kept = {}  # the full trees the timed calls work on, built once per capacity


def full_tree(capacity, seed=0):
    """Build (once) a SumTree of `capacity` priorities drawn with `seed` (the trusted side draws
    the same), its sums set level by level."""
    tree = SumTree(capacity)
    tree.nodes[tree.size : tree.size + capacity] = np.random.default_rng(seed).random(capacity) + 0.1
    lo = tree.size
    while lo > 1:
        tree.nodes[lo // 2 : lo] = tree.nodes[lo : 2 * lo : 2] + tree.nodes[lo + 1 : 2 * lo : 2]
        lo //= 2
    _kept[capacity] = tree


def act_on_full_tree(capacity, action, draws, probes):
    """On the full tree of `capacity`, each of `draws` in turn: an update of leaves `indices` to
    `priorities` (action "update_batch"), or a find of `values` ("find_batch"); after each,
    what the trusted side checks it by (it keeps the same leaves): for an update the nodes
    on the path from the leaf `probes[k]` to the root, leaf first; for a find the leaves found.
    The caller times the whole call."""
    tree, seen = _kept[capacity], []
    for k, draw in enumerate(draws):
        if action == "update_batch":
            tree.update(draw["indices"], draw["priorities"])
            node, path = tree.size + int(probes[k]), []
            while node >= 1:
                path.append(float(tree.nodes[node]))
                node //= 2
            seen.append(path)
        else:
            seen.append(np.asarray(tree.find(draw["values"])))
    return seen
