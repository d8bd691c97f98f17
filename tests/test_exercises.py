"""The lab's tests: one group per exercise (pytest -m exN), see EXERCISES.md.

Each test says in words what is expected. Each group uses only its own exercise's code: where a
piece needs another (the prioritized memory needs a sum tree), the test brings a simple
stand-in, so the exercises can be done in order without finishing all of them.

A test has two halves: its act half (tests/drivers.py, reached through student.run) calls the
student's code and returns what came out; the test compares. When the teacher grades, the act
halves run in the student's own process (tests/student.py), and this file imports none of the
student's code.
"""

import numpy as np
import pytest

import golden
import student
from golden import EXERCISES


def rel_error(a, b):
    """max |a - b| / max(|a| + |b|): below 1e-6 means the two agree (cs231n's check)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(1e-12, np.abs(a) + np.abs(b))))


def numeric_grad(f, x, h=1e-6):
    """Centred finite differences of the scalar f() with respect to the array x (in place)."""
    grad = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        old = x[i]
        x[i] = old + h
        up = f()
        x[i] = old - h
        down = f()
        x[i] = old
        grad[i] = (up - down) / (2 * h)
    return grad


def assert_gradients_match(analytic, f, hint):
    """analytic: {name: (gradient, the array it belongs to)}; f: the scalar whose gradient it is."""
    for name, (got, array) in analytic.items():
        assert (
            np.shape(got) == array.shape
        ), f"{name} must have the shape {array.shape}, got {np.shape(got)}"
        err = rel_error(got, numeric_grad(f, array))
        assert err < 1e-6, (
            f"{name} differs from the finite-difference gradient: relative error {err:.1e} "
            f"(should be below 1e-6). Hint: {hint}."
        )


# ------------------------------------------------------------------ exercise 1: tree update
@pytest.mark.ex1
def test_ex1_update_sets_leaves_and_every_sum_above():
    got = student.run("ex1_update_by_hand")
    nodes, total = got["nodes"][0], got["total"][0]
    assert nodes[4:8].tolist() == [1, 2, 3, 4], (
        f"the leaves of a tree of 4 are nodes[4:8] and should hold the priorities 1, 2, 3, 4; "
        f"they hold {nodes[4:8].tolist()}"
    )
    assert (nodes[2], nodes[3]) == (3, 7), (
        f"node 2 is the sum of leaves 0-1 (1 + 2 = 3), node 3 of leaves 2-3 (3 + 4 = 7); "
        f"got {nodes[2]} and {nodes[3]}"
    )
    assert total == 10, f"the root nodes[1] holds the sum of all priorities, 10; got {total}"
    nodes, total = got["nodes"][1], got["total"][1]
    assert (nodes[6], nodes[3], total) == (0.5, 4.5, 7.5), (
        "update(2, 0.5) with a scalar index: leaf 2 becomes 0.5, its parent 0.5 + 4 = 4.5 and "
        f"the root 7.5; got leaf {nodes[6]}, parent {nodes[3]}, root {total}"
    )


@pytest.mark.ex1
def test_ex1_deep_tree_stays_consistent_after_batch_updates():
    tree = student.run("ex1_deep_tree")  # 3000 leaves: 4096 leaf slots, the last 1096 stay 0
    nodes = tree["nodes"]
    inner = np.arange(1, tree["size"])
    bad = np.flatnonzero(~np.isclose(nodes[inner], nodes[2 * inner] + nodes[2 * inner + 1]))
    assert bad.size == 0, (
        f"after batch updates every inner node k must equal nodes[2k] + nodes[2k+1]; "
        f"{bad.size} do not, e.g. node {inner[bad[0]] if bad.size else ''}"
    )
    leaves = nodes[tree["size"] : tree["size"] + 3000]
    assert np.isclose(tree["total"], leaves.sum()), "the root must be the sum of the leaves"


@pytest.mark.ex1
def test_ex1_repeated_index_takes_the_last_priority():
    tree = student.run("ex1_repeated_index")  # update([1, 1, 1], [5, 6, 7]) on SumTree(4)
    assert tree["nodes"][5] == 7.0 and tree["total"] == 7.0, (
        "update([1, 1, 1], [5, 6, 7]) sets leaf 1 three times: it must end at the last value, 7, "
        f"and the root must be 7; got leaf {tree['nodes'][5]}, root {tree['total']}"
    )


# ------------------------------------------------------------------ exercise 2: tree find
@pytest.mark.ex2
def test_ex2_walk_by_hand():
    """_descend itself, before find's clipping and edge handling: priorities 1, 2, 3, 4."""
    values = np.array([0.0, 0.99, 1.0, 2.9, 3.0, 5.9, 6.0, 9.99])  # [0,1) [1,3) [3,6) [6,10)
    got = student.run("ex2_descend", priorities=[1.0, 2.0, 3.0, 4.0], values=values)
    got = got["value"].tolist()
    assert got == [0, 0, 1, 1, 2, 2, 3, 3], (
        "walking down from the root (left if v < the left sum, else subtract it and go right), "
        f"values {values.tolist()} must reach leaves [0, 0, 1, 1, 2, 2, 3, 3] (a value on a "
        f"boundary, like 1.0, belongs to the leaf on its right); got leaves {got}"
    )


