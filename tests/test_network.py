"""The Q network's hand-written backprop against centred finite differences (float64).

A relative error below 1e-7 means the analytic gradient is right; above 1e-2 it is a bug
(cs231n's rule of thumb). Every layer is checked alone, then the whole network, plain and dueling.
"""

import numpy as np
import pytest

from network import (
    QNetwork,
    RMSprop,
    affine_backward,
    affine_forward,
    copy_params,
    dueling_backward,
    dueling_forward,
    relu_backward,
    relu_forward,
    soft_update,
)


def rel_error(a, b):
    return np.max(np.abs(a - b) / np.maximum(1e-8, np.abs(a) + np.abs(b)))


def numeric_grad(f, x, dout, h=1e-6):
    """d sum(f(x) * dout) / dx by centred differences, perturbing x in place."""
    grad = np.zeros_like(x)
    it = np.nditer(x, flags=["multi_index"])
    for _ in it:
        i = it.multi_index
        old = x[i]
        x[i] = old + h
        plus = np.sum(f() * dout)
        x[i] = old - h
        minus = np.sum(f() * dout)
        x[i] = old
        grad[i] = (plus - minus) / (2 * h)
    return grad


def check(name, analytic, numeric):
    err = rel_error(analytic, numeric)
    assert (
        err < 1e-7
    ), f"{name}: relative error {err:.2e} between backprop and finite differences (need < 1e-7)"


def test_affine_backward_matches_finite_differences():
    rng = np.random.default_rng(0)
    x, W, b = rng.normal(size=(5, 3)), rng.normal(size=(3, 4)), rng.normal(size=4)
    dout = rng.normal(size=(5, 4))
    _, cache = affine_forward(x, W, b)
    dx, dW, db = affine_backward(dout, cache)
    f = lambda: affine_forward(x, W, b)[0]  # noqa: E731
    check("dx", dx, numeric_grad(f, x, dout))
    check("dW", dW, numeric_grad(f, W, dout))
    check("db", db, numeric_grad(f, b, dout))


def test_affine_forward_hand_computed():
    """[1, 2] @ [[1, 0], [0, 1]] + [10, 20] = [11, 22]."""
    out, _ = affine_forward(np.array([[1.0, 2.0]]), np.eye(2), np.array([10.0, 20.0]))
    np.testing.assert_array_equal(out, [[11.0, 22.0]])


def test_relu_backward_matches_finite_differences_and_keeps_dout():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(6, 5))
    x[np.abs(x) < 1e-3] = 0.5  # keep away from the kink, where the derivative is undefined
    dout = rng.normal(size=x.shape)
    dout_before = dout.copy()
    _, cache = relu_forward(x)
    dx = relu_backward(dout, cache)
    check("relu dx", dx, numeric_grad(lambda: relu_forward(x)[0], x, dout))
    np.testing.assert_array_equal(
        dout, dout_before, err_msg="relu_backward modified its input gradient"
    )


def test_dueling_forward_subtracts_the_mean_advantage():
    """V = 1, A = [1, 2, 3, 6] (mean 3) -> Q = 1 + [-2, -1, 0, 3] = [-1, 0, 1, 4]."""
    q, _ = dueling_forward(np.array([[1.0]]), np.array([[1.0, 2.0, 3.0, 6.0]]))
    np.testing.assert_allclose(q, [[-1.0, 0.0, 1.0, 4.0]])


def test_dueling_backward_matches_finite_differences():
    rng = np.random.default_rng(2)
    v, a = rng.normal(size=(5, 1)), rng.normal(size=(5, 4))
    dq = rng.normal(size=(5, 4))
    _, cache = dueling_forward(v, a)
    dv, da = dueling_backward(dq, cache)
    check("dueling dv", dv, numeric_grad(lambda: dueling_forward(v, a)[0], v, dq))
    check("dueling da", da, numeric_grad(lambda: dueling_forward(v, a)[0], a, dq))


@pytest.mark.parametrize("dueling", [False, True], ids=["plain", "dueling"])
def test_whole_network_gradient(dueling):
    rng = np.random.default_rng(3)
    net = QNetwork(3, 4, hidden=(7, 5), dueling=dueling, rng=rng)
    for k in net.params:  # nonzero biases so every parameter matters
        net.params[k] += 0.1 * rng.normal(size=net.params[k].shape)
    x = rng.normal(size=(6, 3))
    dq = rng.normal(size=(6, 4))
    net.forward(x)
    grads = net.backward(dq)
    assert set(grads) == set(net.params), "backward must return one gradient per parameter"
    for k, p in net.params.items():
        check(
            f"{'dueling' if dueling else 'plain'} {k}",
            grads[k],
            numeric_grad(lambda: net.forward(x), p, dq),
        )


