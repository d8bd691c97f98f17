"""A catalogue of the classic mistakes students and public implementations make in each exercise.

Each mistake is (exercise, file, what the solution says, what the mistaken solution says, the
mistake in words). The text is replaced inside that exercise's fenced body only (every
occurrence there); tests/test_mistakes.py applies each to a copy of the repository and checks
that the exercise's own tests fail, with a message that says what was expected.

Left out on purpose, since they cannot change any result: N = capacity instead of the number
stored in Eq. (6), or P(j) = p_j without dividing by the total (the batch-max normalisation
cancels every constant factor of N * P(j)), `x >= 0` instead of `x > 0` in the
ReLU backward (a subgradient choice at exactly 0), and dropping the "last index wins" sort in
the tree update (NumPy's fancy assignment keeps the last value of a repeated index anyway).
"""

MISTAKES = [
    # ------------------------------------------------------------ 1: sum tree update
    (
        1,
        "sumtree.py",
        "nodes //= 2  # the parents",
        "nodes = (nodes - 1) // 2",
        "parent index of a 0-based heap (k-1)//2 in a tree whose root is node 1",
    ),
    (
        1,
        "sumtree.py",
        "for _ in range(self.depth):",
        "for _ in range(self.depth - 1):",
        "the walk up stops one level below the root",
    ),
    (
        1,
        "sumtree.py",
        "left[nodes] + right[nodes]",
        "left[nodes] + left[nodes]",
        "a parent summed from its left child twice",
    ),
    (
        1,
        "sumtree.py",
        "nodes = idx + self.size",
        "nodes = idx + self.size - 1",
        "leaves offset by one (size - 1 + i, the 0-based heap's leaf)",
    ),
    (
        1,
        "sumtree.py",
        "tree[node] = p\n",
        "tree[node] += p\n",
        "a leaf gets the new priority added instead of set",
    ),
    # ------------------------------------------------------------ 2: sum tree find
    (
        2,
        "sumtree.py",
        "go_right = v >= left_sum",
        "go_right = v > left_sum",
        "strict comparison: a value on an inner boundary lands one leaf early, 0 walks into an "
        "empty subtree",
    ),
    (
        2,
        "sumtree.py",
        "v = v - left_sum * go_right",
        "v = v",
        "the walk forgets to subtract the left sum when it goes right",
    ),
    (
        2,
        "sumtree.py",
        "node = 2 * node + go_right",
        "node = 2 * node + 1 - go_right",
        "left and right children swapped",
    ),
    (
        2,
        "sumtree.py",
        "go_right &= right[node] > 0",
        "go_right &= right[node] >= 0",
        "skip_empty does not skip: an empty right subtree is entered",
    ),
    (
        2,
        "sumtree.py",
        "return np.asarray(node - self.size)",
        "return np.asarray(node - self.size + 1)",
        "leaf numbers off by one",
    ),
    # ------------------------------------------------------------ 3: priorities and IS weights
    (
        3,
        "sumtree.py",
        "w /= w.max()",
        "w /= (self.n_stored * self.tree.nodes[self.tree.size : self.tree.size + self.n_stored].min()"
        " / total) ** -self.beta",
        "weights divided by the largest weight over the whole memory, not over the batch",
    ),
    (
        3,
        "sumtree.py",
        "** -self.beta",
        "** self.beta",
        "beta with the wrong sign: common transitions get the largest weights",
    ),
    (
        3,
        "sumtree.py",
        "p = (np.abs(delta) + self.priority_eps) ** self.alpha",
        "p = np.abs(delta) + self.priority_eps",
        "a priority without the exponent alpha",
    ),
    (
        3,
        "sumtree.py",
        "p = (np.abs(delta) + self.priority_eps) ** self.alpha",
        "p = np.abs(delta) ** self.alpha",
        "no priority_eps: a transition with delta = 0 is never replayed",
    ),
    (
        3,
        "sumtree.py",
        "np.abs(delta)",
        "delta",
        "a priority from the signed TD error, not its absolute value",
    ),
    # ------------------------------------------------------------ 4: affine and ReLU backward
    (
        4,
        "network.py",
        "return dout * (x > 0)",
        "dout[x <= 0] = 0\n    return dout",
        "ReLU backward modifies its input gradient in place",
    ),
    (
        4,
        "network.py",
        "dW = x.T @ dout",
        "dW = (dout.T @ x).T / len(x)",
        "dW averaged over the batch (the loss already is)",
    ),
    (
        4,
        "network.py",
        "db = dout.sum(axis=0)",
        "db = dout.sum(axis=1)",
        "db summed over the wrong axis",
    ),
    (
        4,
        "network.py",
        "dx = dout @ W.T",
        "dx = dout @ W.T * (x > 0)",
        "affine backward applies a ReLU mask that belongs to the next layer",
    ),
    # ------------------------------------------------------------ 5: dueling head
    (
        5,
        "network.py",
        "q = v + (a - a.mean(axis=1, keepdims=True))",
        "q = v + a",
        "Q = V + A without the mean (the paper's Eq. 4 as written)",
    ),
    (
        5,
        "network.py",
        "a.mean(axis=1, keepdims=True)",
        "a.mean(axis=0, keepdims=True)",
        "the mean over the batch instead of over actions",
    ),
    (
        5,
        "network.py",
        "da = dq - dv / n",
        "da = dq",
        "the backward forgets that A enters its own mean",
    ),
    (
        5,
        "network.py",
        "dv = dq.sum(axis=1, keepdims=True)",
        "dv = dq.mean(axis=1, keepdims=True)",
        "dV as the mean of dQ over actions instead of the sum",
    ),
    # ------------------------------------------------------------ 6: RMSprop
    (
        6,
        "network.py",
        "np.sqrt(v) + self.eps",
        "np.sqrt(v + self.eps)",
        "TensorFlow's form, eps inside the square root (the code commits to eps outside)",
    ),
    (
        6,
        "network.py",
        "v += (1 - self.rho) * g * g",
        "v += g * g",
        "the running mean square without the (1 - rho) factor",
    ),
    (6, "network.py", "v *= self.rho", "v *= 1 - self.rho", "rho and 1 - rho swapped"),
    (
        6,
        "network.py",
        "self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)",
        "self.params[k] = self.params[k] - self.lr * g / (np.sqrt(v) + self.eps)",
        "the parameters rebound instead of updated in place: the network never changes",
    ),
    (
        6,
        "network.py",
        "v *= self.rho\n",
        "v = v * self.rho\n",
        "the mean square rebound instead of updated in place: it is never remembered",
    ),
    # ------------------------------------------------------------ 7: epsilon-greedy
    (
        7,
        "agent.py",
        "self.rng.random() < self.epsilon",
        "self.rng.random() > self.epsilon",
        "the comparison reversed: random with probability 1 - epsilon",
    ),
    (
        7,
        "agent.py",
        "np.argmax(self.q_values(obs)[0])",
        "np.argmin(self.q_values(obs)[0])",
        "the greedy action is the worst one",
    ),
    (7, "agent.py", "if not greedy and", "if", "greedy=True still explores"),
    (
        7,
        "agent.py",
        "self.rng.integers(self.n_actions)",
        "self.rng.integers(self.n_actions - 1)",
        "the last action is never chosen at random",
    ),
    (
        7,
        "agent.py",
        "self.rng.random() < self.epsilon",
        "np.random.random() < self.epsilon",
        "the exploration coin drawn from NumPy's global generator, not the agent's seeded one",
    ),
    # ------------------------------------------------------------ 8: TD target
    (
        8,
        "agent.py",
        " * (1.0 - done)",
        "",
        "no terminal masking: the target point's value bootstraps",
    ),
    (
        8,
        "agent.py",
        "a_next = np.argmax(self.online.forward(next_obs), axis=1)",
        "a_next = np.argmax(q_next, axis=1)",
        "double DQN that picks a' with the target network (plain DQN)",
    ),
    (
        8,
        "agent.py",
        "q_next = self.target.forward(next_obs)",
        "q_next = self.online.forward(next_obs)",
        "the target evaluated with the online network",
    ),
    (8, "agent.py", "gamma_n * ", "", "no discount"),
    # ------------------------------------------------------------ 9: the environment's step
    (
        9,
        "env.py",
        "return position, REWARD_COLLISION",
        "return (r, c), REWARD_COLLISION",
        "a collision moves the USV into the obstacle",
    ),
    (
        9,
        "env.py",
        "return (r, c), REWARD_GOAL, True",
        "return (r, c), REWARD_GOAL, False",
        "arriving at the target point does not end the episode",
    ),
    (
        9,
        "env.py",
        "return position, REWARD_STEP, False  # off the edge",
        "return position, REWARD_COLLISION, False  # off the edge",
        "edge='stay' punishes leaving the map as a collision",
    ),
    (
        9,
        "env.py",
        'if self.edge == "collide":',
        "if False:",
        "edge='collide' lets the USV leave the map for free",
    ),
    (9, "env.py", 'self.collision == "end"', "False", "collision='end' does not end the episode"),
    # ------------------------------------------------------------ 10: vessels in the step
    (
        10,
        "sea.py",
        "u1 in self.occupied[nxt]",
        "u1 in self.occupied[phase]",
        "the USV's new cell checked against where the vessels were, not where they move to",
    ),
    (
        10,
        "sea.py",
        "swapped = self.came_from[nxt].get(u0) == u1",
        "swapped = False",
        "no swap check: USV and vessel pass through each other unharmed",
    ),
    (
        10,
        "sea.py",
        "self.came_from[nxt].get(u0) == u1",
        "self.came_from[nxt].get(u1) == u0",
        "the swap rule turned round: following a vessel into the cell it left is a collision",
    ),
    (
        10,
        "sea.py",
        "if u1 in self.occupied[nxt] or swapped:",
        "if (u1 in self.occupied[nxt] or swapped) and u1 != self.goal:",
        "G checked before the vessels: a collision on arrival counts as reaching G",
    ),
    (
        10,
        "sea.py",
        "nxt = (phase + 1) % self.period",
        "nxt = phase + 1",
        "the phase does not wrap round the period",
    ),
    (
        10,
        "sea.py",
        "(REWARD_GOAL if reward != REWARD_COLLISION else reward)",
        "REWARD_GOAL",
        "a bump earlier in the step is forgotten when the current then sets the USV onto G",
    ),
]