@pytest.mark.ex2
def test_ex2_a_scalar_value_walks_to_a_0d_array():
    """find(3.0) hands _descend a 0-d array and assigns into what comes back."""
    got = student.run("ex2_descend", priorities=[1.0, 2.0, 3.0, 4.0], values=np.asarray(3.0))
    value = got["value"]
    assert got["array"] and value.shape == () and int(value) == 2, (
        "_descend of a 0-d value (v = 3.0, priorities 1, 2, 3, 4) must return a 0-d array "
        f"holding leaf 2 (np.asarray keeps it an array: find assigns into it); got "
        f"{value!r}" + ("" if got["array"] else ", not an array")
    )


@pytest.mark.ex2
def test_ex2_never_walks_into_an_empty_subtree():
    """The empty-leaf pitfall: v = 0 with leading zero priorities, and v = total with trailing
    zeros (find walks such a value again with skip_empty=True)."""
    got = int(student.run("ex2_find", priorities=[0.0, 0.0, 3.0, 1.0], values=0.0)["value"])
    assert got == 2, (
        "priorities 0, 0, 3, 1: v = 0 lies in [0, 3), the interval of leaf 2 (leaves 0 and 1 own "
        f"nothing: go right when v >= the left sum, also when both are 0); got leaf {got}"
    )
    got = int(student.run("ex2_find", priorities=[1.0, 2.0, 0.0, 0.0], values=3.0)["value"])
    assert got == 1, (
        "priorities 1, 2, 0, 0 and v = 3.0, the total: the last leaf with a priority, 1, must be "
        f"returned; with skip_empty the walk must not go right into a subtree of sum 0; got {got}"
    )


@pytest.mark.ex2
def test_ex2_find_by_hand():
    values = np.array([0.0, 0.99, 1.0, 2.9, 3.0, 5.9, 6.0, 9.99])  # [0,1) [1,3) [3,6) [6,10)
    got = student.run("ex2_find", priorities=[1.0, 2.0, 3.0, 4.0], values=values)["value"]
    assert np.array_equal(got, [0, 0, 1, 1, 2, 2, 3, 3]), (
        "with priorities 1, 2, 3, 4 the leaves own [0,1), [1,3), [3,6), [6,10): values "
        f"{values.tolist()} must land on [0, 0, 1, 1, 2, 2, 3, 3]; got {np.asarray(got).tolist()}"
    )


@pytest.mark.ex2
def test_ex2_every_value_lands_in_its_leaf_s_interval_on_a_deep_tree():
    found = student.run("ex2_find_deep")  # 2000 values, 3000 priorities, some of them 0
    p, values, got = found["p"], found["values"], found["leaves"]
    assert got.shape == values.shape, f"one leaf per value: shape {values.shape}, got {got.shape}"
    before = np.concatenate([[0.0], np.cumsum(p)])[np.clip(got, 0, 3000)]  # prefix(i) of each leaf
    after = before + p[np.clip(got, 0, 2999)]
    wrong = np.flatnonzero((got < 0) | (got >= 3000) | (values < before) | (values >= after))
    assert wrong.size == 0, (
        f"find(v) must return the leaf i with prefix(i) <= v < prefix(i) + p_i; {wrong.size} of "
        f"2000 values land elsewhere (first: v = {values[wrong[0]] if wrong.size else ''})"
    )
    assert (p[got] > 0).all(), "a leaf with priority 0 must never be returned"


# ------------------------------------------------------------------ exercise 3: PER (Eqs. 5-6)
@pytest.mark.ex3
def test_ex3_priorities_from_td_errors():
    got = student.run("ex3_priorities", capacity=3, deltas=[-1.0, 0.0, 2.0], alpha=0.6,
                      priority_eps=0.01)  # fmt: skip
    expected = np.array([1.005988, 0.063096, 1.520259])  # by hand: 1.01^0.6, 0.01^0.6, 2.01^0.6
    assert np.allclose(got, expected, atol=1e-6), (
        "p_j = (|delta_j| + epsilon)^alpha: for delta = -1, 0, 2 with epsilon 0.01 and alpha 0.6 "
        f"the tree must hold {np.round(expected, 4).tolist()}; it holds {np.round(got, 4).tolist()}"
    )


@pytest.mark.ex3
def test_ex3_importance_weights_by_hand():
    got = student.run("ex3_sample", capacity=2, priorities=[1.0, 3.0], batch=4, beta=0.5,
                      beta_increment=0.1)  # P = 1/4 and 3/4
    indices, w = got["indices"], got["w"]  # segments [0,1) [1,2) [2,3) [3,4): leaves 0, 1, 1, 1
    assert np.array_equal(indices, [0, 1, 1, 1]), f"stratified sampling gave {indices}"
    # w_j = (N * P(j))^-beta / max: (2 * 1/4)^-0.5 = 1.414 and (2 * 3/4)^-0.5 = 0.816
    expected = np.array([1.4142, 0.8165, 0.8165, 0.8165]) / 1.4142
    assert w.shape == (4,), f"one weight per sampled transition: shape (4,), got {np.shape(w)}"
    assert np.allclose(w, expected, atol=1e-3), (
        "Eq. (6): w_j = (N * P(j))^-beta divided by the largest weight of the batch; with N = 2, "
        f"P = 1/4, 3/4, beta 0.5 expect {np.round(expected, 3).tolist()}, got {np.round(w, 3).tolist()}"
    )
    assert np.isclose(got["beta"], 0.6), "beta grows by beta_increment after each sample"


