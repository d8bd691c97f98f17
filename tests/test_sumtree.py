"""The sum tree and the replay memories (paper section II-B, Eqs. 5-6).

Hand-checkable cases first, then each bug known from public sum-tree code, then seeded sampling
statistics against P(j) = p_j / sum_i p_i with tolerances of several standard errors.
"""

import numpy as np
import pytest

from sumtree import PrioritizedReplayBuffer, ReplayBuffer, SumTree


def filled_tree(priorities):
    tree = SumTree(len(priorities))
    tree.update(np.arange(len(priorities)), priorities)
    return tree


def test_total_and_where_values_land():
    """Priorities [1, 2, 3, 4]: total 10; intervals [0,1) [1,3) [3,6) [6,10)."""
    tree = filled_tree([1.0, 2.0, 3.0, 4.0])
    assert tree.total == 10.0
    values = [0.0, 0.999, 1.0, 2.5, 3.0, 5.999, 6.0, 9.999]
    np.testing.assert_array_equal(tree.find(values), [0, 0, 1, 1, 2, 2, 3, 3])
    assert tree.find(4.5) == 2, "a scalar value gives a scalar index"


def test_get_scalar_and_array():
    tree = filled_tree([1.0, 2.0, 3.0, 4.0])
    assert tree.get(2) == 3.0
    np.testing.assert_array_equal(tree.get(np.array([3, 0])), [4.0, 1.0])


def test_value_on_the_total_never_returns_an_empty_leaf():
    """Capacity 5 pads to 8 leaves; v = total (or beyond, after rounding) must not land on a 0 leaf."""
    tree = SumTree(5)
    tree.update(np.array([0, 1, 2]), [0.1, 0.2, 0.3])
    for v in [tree.total, np.nextafter(tree.total, np.inf), tree.total * (1 + 1e-12), 1e9]:
        leaf = tree.find(v)
        assert tree.get(leaf) > 0, f"find({v!r}) returned leaf {leaf} with priority 0"
        assert leaf == 2


def test_zero_priority_leaves_are_never_returned():
    tree = SumTree(7)
    tree.update(np.arange(7), [0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0])
    values = np.linspace(0, tree.total, 1001)
    leaves = tree.find(values)
    assert set(leaves.tolist()) == {
        1,
        4,
    }, f"found leaves {sorted(set(leaves.tolist()))}, only 1 and 4 have priority"


def test_unfilled_leaves_are_never_returned():
    tree = SumTree(10)
    tree.update(np.array([0, 1, 2]), [1.0, 1.0, 1.0])
    leaves = tree.find(np.random.default_rng(0).uniform(0, tree.total * 1.01, 5000))
    assert leaves.max() <= 2


def test_total_does_not_drift_after_many_updates():
    rng = np.random.default_rng(0)
    tree = SumTree(1000)
    for _ in range(5000):
        idx = rng.integers(0, 1000, size=64)
        tree.update(idx, rng.exponential(size=64) * rng.choice([1e-6, 1.0, 1e6]))
    leaves = tree.get(np.arange(1000))
    assert (
        abs(tree.total - leaves.sum()) <= 1e-9 * leaves.sum()
    ), "root drifted from the sum of the leaves"
    # every inner node equals the sum of its children
    inner = np.arange(1, tree.size)
    np.testing.assert_allclose(
        tree.nodes[inner], tree.nodes[2 * inner] + tree.nodes[2 * inner + 1], rtol=1e-12
    )


def test_duplicate_indices_in_one_update():
    """Leaf 1 updated twice in one call takes the last value, and the total counts it once."""
    tree = filled_tree([1.0, 1.0, 1.0, 1.0])
    tree.update(np.array([1, 1, 3]), [5.0, 7.0, 2.0])
    np.testing.assert_array_equal(tree.get(np.arange(4)), [1.0, 7.0, 1.0, 2.0])
    assert tree.total == 11.0


