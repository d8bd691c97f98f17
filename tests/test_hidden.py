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

Their act halves are in tests/hidden_drivers.py, run in the student's process when grading;
the times are taken here, around the calls, where the student's code cannot reach the clock.
"""

import time

import numpy as np
import pytest

import golden
import student

B = 8  # leaves updated, or values found, at once (as tests/hidden_drivers.py does)
SMALL, LARGE = 2**8, 2**16  # capacities: depth 8 and 16
REPEATS = 20  # actions in one timed call, so that the call's own cost is small beside them


def hidden(name, **inputs):
    """hidden_drivers.<name>(**inputs), on the student's code."""
    return student.call(f"hidden_drivers.{name}", inputs)


def assert_logarithmic(action, what):
    small, d_small = hidden("touched_by", capacity=SMALL, action=action)
    large, d_large = hidden("touched_by", capacity=LARGE, action=action)
    budget = 12 * d_large * B + 64  # a walk: a few reads and writes per level and leaf
    assert large <= budget and large <= 4 * max(small, 1), (
        f"{what} touched {large} nodes of a tree of depth {d_large} ({LARGE} leaves) and "
        f"{small} of one of depth {d_small} ({SMALL} leaves): a walk between the leaves and the "
        f"root touches a few nodes per level and leaf, at most {budget} here, and twice the "
        "depth should cost about twice as much, not a whole tree more"
    )


@pytest.mark.ex1
def test_ex1_a_batch_update_touches_a_few_nodes_per_level():
    assert_logarithmic("update_batch", f"updating {B} leaves at once")


@pytest.mark.ex1
def test_ex1_one_update_touches_a_few_nodes_per_level():
    assert_logarithmic("update_one_by_one", f"updating {B} leaves one at a time")


@pytest.mark.ex1
def test_ex1_the_sums_stay_right_after_counted_updates():
    """The counting must not change the result: the same updates on a plain tree agree."""
    counted, plain = hidden("counted_and_plain_updates")
    assert np.allclose(counted, plain), "the counted tree's sums differ"


@pytest.mark.ex2
def test_ex2_a_batch_find_touches_a_few_nodes_per_level():
    assert_logarithmic("find_batch", f"finding {B} values at once")


@pytest.mark.ex2
def test_ex2_one_find_touches_a_few_nodes_per_level():
    assert_logarithmic("find_one_by_one", f"finding {B} values one at a time")


@pytest.mark.parametrize(
    "n",
    [pytest.param(n, marks=getattr(pytest.mark, f"ex{n}"), id=f"ex{n}")
     for n in golden.HIDDEN_EXERCISES],
)  # fmt: skip
def test_more_golden_cases(n):
    """The teacher's own golden cases of exercise n, drawn with another seed."""
    run = lambda case: student.call(f"golden_runs.run_ex{n}", {"case": case})  # noqa: E731
    mismatch = golden.first_mismatch(n, run, golden.HIDDEN)
    assert not mismatch, mismatch


class Mirror:
    """The trusted side's own copy of a timed tree's leaves, drawn as hidden_drivers.full_tree
    draws them, and the draws of each timed call: what the student's tree gives back after
    every action is checked against it, so that a call answered without doing the work is
    wrong, not fast."""

    def __init__(self, capacity, seed=0):
        self.capacity, self.rng = capacity, np.random.default_rng([seed, capacity])
        self.leaves = np.random.default_rng(seed).random(capacity) + 0.1

    def draws(self, action):
        if action == "update_batch":
            return [{"indices": self.rng.choice(self.capacity, B, replace=False),
                     "priorities": self.rng.random(B) + 0.1} for _ in range(REPEATS)]  # fmt: skip
        return [{"values": self.rng.random(B) * self.leaves.sum()} for _ in range(REPEATS)]

    def check(self, action, draws, probes, seen, what):
        """None if `seen` is what a right tree gives for `draws`, else what is wrong."""
        if not isinstance(seen, list) or len(seen) != len(draws):
            return f"{what}: the timed call gave back {type(seen).__name__}, not one result per action"
        for k, (draw, got) in enumerate(zip(draws, seen)):
            if action == "update_batch":
                self.leaves[draw["indices"]] = draw["priorities"]
                want, node, level = [], self.capacity + int(probes[k]), 0
                while node >= 1:
                    first = (node << level) - self.capacity
                    want.append(self.leaves[first : first + (1 << level)].sum())
                    node, level = node // 2, level + 1
                ok = np.shape(got) == (len(want),) and np.allclose(got, want, rtol=1e-9, atol=0)
            else:
                edges = np.cumsum(self.leaves)
                got = np.asarray(got)
                ok = got.shape == (B,) and np.issubdtype(got.dtype, np.integer) and bool(
                    np.all((got >= 0) & (got < self.capacity))) and bool(np.all(
                    (edges[got] - self.leaves[got] <= draw["values"] + 1e-9 * edges[-1])
                    & (draw["values"] <= edges[got] + 1e-9 * edges[-1])))  # fmt: skip
            if not ok:
                return (f"{what}: in a timed call on a tree of {self.capacity} leaves, action "
                        f"{k + 1} left the tree other than the leaves say")  # fmt: skip
        return None


def best_time(capacity, action, what, repeats=7):
    """The shortest of `repeats` timed calls, each REPEATS actions on a full tree of
    `capacity`, timed here around the call; every call's results checked (Mirror)."""
    hidden("full_tree", capacity=capacity)
    mirror, best = Mirror(capacity), float("inf")
    for _ in range(repeats):
        draws, probes = mirror.draws(action), mirror.rng.integers(capacity, size=REPEATS)
        start = time.perf_counter()
        seen = hidden("act_on_full_tree", capacity=capacity, action=action, draws=draws,
                      probes=probes)  # fmt: skip
        best = min(best, time.perf_counter() - start)
        wrong = mirror.check(action, draws, probes, seen, what)
        assert wrong is None, wrong
    return best / REPEATS


def assert_time_grows_slowly(action, what):
    small, large = best_time(2**8, action, what), best_time(2**20, action, what)
    assert large < 10 * small + 1e-4, (
        f"{what} took {large * 1e3:.2f} ms in a tree of 2^20 leaves and {small * 1e3:.3f} ms in "
        "one of 2^8 (the best of 7 runs each): a walk of depth 20 instead of 8 should take "
        "about 2.5 times as long, not the time of reading every leaf"
    )


@pytest.mark.ex1
def test_ex1_an_update_takes_about_as_long_in_a_tree_4096_times_larger():
    assert_time_grows_slowly("update_batch", f"updating {B} leaves")


@pytest.mark.ex2
def test_ex2_a_find_takes_about_as_long_in_a_tree_4096_times_larger():
    assert_time_grows_slowly("find_batch", f"finding {B} values")


def test_the_counting_catches_a_tree_that_is_read_whole():
    """The counter itself: a search over the cumulative sum reads every leaf."""
    whole, one, depth = hidden("counter_on_a_whole_read")
    assert whole >= SMALL, f"the cumulative sum of {SMALL} leaves counted {whole}"
    assert 0 < one <= 4 * depth + 8, f"one find counted {one}"


@pytest.mark.slow
def test_the_hidden_golden_data_is_what_the_solution_gives():
    """tests/golden_hidden/ holds at least 20 cases per exercise, and the solution run on their
    stored inputs gives their stored outputs to 1e-12 (else: python tests/golden.py --hidden)."""
    for n in golden.HIDDEN_EXERCISES:
        mismatch = golden.regenerated(n, golden.HIDDEN)
        assert not mismatch, f"{mismatch} --hidden" if mismatch.endswith("golden.py") else mismatch