@pytest.mark.ex3
def test_ex3_weights_are_divided_by_the_largest_weight_of_the_batch():
    """Not of the whole memory: a batch without the memory's rarest transition still has max w = 1
    (Schaul et al. 2016, Algorithm 1; the code commits to this form, see EXERCISES.md)."""
    got = student.run("ex3_sample", capacity=3, priorities=[0.001, 4.0, 4.0], batch=2, beta=0.5)
    indices, w = got["indices"], got["w"]  # leaf 0 is almost never drawn
    assert 0 not in indices, f"this seeded draw should not pick leaf 0; got {indices}"
    assert np.allclose(w, [1.0, 1.0]), (
        "both sampled transitions have P = 4 / 8.001, so each weight divided by the batch's "
        f"largest weight is 1; got {np.round(w, 4).tolist()} (dividing by the largest weight of "
        "the whole memory, from its smallest priority, is a different, not the documented, form)"
    )


# ------------------------------------------------------------------ exercise 4: backward
@pytest.mark.ex4
def test_ex4_affine_backward_against_finite_differences():
    rng = np.random.default_rng(0)
    x, W, b = rng.normal(size=(5, 3)), rng.normal(size=(3, 4)), rng.normal(size=4)
    dout = rng.normal(size=(5, 4))
    dx, dW, db = student.run("ex4_affine_backward", dout=dout, x=x, W=W)
    assert_gradients_match(
        {"dx": (dx, x), "dW": (dW, W), "db": (db, b)},
        lambda: np.sum(dout * (x @ W + b)),
        "out = x @ W + b, so each entry of dx, dW and db gathers dout times what it multiplies; "
        "a gradient has the shape of what it differentiates",
    )


@pytest.mark.ex4
def test_ex4_relu_backward_by_hand():
    x = np.array([[-1.0, 0.0, 2.0]])
    dout = np.array([[5.0, 6.0, 7.0]])
    got = student.run("ex4_relu_backward", dout=dout, x=x)
    dx = got["dx"]
    assert np.array_equal(dx, [[0.0, 0.0, 7.0]]), (
        "ReLU passes the gradient only where its input was > 0 (at exactly 0 the code pins it "
        "to 0, see the hint): for x = [-1, 0, 2] and dout = [5, 6, 7] expect [0, 0, 7], got "
        f"{np.asarray(dx).tolist()}"
    )
    assert np.array_equal(got["dout"], [[5.0, 6.0, 7.0]]), (
        "relu_backward must not change dout in place"
    )


# ------------------------------------------------------------------ exercise 5: dueling
def dueling_pair(v, a):
    """dueling_forward(v, a), which must be a pair (q, cache); the test fails if it is not."""
    out = student.run("ex5_dueling_forward", v=v, a=a)
    if not out["pair"]:
        pytest.fail(f"dueling_forward must return a pair (q, cache), as its docstring says: q "
                    f"(B, n) and what dueling_backward needs; it returned {out['text']}")  # fmt: skip
    return out["q"]


@pytest.mark.ex5
def test_ex5_dueling_forward_by_hand():
    q = dueling_pair(np.array([[1.0]]), np.array([[1.0, 2.0, 3.0, 6.0]]))
    assert np.allclose(q, [[-1.0, 0.0, 1.0, 4.0]]), (
        "Q = V + (A - mean_a A): V = 1, A = [1, 2, 3, 6] (mean 3) gives Q = [-1, 0, 1, 4]; "
        f"got {np.asarray(q).tolist()}"
    )
    q = dueling_pair(np.array([[0.5], [-2.0]]), np.array([[4.0, 0.0], [1.0, 1.0]]))
    assert np.allclose(q, [[2.5, -1.5], [-2.0, -2.0]]), (
        "a batch of two: V = 0.5, A = [4, 0] (mean 2) gives Q = [2.5, -1.5]; V = -2, A = [1, 1] "
        f"gives Q = [-2, -2]; got {np.asarray(q).tolist()}"
    )


@pytest.mark.ex5
def test_ex5_dueling_backward_against_finite_differences():
    """The backward against a centred difference of the forward, once the forward is right on
    the hand-computed cases (so that a correct backward is never blamed for a wrong forward)."""
    rng = np.random.default_rng(0)
    v, a, dq = rng.normal(size=(3, 1)), rng.normal(size=(3, 4)), rng.normal(size=(3, 4))
    q = dueling_pair(np.array([[1.0]]), np.array([[1.0, 2.0, 3.0, 6.0]]))
    if not np.allclose(q, [[-1.0, 0.0, 1.0, 4.0]]):
        pytest.fail("dueling_forward is wrong, so its cache may be too: get "
                    "test_ex5_dueling_forward_by_hand to pass first (Q = V + A - mean_a A)")  # fmt: skip
    dueling_pair(v, a)
    dv, da = student.run("ex5_dueling_backward", v=v, a=a, dq=dq)
    assert_gradients_match(
        {"dv": (dv, v), "da": (da, a)},
        forward_sum(v, a, dq),
        "every Q_j contains V once, and A_k enters Q_j with weight [j = k] - 1/n",
    )