# around 2^JUMP_LEVELS = 512 too: trees shallower than the jump, as deep, and one level deeper
@pytest.mark.parametrize("capacity", [1, 2, 3, 5, 6, 7, 100, 511, 512, 513, 1025, 3000])
def test_any_capacity_including_non_powers_of_two(capacity):
    p = np.arange(1, capacity + 1, dtype=float)
    tree = filled_tree(p)
    assert tree.total == pytest.approx(p.sum())
    inner = np.arange(1, tree.size)
    np.testing.assert_array_equal(
        tree.nodes[inner], tree.nodes[2 * inner] + tree.nodes[2 * inner + 1]
    )
    prefix = np.concatenate([[0.0], np.cumsum(p)[:-1]])
    # the start and the middle of every leaf's interval land on that leaf
    np.testing.assert_array_equal(tree.find(prefix), np.arange(capacity))
    np.testing.assert_array_equal(tree.find(prefix + p / 2), np.arange(capacity))


def test_bad_priorities_and_indices_are_rejected():
    tree = SumTree(4)
    with pytest.raises(ValueError, match="priorities"):
        tree.update(0, np.nan)
    with pytest.raises(ValueError, match="priorities"):
        tree.update(0, -1.0)
    with pytest.raises(IndexError):
        tree.update(4, 1.0)
    with pytest.raises(ValueError, match="total priority is 0"):
        tree.find(0.0)
    tree.update([0, 1], [1.0, 2.0])
    for value in (np.nan, [0.5, np.nan], None):  # NaN is not clipped to anywhere: an error
        with pytest.raises(ValueError, match="NaN"):
            tree.find(value)
    with pytest.raises(ValueError, match="capacity"):
        SumTree(0)


def test_sampling_frequencies_match_eq5():
    """Stratified sampling, 4000 batches of 64: frequency of j within 5 standard errors of P(j)."""
    rng = np.random.default_rng(42)
    buf = PrioritizedReplayBuffer(8, obs_dim=1, alpha=0.6, rng=rng)
    for i in range(8):
        buf.add([i], 0, 0.0, [i], False)
    delta = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 13.0])
    buf.update_priorities(np.arange(8), delta)
    p = (np.abs(delta) + 0.01) ** 0.6
    P = p / p.sum()  # Eq. (5)
    counts = np.zeros(8)
    n = 4000 * 64
    for _ in range(4000):
        idx, _, _ = buf.sample(64)
        counts += np.bincount(idx, minlength=8)
    freq = counts / n
    se = np.sqrt(P * (1 - P) / n)  # stratification only lowers the variance
    assert np.all(np.abs(freq - P) < 5 * se), f"mine {freq.round(4)} vs Eq. (5) {P.round(4)}"


