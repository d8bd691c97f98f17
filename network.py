"""The Q network with hand-written backprop, the dueling head and RMSprop (paper section II-A).

Layers are pairs of functions in the style of cs231n: `forward(...) -> (out, cache)` and
`backward(dout, cache) -> input gradients`. QNetwork chains them into the paper's four-layer
fully connected network (section III-C: the input, two hidden layers, 4 outputs). Its own
default width is section III-C's, 50 and 20 units; the agent trains a wider one by default
(agent.Config's hidden, docs/deviations.md):

- plain (DQN, Fig. 1):      x -> affine -> relu -> affine -> relu -> affine -> Q
- dueling (Fig. 2, Fig. 4): x -> affine -> relu -> affine -> relu -> { affine -> V, affine -> A }
                            -> Q = V + (A - mean_a A)

Eq. (4) of the paper writes Q(s, a) = V(s) + A(s, a). Without a constraint V and A are not
identifiable (add c to V and subtract c from every A: same Q), so we use the aggregation of
Wang et al. 2016 ("Dueling Network Architectures for Deep RL", Eq. 9), which subtracts the mean
advantage. RMSprop (Tieleman and Hinton 2012) trains the network, as in the paper.

    net = QNetwork(obs_dim=2, n_actions=4, dueling=True, rng=np.random.default_rng(0))
    q = net.forward(x); grads = net.backward(dq); RMSprop(net.params).step(grads)
"""

import numpy as np


def affine_forward(x, W, b):
    """out = x @ W + b.  x: (B, D), W: (D, M), b: (M,) -> out: (B, M)."""
    out = x @ W + b
    return out, (x, W)


def affine_backward(dout, cache):
    """Gradients of sum(dout * out) with respect to x, W and b: (dx, dW, db)."""
    # EXERCISE 4: affine and ReLU backward (paper section II-A, Eq. 2; cs231n)
    x, W = cache
    dx = dout @ W.T  # (B, D)
    dW = x.T @ dout  # (D, M)
    db = dout.sum(axis=0)  # (M,)
    return dx, dW, db
    # END EXERCISE


def relu_forward(x):
    """out = max(0, x), elementwise."""
    return np.maximum(x, 0.0), x


def relu_backward(dout, cache):
    """dx: dout where the input x was positive, 0 elsewhere and at 0 (a new array: dout is left
    untouched)."""
    # EXERCISE 4: affine and ReLU backward (paper section II-A, Eq. 2; cs231n)
    x = cache
    return dout * (x > 0)
    # END EXERCISE


def dueling_forward(v, a):
    """Q = V + (A - mean_a A) (Wang et al. 2016, Eq. 9).

    v: (B, 1), a: (B, n) -> (q, cache): q (B, n), and the cache dueling_backward needs.
    """
    # EXERCISE 5: dueling aggregation, forward and backward (Wang et al. 2016 Eq. 9; paper Eq. 4)
    n = a.shape[1]
    q = v + (a - a.mean(axis=1, keepdims=True))  # (B, n)
    return q, n
    # END EXERCISE


def dueling_backward(dq, cache):
    """(dv, da) for Q = V + A - mean(A).

    dQ_j/dV = 1 for every j, so dv sums dq over actions. dQ_j/dA_k = [j = k] - 1/n, so da is dq
    minus its mean over actions.
    """
    # EXERCISE 5: dueling aggregation, forward and backward (Wang et al. 2016 Eq. 9; paper Eq. 4)
    n = cache
    assert dq.shape[1] == n, f"dq has {dq.shape[1]} actions, the forward pass had {n}"
    dv = dq.sum(axis=1, keepdims=True)  # (B, 1)
    da = dq - dv / n  # (B, n): dq minus its mean over actions
    return dv, da
    # END EXERCISE


INITS = ("he", "torch")


def init_affine(rng, fan_in, fan_out, scheme="he", gain=2.0):
    """Initial (W: (fan_in, fan_out), b: (fan_out,)) of one affine layer.

    "he": W ~ N(0, gain / fan_in), b = 0 (He et al. 2015; gain 2 before a ReLU, 1 for a linear
    output). "torch": W and b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)), PyTorch's nn.Linear default,
    which Stable-Baselines3 and CleanRL inherit. With zero biases every first-layer ReLU of a
    2-input network has its kink on a line through the origin; uniform biases spread them out.
    """
    assert scheme in INITS, f"unknown initialisation {scheme!r}, expected one of {INITS}"
    if scheme == "he":
        return rng.normal(0, np.sqrt(gain / fan_in), (fan_in, fan_out)), np.zeros(fan_out)
    bound = 1 / np.sqrt(fan_in)
    return rng.uniform(-bound, bound, (fan_in, fan_out)), rng.uniform(-bound, bound, fan_out)