def forward_sum(v, a, dq):
    """sum(dq * Q(v, a)) as numeric_grad asks for it, the student's forward at every point of
    the finite differences computed in one call (a call per point would cost a round trip
    each when the grade runs)."""
    points = []
    for x in (v, a):
        for i in np.ndindex(x.shape):
            for h in (1e-6, -1e-6):
                x[i] += h
                points.append((v.copy(), a.copy()))
                x[i] -= h
    qs = iter(student.run("ex5_dueling_forward_many", vs=[p[0] for p in points],
                          As=[p[1] for p in points]))  # fmt: skip
    return lambda: np.sum(dq * next(qs))


# ------------------------------------------------------------------ exercise 6: RMSprop
@pytest.mark.ex6
def test_ex6_rmsprop_two_steps_by_hand():
    got = student.run("ex6_rmsprop_two_steps")  # w = [1], lr 0.1, rho 0.9, eps 0; g = 2, -1
    v, w = got["first"]["v"], got["first"]["w"]
    # v = 0.9 * 0 + 0.1 * 2^2 = 0.4;  w = 1 - 0.1 * 2 / sqrt(0.4) = 0.68377
    assert np.isclose(v, 0.4) and np.isclose(w, 0.683772), (
        "first step: v = rho v + (1 - rho) g^2 = 0.4, w = w - lr g / (sqrt(v) + eps) = 0.68377; "
        f"got v = {v}, w = {w}"
    )
    # v = 0.9 * 0.4 + 0.1 * 1 = 0.46;  w = 0.68377 + 0.1 / sqrt(0.46) = 0.83121
    assert np.isclose(got["w"], 0.831214), (
        f"second step with g = -1: v = 0.46, w = 0.83121; got w = {got['w']}. "
        "Update params in place (the network holds the same arrays)."
    )
    assert got["same"] and np.isclose(got["original"], 0.831214), (
        "update the parameter arrays in place (-=): the network holds these same arrays, so "
        f"a new array in params leaves it unchanged; the original array holds {got['original']}"
    )


@pytest.mark.ex6
def test_ex6_eps_goes_outside_the_square_root():
    w = student.run("ex6_rmsprop_eps")  # w = [0], lr 1, rho 0.9, eps 0.1, one step of g = 1
    # v = 0.1; w = 0 - 1 * 1 / (sqrt(0.1) + 0.1) = -2.40253
    assert np.isclose(w, -2.402532), (
        "theta <- theta - lr g / (sqrt(v) + eps), eps outside the square root (Tieleman and "
        "Hinton; TensorFlow puts it inside, which gives -2.23607 here): with lr 1, eps 0.1, g 1, "
        f"v = 0.1, expect w = -2.40253; got {w}"
    )


# ------------------------------------------------------------------ exercise 7: epsilon-greedy
def actions(epsilon, q_row, calls, greedy=False, agents=1):
    """The actions of a plain agent with constant epsilon whose Q is q_row in every state, over
    `calls` calls of act (one run per fresh agent), and whether each was a Python int."""
    return student.run("ex7_actions", epsilon=epsilon, q_row=q_row, calls=calls, greedy=greedy,
                       agents=agents)  # fmt: skip


@pytest.mark.ex7
def test_ex7_greedy_picks_the_largest_q():
    got = actions(0.0, [0.0, 1.0, 5.0, 2.0], 50)
    chosen = set(got["runs"][0])
    assert chosen == {2}, f"with epsilon 0 the action is argmax Q = 2 every time; got {chosen}"
    greedy = actions(1.0, [0.0, 1.0, 5.0, 2.0], 1, greedy=True)
    assert greedy["runs"][0] == [2], (
        "with greedy=True the action is argmax Q = 2 whatever epsilon is (here 1)"
    )
    assert got["ints"] and actions(1.0, [0.0, 1.0, 5.0, 2.0], 5)["ints"], (
        "act returns a Python int"
    )


@pytest.mark.ex7
def test_ex7_random_actions_are_uniform_with_probability_epsilon():
    counts = np.bincount(actions(0.5, [0.0, 0.0, 9.0, 0.0], 8000)["runs"][0], minlength=4)
    # each other action: 8000 * 0.5 / 4 = 1000 (sd 29); action 2: 4000 + 1000 = 5000 (sd 39)
    assert abs(counts[2] - 5000) < 200 and all(abs(c - 1000) < 150 for c in counts[[0, 1, 3]]), (
        "with epsilon 0.5 half of the actions are uniform over all 4, the rest argmax Q = 2: "
        f"expect about [1000, 1000, 5000, 1000] in 8000 calls, got {counts.tolist()}"
    )