def test_parameter_names_and_shapes():
    plain = QNetwork(2, 4, dueling=False, rng=np.random.default_rng(0))
    duel = QNetwork(2, 4, dueling=True, rng=np.random.default_rng(0))
    assert {k: v.shape for k, v in plain.params.items()} == {
        "W1": (2, 50),
        "b1": (50,),
        "W2": (50, 20),
        "b2": (20,),
        "W3": (20, 4),
        "b3": (4,),
    }
    assert {k: v.shape for k, v in duel.params.items()} == {
        "W1": (2, 50),
        "b1": (50,),
        "W2": (50, 20),
        "b2": (20,),
        "W_v": (20, 1),
        "b_v": (1,),
        "W_a": (20, 4),
        "b_a": (4,),
    }
    assert all(v.dtype == np.float64 for v in duel.params.values())


def test_dueling_q_is_value_plus_centred_advantage():
    net = QNetwork(2, 4, dueling=True, rng=np.random.default_rng(4))
    x = np.random.default_rng(5).normal(size=(8, 2))
    q, v, a = net.forward(x), net.value(x), net.advantage(x)  # (8, 4), (8, 1), (8, 4)
    # Q's mean over the actions is V, and Q's differences between actions are A's.
    np.testing.assert_allclose(q.mean(axis=1), v[:, 0], err_msg="mean_a Q must be V")
    np.testing.assert_allclose(q - q[:, :1], a - a[:, :1], err_msg="Q_j - Q_0 must be A_j - A_0")


def test_rmsprop_follows_its_two_formulas():
    """Two steps by hand: v = rho v + (1 - rho) g^2, theta -= lr g / (sqrt(v) + eps)."""
    theta = np.array([1.0, -2.0])
    opt = RMSprop({"w": theta}, lr=0.1, rho=0.9, eps=1e-8)
    g1, g2 = np.array([0.5, -1.0]), np.array([1.0, 2.0])
    opt.step({"w": g1})
    v1 = 0.1 * g1**2
    expected = np.array([1.0, -2.0]) - 0.1 * g1 / (np.sqrt(v1) + 1e-8)
    np.testing.assert_allclose(theta, expected, err_msg="first RMSprop step")
    opt.step({"w": g2})
    v2 = 0.9 * v1 + 0.1 * g2**2
    expected = expected - 0.1 * g2 / (np.sqrt(v2) + 1e-8)
    np.testing.assert_allclose(theta, expected, err_msg="second RMSprop step")
    np.testing.assert_allclose(opt.v["w"], v2)


def test_target_copy_and_soft_update():
    """theta^- = 0, theta = 1, tau = 0.25: after one soft update theta^- = 0.25."""
    target, online = {"w": np.zeros(3)}, {"w": np.ones(3)}
    soft_update(target, online, 0.25)
    np.testing.assert_allclose(target["w"], 0.25)
    copy_params(target, online)
    np.testing.assert_array_equal(target["w"], online["w"])
    online["w"][0] = 5.0
    assert target["w"][0] == 1.0, "copy_params must copy values, not share the array"


@pytest.mark.parametrize("scheme", ["he", "torch"])
def test_initial_weights_have_the_scheme_s_spread(scheme):
    """A 128 x 128 layer (16,384 weights): "he" draws N(0, 2/128) with zero biases; "torch" draws
    U(-b, b), b = 1/sqrt(128), for weights and biases alike (variance b^2 / 3). The sample
    variance of 16,384 draws is within 5% of its expectation (its relative sd is about 1.1%)."""
    from network import init_affine

    W, b = init_affine(np.random.default_rng(0), 128, 128, scheme, gain=2.0)
    assert W.shape == (128, 128) and b.shape == (128,)
    bound = 1 / np.sqrt(128)
    expected = 2 / 128 if scheme == "he" else bound**2 / 3
    assert abs(W.var() / expected - 1) < 0.05, f"variance {W.var():.3g}, expected {expected:.3g}"
    if scheme == "he":
        assert not b.any(), "He initialisation starts the biases at zero"
    else:
        assert np.abs(W).max() <= bound and np.abs(b).max() <= bound
        assert b.std() > bound / 3, "torch initialisation draws the biases too"


def test_torch_init_spreads_the_first_layer_kinks_away_from_the_origin():
    """With zero biases, a 2-input ReLU unit w.x is 0 on a line through (0, 0); the torch scheme's
    biases move those lines: the median unit's line lies more than 0.1 (one cell of a 10 x 10 map)
    from the origin."""
    he = QNetwork(2, 4, (128, 128), rng=np.random.default_rng(0), init="he")
    torch_like = QNetwork(2, 4, (128, 128), rng=np.random.default_rng(0), init="torch")
    assert not he.params["b1"].any()
    # distance of each unit's line w.x + b = 0 from the origin: |b| / ||w||
    dist = np.abs(torch_like.params["b1"]) / np.linalg.norm(torch_like.params["W1"], axis=0)
    assert np.median(dist) > 0.1, f"median distance {np.median(dist):.3f} of the kinks from (0, 0)"