class QNetwork:
    """Q(s, .; theta) for a batch of observations; parameters (float64 by default) in `params`.

    Weights are shaped (fan_in, fan_out) and used as x @ W + b. Names: plain W1 b1 W2 b2 W3 b3;
    dueling W1 b1 W2 b2 W_v b_v W_a b_a. `backward` uses the cache of the latest `forward`.
    """

    def __init__(
        self,
        obs_dim,
        n_actions,
        hidden=(50, 20),
        dueling=False,
        rng=None,
        dtype=np.float64,
        init="he",
    ):
        rng = rng if rng is not None else np.random.default_rng()
        self.obs_dim, self.n_actions, self.hidden = obs_dim, n_actions, tuple(hidden)
        self.dueling, self.dtype = dueling, np.dtype(dtype)
        assert len(self.hidden) == 2, "the paper's network has two hidden layers"
        sizes = [obs_dim, *self.hidden]
        heads = {"_v": 1, "_a": n_actions} if dueling else {"3": n_actions}
        self.params = {}
        for i in range(2):  # the ReLU layers (gain 2)
            W, b = init_affine(rng, sizes[i], sizes[i + 1], init, gain=2.0)
            self.params[f"W{i + 1}"], self.params[f"b{i + 1}"] = W, b
        for name, n_out in heads.items():  # linear output layers: gain 1 keeps initial Q near 0
            self.params[f"W{name}"], self.params[f"b{name}"] = init_affine(
                rng, sizes[2], n_out, init, gain=1.0
            )
        # All parameters live in one flat vector and `params` holds shaped views of it, so that
        # RMSprop and the target update are each one formula over one vector.
        # Drawn in float64 whatever the dtype, so float32 and float64 nets start alike.
        self.flat = np.concatenate([p.ravel() for p in self.params.values()]).astype(self.dtype)
        offset = 0
        for k, p in self.params.items():
            self.params[k] = self.flat[offset : offset + p.size].reshape(p.shape)
            offset += p.size
        self.cache = None

    def _features(self, x):
        p = self.params
        h1, c1 = affine_forward(x, p["W1"], p["b1"])  # (B, H1)
        z1, r1 = relu_forward(h1)
        h2, c2 = affine_forward(z1, p["W2"], p["b2"])  # (B, H2)
        z2, r2 = relu_forward(h2)
        return z2, (c1, r1, c2, r2)

    def forward(self, x):
        """q: (B, n_actions) for x: (B, obs_dim)."""
        x = np.asarray(x, dtype=self.dtype)
        z2, feats = self._features(x)
        p = self.params
        if self.dueling:
            v, cv = affine_forward(z2, p["W_v"], p["b_v"])  # (B, 1)
            a, ca = affine_forward(z2, p["W_a"], p["b_a"])  # (B, n_actions)
            q, cq = dueling_forward(v, a)  # (B, n_actions)
            self.cache = (feats, cv, ca, cq)
        else:
            q, c3 = affine_forward(z2, p["W3"], p["b3"])  # (B, n_actions)
            self.cache = (feats, c3)
        return q

    def backward(self, dq):
        """Gradients of sum(dq * q) for every parameter; grads[k] belongs to params[k]."""
        assert self.cache is not None, "call forward() before backward()"
        dq = np.asarray(dq, dtype=self.dtype)
        grads = {}
        if self.dueling:
            (c1, r1, c2, r2), cv, ca, cq = self.cache
            dv, da = dueling_backward(dq, cq)
            dz2_v, grads["W_v"], grads["b_v"] = affine_backward(dv, cv)
            dz2_a, grads["W_a"], grads["b_a"] = affine_backward(da, ca)
            dz2 = dz2_v + dz2_a  # the two streams fork from z2: their gradients add
        else:
            (c1, r1, c2, r2), c3 = self.cache
            dz2, grads["W3"], grads["b3"] = affine_backward(dq, c3)
        dh2 = relu_backward(dz2, r2)
        dz1, grads["W2"], grads["b2"] = affine_backward(dh2, c2)
        dh1 = relu_backward(dz1, r1)
        _, grads["W1"], grads["b1"] = affine_backward(dh1, c1)
        return grads

    def flatten(self, grads):
        """The gradients of `backward` as one vector, in the order of `flat`."""
        return np.concatenate([grads[k].ravel() for k in self.params])

    def value(self, x):
        """V(s): (B, 1), the state-value stream of the dueling network."""
        assert self.dueling, "value() exists only for the dueling network"
        z2, _ = self._features(np.asarray(x, dtype=self.dtype))
        return affine_forward(z2, self.params["W_v"], self.params["b_v"])[0]

    def advantage(self, x):
        """A(s, a): (B, n_actions), the advantage stream before the mean is subtracted."""
        assert self.dueling, "advantage() exists only for the dueling network"
        z2, _ = self._features(np.asarray(x, dtype=self.dtype))
        return affine_forward(z2, self.params["W_a"], self.params["b_a"])[0]


class RMSprop:
    """RMSprop: v <- rho * v + (1 - rho) * g^2;  theta <- theta - lr * g / (sqrt(v) + eps).

    Updates the parameter arrays in place; v starts at 0.
    """

    def __init__(self, params, lr=1e-4, rho=0.9, eps=1e-8):
        self.params, self.lr, self.rho, self.eps = params, lr, rho, eps
        self.v = {k: np.zeros_like(p) for k, p in params.items()}

    def step(self, grads):
        """One update of every parameter k from its gradient grads[k] (same shapes)."""
        # EXERCISE 6: RMSprop step (paper section III-C; Tieleman and Hinton 2012)
        for k, g in grads.items():
            v = self.v[k]
            v *= self.rho
            v += (1 - self.rho) * g * g
            self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)
        # END EXERCISE


def copy_params(target, source):
    """theta^- <- theta: a hard copy into the target network's arrays."""
    for k, p in source.items():
        target[k][...] = p


def soft_update(target, source, tau):
    """theta^- <- tau * theta + (1 - tau) * theta^- (Lillicrap et al. 2016; the paper's rate 0.01)."""
    for k, p in source.items():
        target[k] *= 1 - tau
        target[k] += tau * p