@pytest.mark.ex7
def test_ex7_exploration_draws_from_the_agents_own_generator():
    """Reproducible runs: two agents with the same seed choose the same actions."""
    runs = actions(0.5, [0.0, 0.0, 9.0, 0.0], 100, agents=2)["runs"]
    assert runs[0] == runs[1], (
        "two agents with the same seed must choose the same 100 actions: draw the coin and the "
        "random action from self.rng, never from np.random's global state"
    )


# ------------------------------------------------------------------ exercise 8: TD target
@pytest.mark.ex8
def test_ex8_td_target_with_terminal_masking():
    y = student.run("ex8_td_target", q_next=[1.0, 9.0, 2.0], rewards=np.array([1.0, 1.0]),
                    next_obs=np.zeros((2, 2)), done=np.array([0.0, 1.0]))  # fmt: skip
    assert np.shape(y) == (2,), f"one target per transition: shape (2,), got {np.shape(y)}"
    assert np.allclose(y, [1.0 + 0.9 * 9.0, 1.0]), (
        "y = r + gamma * (1 - done) * max_a' Q(s', a'; theta^-): with r = 1, gamma 0.9 and "
        f"max Q' = 9, expect 9.1 for a non-terminal and 1 for a terminal transition; got {y}"
    )


@pytest.mark.ex8
def test_ex8_double_target_uses_the_online_argmax():
    y = student.run("ex8_td_target", q_next=[1.0, 9.0, 2.0], rewards=np.array([0.0]),
                    next_obs=np.zeros((1, 2)), done=np.array([0.0]), double=True,
                    online=[0.0, 0.0, 7.0])  # fmt: skip
    assert np.allclose(y, [0.9 * 2.0]), (
        "double DQN: a' = argmax of the ONLINE network (action 2 here), valued by the TARGET "
        f"network (2.0): y = 0 + 0.9 * 2 = 1.8; got {y}"
    )


# ------------------------------------------------------------------ exercise 9: env step
TINY = """
S.#
...
..G
"""


@pytest.mark.ex9
@pytest.mark.parametrize(
    "position, action, expected, why",
    [
        ((0, 0), 3, ((0, 1), 0, False), "an open cell: move there, reward 0"),
        ((0, 1), 3, ((0, 1), -10, False), "into an obstacle: stay, reward -10, go on"),
        ((0, 0), 0, ((0, 0), -10, False), "off the top edge (edge='collide'): stay, reward -10"),
        ((2, 1), 3, ((2, 2), 10, True), "onto the target point: reward +10, episode ends"),
    ],
)
def test_ex9_moves_and_rewards(position, action, expected, why):
    got = student.run("ex9_move", text=TINY, position=position, action=action, collision="stay",
                      edge="collide")  # fmt: skip
    assert (
        tuple(got) == expected
    ), f"{why}: from {position} action {action} expect {expected}, got {got}"


@pytest.mark.ex9
def test_ex9_edge_stay_keeps_the_usv_in_place_for_free():
    got = student.run("ex9_move", text=TINY, position=(0, 0), action=2, edge="stay")
    assert tuple(got) == (
        (0, 0),
        0,
        False,
    ), f'with edge="stay" off the left edge: stay, reward 0; got {got}'


@pytest.mark.ex9
def test_ex9_collision_can_end_the_episode():
    got = student.run("ex9_move", text=TINY, position=(0, 1), action=3, collision="end")
    assert tuple(got) == (
        (0, 1),
        -10,
        True,
    ), f'with collision="end" hitting an obstacle gives -10 and ends the episode; got {got}'


# ------------------------------------------------------------------ exercise 10: sea.Sea.settle
@pytest.mark.ex10
@pytest.mark.parametrize(
    "u0, u1, phase, expected, why",
    [
        ((0, 2), (1, 2), 0, ((1, 2), -10, True, True), "the vessel arrives in the USV's new cell"),
        ((1, 2), (1, 1), 0, ((1, 1), -10, True, True), "USV and vessel swap cells (1,1) <-> (1,2)"),
        ((1, 3), (1, 2), 1, ((1, 2), -10, True, True), "a swap the other way: (1,2) <-> (1,3)"),
        ((0, 2), (1, 2), 1, ((1, 2), 0, False, False), "into the cell the vessel has just left"),
        ((1, 0), (1, 1), 0, ((1, 1), 0, False, False), "following the vessel, one cell behind"),
        ((0, 1), (0, 1), 0, ((0, 1), 0, False, False), "waiting beside the lane"),
        ((0, 3), (0, 3), 1, ((0, 3), 0, False, False), "waiting above the vessel's next cell"),
        ((1, 4), (2, 4), 2, ((2, 4), 10, True, False), "onto G with no vessel near: +10, the end"),
    ],
)
def test_ex10_vessel_collisions_in_the_step_order(u0, u1, phase, expected, why):
    got = student.run("ex10_settle", u0=u0, u1=u1, phase=phase)
    assert got == expected, (
        f"{why}: the USV goes {u0} -> {u1} in phase {phase} (the vessels then move to their "
        f"cells of phase {phase + 1}); expected (cell, reward, terminated, vessel hit) "
        f"{expected}, got {got}"
    )