def test_alpha_zero_is_uniform():
    buf = PrioritizedReplayBuffer(4, 1, alpha=0.0, rng=np.random.default_rng(0))
    for i in range(4):
        buf.add([i], 0, 0.0, [i], False)
    buf.update_priorities(np.arange(4), [0.0, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(buf.tree.get(np.arange(4)), 1.0)


def test_stratification_returns_every_index_once_for_equal_priorities():
    buf = PrioritizedReplayBuffer(16, 1, rng=np.random.default_rng(0))
    for i in range(16):
        buf.add([i], 0, 0.0, [i], False)
    idx, batch, w = buf.sample(16)
    np.testing.assert_array_equal(np.sort(idx), np.arange(16))
    np.testing.assert_array_equal(
        batch["obs"][:, 0], idx, err_msg="batch rows must belong to the indices"
    )
    np.testing.assert_allclose(w, 1.0)


def test_new_transitions_get_the_largest_priority_seen():
    buf = PrioritizedReplayBuffer(4, 1, alpha=1.0, priority_eps=0.01, rng=np.random.default_rng(0))
    buf.add([0], 0, 0.0, [0], False)
    assert buf.tree.get(0) == 1.0, "before any update a new transition gets priority 1"
    buf.update_priorities([0], [4.99])  # p = (4.99 + 0.01)^1 = 5
    buf.add([1], 0, 0.0, [1], False)
    assert buf.tree.get(1) == pytest.approx(5.0)
    buf.update_priorities([0], [0.0])
    buf.add([2], 0, 0.0, [2], False)
    assert buf.tree.get(2) == pytest.approx(5.0), "the maximum is the largest seen, not the current"


def test_importance_weights_eq6_by_hand():
    """Two transitions, p = [1, 3], N = 2, beta = 0.5: P = [1/4, 3/4],
    w = (N P)^-beta = [sqrt(2), sqrt(2/3)], divided by the max: [1, sqrt(1/3)]."""
    buf = PrioritizedReplayBuffer(
        2, 1, alpha=1.0, beta=0.5, beta_increment=0.0, priority_eps=1.0, rng=np.random.default_rng(0)
    )
    buf.add([0], 0, 0.0, [0], False)
    buf.add([1], 0, 0.0, [1], False)
    buf.update_priorities([0, 1], [0.0, 2.0])  # p = |delta| + 1 = [1, 3]
    idx, _, w = buf.sample(4)  # total 4, segments of 1: [0, 1) is leaf 0, the rest leaf 1
    np.testing.assert_array_equal(idx, [0, 1, 1, 1])
    np.testing.assert_allclose(w, [1.0, np.sqrt(1 / 3), np.sqrt(1 / 3), np.sqrt(1 / 3)])


def test_weights_finite_while_partly_full_and_beta_anneals():
    buf = PrioritizedReplayBuffer(
        1000, 2, beta=0.4, beta_increment=0.25, rng=np.random.default_rng(1)
    )
    for i in range(10):
        buf.add([i, i], 1, 0.0, [i, i], False)
    buf.update_priorities(np.arange(10), np.linspace(0, 3, 10))
    betas = []
    for _ in range(4):
        idx, _, w = buf.sample(32)
        assert idx.max() < 10, "sampled an unfilled slot"
        assert np.all(np.isfinite(w)) and np.all(w > 0) and w.max() == 1.0, f"bad weights {w}"
        betas.append(buf.beta)
    assert betas == pytest.approx(
        [0.65, 0.9, 1.0, 1.0]
    ), "beta grows per sample call and stops at 1"


def test_capacity_one_buffer():
    for buf in (
        ReplayBuffer(1, 2, rng=np.random.default_rng(0)),
        PrioritizedReplayBuffer(1, 2, rng=np.random.default_rng(0)),
    ):
        buf.add([1, 1], 0, 1.0, [2, 2], False)
        buf.add([3, 3], 2, -1.0, [4, 4], True)  # overwrites the first
        assert len(buf) == 1
        idx, batch, w = buf.sample(4)
        np.testing.assert_array_equal(idx, 0)
        np.testing.assert_array_equal(batch["action"], 2)
        np.testing.assert_array_equal(batch["done"], 1.0)
        np.testing.assert_allclose(w, 1.0)


def test_storage_is_circular():
    buf = ReplayBuffer(3, 1, rng=np.random.default_rng(0))
    for i in range(5):
        buf.add([i], i % 4, float(i), [i + 1], i == 4)
    assert len(buf) == 3
    np.testing.assert_array_equal(
        buf.obs[:, 0], [3, 4, 2], err_msg="the oldest transitions are overwritten first"
    )
    idx, batch, w = buf.sample(50)
    assert set(batch.keys()) == {"obs", "action", "reward", "next_obs", "done"}
    assert all(len(v) == 50 for v in batch.values())
    np.testing.assert_array_equal(batch["reward"], buf.reward[idx])
    np.testing.assert_array_equal(w, 1.0)


def test_sampling_an_empty_memory_is_an_error():
    for buf in (ReplayBuffer(4, 1), PrioritizedReplayBuffer(4, 1)):
        with pytest.raises(ValueError, match="empty"):
            buf.sample(2)


def test_find_and_update_match_a_brute_force_prefix_search_on_a_deep_tree():
    """Deeper than the jump over the top levels: random batch updates (some to 0), then every
    inner node is the sum of its children and find agrees with searchsorted over the leaves."""
    rng = np.random.default_rng(7)
    capacity = 2**12 + 37
    tree = SumTree(capacity)
    tree.update(np.arange(capacity), rng.random(capacity))
    for _ in range(50):
        idx = rng.integers(0, capacity, 64)
        p = rng.random(64) * (rng.random(64) > 0.2)  # about a fifth set to 0
        tree.update(idx, p)
    inner = np.arange(1, tree.size)
    np.testing.assert_allclose(
        tree.nodes[inner], tree.nodes[2 * inner] + tree.nodes[2 * inner + 1], rtol=1e-12
    )
    leaves = tree.get(np.arange(capacity))
    values = rng.random(5000) * tree.total
    expected = np.searchsorted(np.cumsum(leaves), values, side="right")
    found = tree.find(values)
    np.testing.assert_array_equal(found, expected)
    assert (leaves[found] > 0).all()
    assert tree.find(values[0]) == expected[0] and np.ndim(tree.find(values[0])) == 0