@pytest.mark.ex10
def test_ex10_the_phase_wraps_round_the_period():
    """In phase 3 the vessels move to their cells of phase 0 (3 + 1 = 4 = 0 mod the period):
    the vessel goes (1,2) -> (1,1), so a USV entering (1,1) then collides."""
    got = student.run("ex10_settle", u0=(0, 1), u1=(1, 1), phase=3)  # or an IndexError's words
    assert got == ((1, 1), -10, True, True), f"phase 3 is followed by phase 0; got {got}"


@pytest.mark.ex10
@pytest.mark.parametrize(
    "u0, via, u1, phase, expected, why",
    [
        ((0, 3), (1, 3), (1, 2), 1, ((1, 2), -10, True, True),
         "the current sets the USV from (1,3) to (1,2) as the vessel goes (1,2) -> (1,3): a swap "
         "on the drift's leg"),
        ((0, 2), (1, 2), (1, 1), 1, ((1, 1), 0, False, False),
         "the USV goes (0,2) -> (1,2) -> (1,1) behind the vessel, which goes (1,2) -> (1,3)"),
        ((0, 2), (1, 2), (2, 2), 0, ((2, 2), 0, False, False),
         "the vessel arrives in (1,2) after the current has set the USV on to (2,2)"),
        ((1, 3), (1, 2), (2, 2), 1, ((2, 2), -10, True, True),
         "the USV goes (1,3) -> (1,2) as the vessel goes (1,2) -> (1,3), then drifts on: a swap "
         "on the own move's leg"),
        ((1, 4), (1, 3), (2, 3), 2, ((2, 3), 0, False, False),
         "into (1,3) as the vessel leaves it, then set on to (2,3)"),
    ],
)  # fmt: skip
def test_ex10_a_drifting_step_has_two_legs(u0, via, u1, phase, expected, why):
    """A current sets the USV on after its own move: u0 -> via, then via -> u1. A swap with a
    vessel on either leg is a collision; the cells in between are passed, not held."""
    got = student.run("ex10_settle", u0=u0, u1=u1, phase=phase, via=via)
    assert got == expected, (
        f"{why}: settle(u0={u0}, u1={u1}, phase={phase}, via={via}) should give (cell, reward, "
        f"terminated, vessel hit) {expected}, got {got}"
    )


@pytest.mark.ex10
def test_ex10_the_collision_counts_before_the_goal():
    """A vessel shuttles (1,3) <-> (1,4) above G at (2,4). In phase 1 it goes (1,4) -> (1,3)
    while the USV goes (1,3) -> (1,4) (they pass through each other), and a current then sets
    the USV down onto G: the collision counts (-10), not the goal."""
    got = student.run("ex10_settle", u0=(1, 3), u1=(2, 4), phase=1, via=(1, 4),
                      tracks=[[(1, 3), (1, 4)]], goal=(2, 4))  # fmt: skip
    assert got == ((2, 4), -10, True, True), f"collision before goal: expected -10, got {got}"


@pytest.mark.ex10
def test_ex10_an_earlier_collision_keeps_its_penalty():
    """A bump into an obstacle earlier in the step (reward -10 passed in) is kept when nothing
    else happens, and the step goes on (the static rules decided it)."""
    got = student.run("ex10_settle", u0=(0, 0), u1=(0, 0), phase=0, reward=-10.0)
    assert got == ((0, 0), -10, False, False), f"the reward passed in stays; got {got}"
    got = student.run("ex10_settle", u0=(1, 4), u1=(2, 4), phase=2, reward=-10.0)  # then G
    assert got == ((2, 4), -10, True, False), f"a bump then G: -10 and the end; got {got}"


# ------------------------------------------------------------------ exercise 11: GridWorld.window
# A 3 x 4 map: land at (0,1) and (2,3); S at (0,0), G at (1,3).
WINDOWED = "S#..\n...G\n...#"


def window_or_error(radius, row, col):
    """GridWorld(WINDOWED, obs="local", window=radius).window(row, col), or the words of the
    IndexError a window off the padded map raises."""
    return student.run("ex11_window", text=WINDOWED, radius=radius, rows=row, cols=col)


@pytest.mark.ex11
@pytest.mark.parametrize(
    "cell, expected, why",
    [
        ((0, 0), [[1, 1, 1], [1, 0, 1], [1, 0, 0]], "at the top-left corner the row above and "
         "the column to the left are beyond the map and read 1 (land); (0,1) is land"),
        ((1, 2), [[1, 0, 0], [0, 0, 0], [0, 0, 1]], "in the middle: row 0 of the window is the "
         "map's row above, column 0 the column to the left; land at (0,1) and (2,3)"),
    ],
)  # fmt: skip
def test_ex11_the_window_reads_the_map_and_the_edge_as_land(cell, expected, why):
    """R = 1 on the 3 x 4 map WINDOWED: the nine cells around `cell`, rows down and columns
    across as on the map."""
    got = window_or_error(1, *cell)
    assert np.array_equal(got, np.array(expected, dtype=float)), (
        f"{why}: window{cell} with R = 1 should be {expected}, got {np.asarray(got).tolist()}"
    )


@pytest.mark.ex11
def test_ex11_a_window_larger_than_the_map():
    """R = 2 at the bottom-right corner (2,3): a 5 x 5 window, the USV in its middle, the map
    above and to the left of it, land (1) below and to the right."""
    got = np.asarray(window_or_error(2, 2, 3))
    expected = np.array([[1, 0, 0, 1, 1], [0, 0, 0, 1, 1], [0, 0, 1, 1, 1], [1, 1, 1, 1, 1],
                         [1, 1, 1, 1, 1]], dtype=float)  # fmt: skip
    assert got.shape == (5, 5), f"a window of radius 2 is 5 x 5, got {str(got)[:300]}"
    assert np.array_equal(got, expected), (
        f"window(2, 3) with R = 2 should be {expected.tolist()}, got {got.tolist()}"
    )


@pytest.mark.ex11
def test_ex11_arrays_of_cells_give_one_window_each():
    """window(rows, cols) for arrays gives (..., 2R + 1, 2R + 1): each cell's own window."""
    rows, cols = np.indices((3, 4))
    got = np.asarray(window_or_error(1, rows, cols))
    assert got.shape == (3, 4, 3, 3), f"expected shape (3, 4, 3, 3), got {str(got)[:300]}"
    for r, c in [(0, 0), (1, 2), (2, 3), (0, 3)]:
        alone = window_or_error(1, r, c)
        assert np.array_equal(got[r, c], alone), f"the window of cell {(r, c)} differs: {alone}"


# ------------------------------------------------------------------ exercise 12: rules of the road
UP_ = (-1, 0)  # the USV's heading in these tests: up, towards row 0


def line(start, step, n=4, pace=1):
    """A vessel's next n cells from `start` along `step`, `pace` steps a cell."""
    return [(start[0] + (k // pace) * step[0], start[1] + (k // pace) * step[1])
            for k in range(1, n + 1)]  # fmt: skip


@pytest.mark.ex12
@pytest.mark.parametrize(
    "vessel, course, path, safe, expected, why",
    [
        ((4, 7), (0, -1), line((4, 7), (0, -1)), 1, "give-way",
         "westbound from the starboard side, meeting the USV's course in 3 steps"),
        ((4, 1), (0, 1), line((4, 1), (0, 1)), 1, "stand-on", "eastbound from the port side"),
        ((3, 4), (1, 0), line((3, 4), (1, 0)), 1, "head-on", "southbound, dead ahead"),
        ((3, 5), (1, 0), line((3, 5), (1, 0)), 1, "head-on",
         "reciprocal one column to starboard: they would pass one cell apart"),
        ((3, 6), (1, 0), line((3, 6), (1, 0)), 1, "none",
         "reciprocal two columns off: two cells apart, beyond a safe distance of 1"),
        ((3, 6), (1, 0), line((3, 6), (1, 0)), 2, "none",
         "reciprocal two columns off, within a safe distance of 2: no head-on, two columns aside"),
        ((8, 4), (1, 0), line((8, 4), (1, 0)), 1, "none", "reciprocal but astern: going away"),
        ((5, 4), (-1, 0), line((5, 4), (-1, 0), pace=2), 1, "overtaking",
         "ahead on the USV's own course at half its speed: the USV closes on it"),
        ((4, 4), (-1, 0), line((4, 4), (-1, 0)), 1, "none",
         "ahead on the same course at the same speed, three cells off: it never closes"),
        ((5, 4), (0, -1), line((5, 4), (0, -1)), 1, "give-way",
         "dead ahead, crossing from starboard to port"),
        ((5, 4), (0, 1), line((5, 4), (0, 1)), 1, "stand-on",
         "dead ahead, crossing from port to starboard"),
        ((7, 13), (0, -1), line((7, 13), (0, -1)), 1, "none", "nine columns off: beyond the range"),
        ((4, 6), (0, 1), line((4, 6), (0, 1)), 1, "none", "within range, going away east"),
        ((3, 7), (1, -1), [(4, 7), (4, 6), (5, 6), (5, 5)], 1, "none",
         "a staircase from ahead to starboard that keeps two cells off: no risk at safe 1"),
        ((3, 7), (1, -1), [(4, 7), (4, 6), (5, 6), (5, 5)], 2, "give-way",
         "the same staircase at safe 2: within the safe distance, from starboard"),
        ((4, 1), (0, -1), [(4, 0), None, None, None], 1, "none", "leaving the chart westward"),
        ((6, 6), (-1, 1), line((6, 6), (-1, 1)), 2, "none",
         "two cells off now, drawing away north-east: the risk is in the steps to come"),
    ],
)  # fmt: skip
def test_ex12_encounters_of_a_usv_heading_up(vessel, course, path, safe, expected, why):
    """The USV at (7, 4) heading up (rows grow downward: up is row - 1, starboard col + 1)."""
    got = student.run("ex12_encounter", usv=(7, 4), heading=UP_, vessel=vessel, course=course,
                      path=path, safe=safe)  # fmt: skip
    assert got == expected, (
        f"a vessel at {vessel} on course {course}, safe {safe}: {why}; expected {expected!r}, "
        f"got {got!r}"
    )


@pytest.mark.ex12
def test_ex12_starboard_with_rows_growing_downward():
    """Heading east (0, 1), starboard is south (1, 0): a vessel coming north from below is on
    the USV's starboard side (the USV gives way), one coming south from above on its port side."""
    got = student.run("ex12_starboard", heading=(0, 1))
    assert got == (1, 0), "facing east with rows growing downward, starboard is +row"
    got = student.run("ex12_encounter", usv=(3, 3), heading=(0, 1), vessel=(6, 6),
                      course=(-1, 0), path=line((6, 6), (-1, 0)), safe=1)  # fmt: skip
    assert got == "give-way", f"a vessel below, northbound, is on the starboard side: got {got!r}"
    got = student.run("ex12_encounter", usv=(3, 3), heading=(0, 1), vessel=(0, 6),
                      course=(1, 0), path=line((0, 6), (1, 0)), safe=1)  # fmt: skip
    assert got == "stand-on", f"a vessel above, southbound, is on the port side: got {got!r}"


UP, RIGHT, LEFT, STAY_ = (-1, 0), (0, 1), (0, -1), (0, 0)  # moves as (dr, dc), heading up


@pytest.mark.ex12
@pytest.mark.parametrize(
    "kind, freed, step, to, after, bow, hold_unsafe, expected, why",
    [
        ("give-way", False, UP, (4, 4), (4, 6), {(4, 5), (4, 4), (4, 3)}, False, "15",
         "the move enters the track ahead of the vessel's bow"),
        ("give-way", False, RIGHT, (5, 5), (4, 6), {(4, 5), (4, 4), (4, 3)}, False, None,
         "to starboard, clear of the bow's track"),
        ("give-way", False, LEFT, (4, 3), (4, 6), {(4, 5), (4, 4), (4, 3)}, False, "15",
         "ahead of the bow at any heading, sideways too"),
        ("overtaking", False, LEFT, (4, 3), (5, 3), {(4, 3), (3, 3)}, False, "13",
         "cutting across the bow of the vessel it overtakes"),
        ("head-on", False, LEFT, (7, 3), (4, 4), set(), False, "14", "a turn to port"),
        ("head-on", False, RIGHT, (7, 5), (5, 4), set(), False, None, "a turn to starboard"),
        ("head-on", False, UP, (5, 4), (5, 5), set(), False, "14",
         "the vessel comes abeam on the starboard side: starboard to starboard"),
        ("head-on", False, UP, (5, 5), (5, 4), set(), False, None,
         "the vessel comes abeam on the port side: port to port"),
        ("head-on", False, UP, (6, 4), (4, 4), set(), False, None, "still ahead: nothing yet"),
        ("stand-on", False, UP, (6, 4), (4, 2), set(), False, None, "course and speed kept"),
        ("stand-on", False, RIGHT, (7, 5), (4, 2), set(), False, "17", "the first move turns"),
        ("stand-on", False, STAY_, (7, 4), (4, 2), set(), False, "17", "the first move stops"),
        ("stand-on", True, RIGHT, (7, 5), (4, 2), set(), False, None,
         "freed after a step: it may turn to starboard"),
        ("stand-on", True, LEFT, (7, 3), (4, 2), set(), False, "17",
         "freed, but never to port for a vessel on the port side"),
        ("stand-on", False, RIGHT, (7, 5), (6, 3), set(), True, None,
         "holding on would be unsafe: it acts at once"),
    ],
)  # fmt: skip
def test_ex12_the_moves_an_obligation_forbids(kind, freed, step, to, after, bow, hold_unsafe,
                                              expected, why):  # fmt: skip
    """forbidden(kind, UP, freed, step, to, vessel_after, bow, hold_unsafe), each case by hand:
    the USV was heading up when the encounter began."""
    got = student.run("ex12_forbidden", kind=kind, heading=UP, freed=freed, step=step, to=to,
                      after=after, bow=sorted(bow), hold_unsafe=hold_unsafe)  # fmt: skip
    assert got == expected, f"{kind}: {why}: expected {expected!r}, got {got!r}"


# ------------------------------------------------------------------ every exercise: golden cases
@pytest.mark.parametrize(
    "n",
    [pytest.param(n, marks=getattr(pytest.mark, f"ex{n}"), id=f"ex{n}") for n in EXERCISES],
)
def test_golden_cases(n):
    """The stored inputs of tests/golden/exN.npz give the stored outputs (tests/golden.py)."""
    mismatch = golden.first_mismatch(n, golden_run(n))
    assert not mismatch, mismatch


def golden_run(n):
    """run_exN (tests/golden_runs.py) on one case's inputs, on the student's code."""
    return lambda case: student.call(f"golden_runs.run_ex{n}", {"case": case})


@pytest.mark.slow
def test_golden_data_is_what_the_solution_gives_on_the_stored_inputs():
    """tests/golden.py's files, checked on any NumPy: each exercise has at least 20 stored
    cases, and the solution run on the stored inputs gives the stored outputs to 1e-12. The
    inputs are stored, so no generator's stream is asked for again."""
    for n in EXERCISES:
        mismatch = golden.regenerated(n)
        assert not mismatch, mismatch
