"""A catalogue of the classic mistakes students and public implementations make in each exercise.

Each mistake is (exercise, file, what the solution says, what the mistaken solution says, the
mistake in words). The text is replaced inside that exercise's fenced body only (every
occurrence there); tests/test_mistakes.py applies each to a copy of the repository and checks
that the exercise's own tests fail, with a message that says what was expected.

The entries after "golden:" in each exercise are mistakes the hand-computed tests alone miss,
each on a path of the solution that only the golden cases (tests/golden.py) take: several
parameters, every edge of a non-square map, n_step > 1, capacities that are not powers of two,
a scalar input, consecutive calls, mid-schedule epsilon, several vessels.

Left out on purpose, since they cannot change any result: N = capacity instead of the number
stored in Eq. (6), or P(j) = p_j without dividing by the total (the batch-max normalisation
cancels every constant factor of N * P(j)), and dropping the "last index wins" sort in the tree
update (NumPy's fancy assignment keeps the last value of a repeated index anyway). The ReLU
backward at exactly x = 0 is pinned to 0 (the docstring's `x > 0`, PyTorch's and cs231n's
convention), so `x >= 0` is a mistake here: zero inputs do occur (a network whose weights are 0).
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
        "tree[nodes] = p\n",
        "tree[nodes] += p\n",
        "a leaf gets the new priority added instead of set",
    ),
    # golden:
    (
        1,
        "sumtree.py",
        "for _ in range(self.depth):",
        "for _ in range(int(np.log2(self.capacity))):",
        "the depth rounded down from log2(capacity): a capacity that is not a power of two "
        "stops the walk below the root",
    ),
    (
        1,
        "sumtree.py",
        "nodes = idx + self.size",
        "nodes = idx + self.capacity",
        "a leaf at capacity + i: right only when the capacity is a power of two",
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
    (
        2,
        "sumtree.py",
        "return np.asarray(node - self.size)",
        "return node - self.size",
        "a 0-d value walks to a NumPy integer, not a 0-d array: find cannot assign into it",
    ),
    # golden:
    (
        2,
        "sumtree.py",
        "if skip_empty:",
        "if not skip_empty:",
        "skip_empty turned round: the ordinary walk skips empty subtrees, the careful one does not",
    ),
    (
        2,
        "sumtree.py",
        "go_right &= right[node] > 0",
        "go_right = right[node] > 0",
        "with skip_empty the walk goes right wherever the right sum is not 0, whatever v is",
    ),
    (
        2,
        "sumtree.py",
        "v = v - left_sum * go_right",
        "v -= left_sum * go_right",
        "the walk subtracts in place, changing the caller's values (find walks them again)",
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
    # golden:
    (
        3,
        "sumtree.py",
        "priority = self.tree.nodes[self.tree.size + indices]",
        "priority = self.tree.nodes[self.tree.capacity + indices]",
        "leaf j read at capacity + j: right only when the capacity is a power of two",
    ),
    (
        3,
        "sumtree.py",
        "p = (np.abs(delta) + self.priority_eps) ** self.alpha",
        "p = np.array([(abs(d) + self.priority_eps) ** self.alpha for d in delta])",
        "a loop over the TD errors: one TD error given as a number fails",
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
    # golden:
    (
        4,
        "network.py",
        "return dout * (x > 0)",
        "return dout * (x >= 0)",
        "the gradient passed at x = 0 (the code pins 0 there, as the docstring says)",
    ),
    (
        4,
        "network.py",
        "return dout * (x > 0)",
        "return dout * (x[0] > 0)",
        "the mask of the batch's first input used for every row",
    ),
    (
        4,
        "network.py",
        "return dout * (x > 0)",
        "return np.maximum(dout, 0) * (x > 0)",
        "the ReLU applied to the gradient too: negative gradients are dropped",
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
    # golden:
    (
        5,
        "network.py",
        "n = a.shape[1]",
        "n = 4",
        "four actions hard-coded in the backward's 1/n (the paper's four; STAY makes five)",
    ),
    (
        5,
        "network.py",
        "a.mean(axis=1, keepdims=True)",
        "a.sum(axis=1, keepdims=True) / 4",
        "the mean advantage as the sum over four actions",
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
    # golden:
    (
        6,
        "network.py",
        "            self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)\n",
        "            self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)\n            return\n",
        "a return inside the loop: only the first parameter is updated",
    ),
    (
        6,
        "network.py",
        "            self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)\n",
        "        self.params[k] -= self.lr * g / (np.sqrt(v) + self.eps)\n",
        "the update outside the loop: only the last parameter moves",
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
    # golden:
    (
        7,
        "agent.py",
        "self.rng.random() < self.epsilon",
        "self.rng.random() < self.config.epsilon_start",
        "epsilon never decays: the schedule's start is used throughout",
    ),
    (
        7,
        "agent.py",
        "self.rng.random() < self.epsilon",
        "self.rng.random() < self.config.epsilon_end",
        "epsilon at the schedule's end from the first step",
    ),
    (
        7,
        "agent.py",
        "return int(np.argmax(self.q_values(obs)[0]))",
        "return np.argmax(self.q_values(obs)[0])",
        "the greedy branch returns a NumPy integer, not a Python int",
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
    # golden:
    (
        8,
        "agent.py",
        "gamma_n = self.config.gamma**self.config.n_step",
        "gamma_n = self.config.gamma",
        "n-step returns bootstrapped with gamma instead of gamma^n",
    ),
    (
        8,
        "agent.py",
        "a_next = np.argmax(q_next, axis=1)",
        "a_next = np.argmax(q_next)",
        "argmax without axis=1: one flat index over the whole batch",
    ),
    (
        8,
        "agent.py",
        "a_next = np.argmax(self.online.forward(next_obs), axis=1)",
        "a_next = np.argmax(self.online.forward(next_obs))",
        "double DQN's argmax without axis=1",
    ),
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
    (
        9,
        "env.py",
        'self.collision == "end"',
        "False",
        "collision='end' does not end the episode",
    ),
    # golden:
    (
        9,
        "env.py",
        "0 <= c < self.width",
        "0 <= c < self.height",
        "the column checked against the height: right on square maps only",
    ),
    (
        9,
        "env.py",
        "0 <= r < self.height",
        "0 <= r <= self.height",
        "off by one at the bottom edge",
    ),
    (
        9,
        "env.py",
        '# the edge of the chart is a shore, like a black block\n                return position, REWARD_COLLISION, self.collision == "end"',
        "# the edge of the chart is a shore, like a black block\n                return position, REWARD_COLLISION, False",
        "collision='end' ends the episode at obstacles but not at the edge",
    ),
    # ------------------------------------------------------------ 10: vessels in the step
    (
        10,
        "beyond/sea.py",
        "u1 in self.occupied[nxt]",
        "u1 in self.occupied[phase]",
        "the USV's new cell checked against where the vessels were, not where they move to",
    ),
    (
        10,
        "beyond/sea.py",
        "swapped = came_from.get(u0) == via or came_from.get(via) == u1",
        "swapped = False",
        "no swap check: USV and vessel pass through each other unharmed",
    ),
    (
        10,
        "beyond/sea.py",
        "came_from.get(u0) == via or came_from.get(via) == u1",
        "came_from.get(via) == u0 or came_from.get(u1) == via",
        "the swap rule turned round: following a vessel into the cell it left is a collision",
    ),
    (
        10,
        "beyond/sea.py",
        "came_from.get(u0) == via or came_from.get(via) == u1",
        "came_from.get(u0) == u1",
        "the swap checked only between the end points: a vessel passing through the USV on the "
        "drift's leg is missed",
    ),
    (
        10,
        "beyond/sea.py",
        "        via = u1 if via is None else via\n",
        "        via = u1\n",
        "the cell between the own move and the drift ignored (via taken as u1)",
    ),
    (
        10,
        "beyond/sea.py",
        "if u1 in self.occupied[nxt] or swapped:",
        "if (u1 in self.occupied[nxt] or swapped) and u1 != self.goal:",
        "G checked before the vessels: a collision on arrival counts as reaching G",
    ),
    (
        10,
        "beyond/sea.py",
        "nxt = (phase + 1) % self.period",
        "nxt = phase + 1",
        "the phase does not wrap round the period",
    ),
    (
        10,
        "beyond/sea.py",
        "(REWARD_GOAL if reward != REWARD_COLLISION else reward)",
        "REWARD_GOAL",
        "a bump earlier in the step is forgotten when the current then sets the USV onto G",
    ),
    # golden:
    (
        10,
        "beyond/sea.py",
        "swapped = came_from.get(u0) == via or came_from.get(via) == u1",
        "swapped = u0 in self.occupied[nxt] and via in self.occupied[phase]",
        "a swap told from the sets of cells, not from one vessel's own move",
    ),
    (
        10,
        "beyond/sea.py",
        "if u1 in self.occupied[nxt] or swapped:",
        "if u1 == next(iter(self.occupied[nxt])) or swapped:",
        "only one vessel's cell checked: the sea has one vessel",
    ),
    # ------------------------------------------------------------ 11: the window
    (
        11,
        "env.py",
        "np.pad(self.grid, R, constant_values=True)",
        "np.pad(self.grid, R, constant_values=False)",
        "the padding beyond the map's edge read as open water",
    ),
    (
        11,
        "env.py",
        "side = 2 * R + 1",
        "side = 2 * R",
        "an off-by-one window: 2R cells a side, the USV off its middle",
    ),
    (
        11,
        "env.py",
        "views[np.asarray(row), np.asarray(col)]",
        "views[np.asarray(col), np.asarray(row)]",
        "rows and columns swapped",
    ),
    (
        11,
        "env.py",
        "np.pad(self.grid, R, constant_values=True)",
        "np.pad(self.grid, R - 1, constant_values=True)",
        "the map padded by R - 1: the window shifted one cell up and left",
    ),
    # golden:
    (
        11,
        "env.py",
        "return views[np.asarray(row), np.asarray(col)].astype(np.float64)",
        "return views[np.asarray(row), np.asarray(col)].swapaxes(-1, -2).astype(np.float64)",
        "the window transposed: its rows are the map's columns",
    ),
    # ------------------------------------------------------------ 12: rules of the road
    (
        12,
        "beyond/colreg.py",
        "from_starboard = side > 0 or (side == 0 and dot(course, starboard(heading)) < 0)",
        "from_starboard = side < 0 or (side == 0 and dot(course, starboard(heading)) > 0)",
        "port and starboard swapped: the USV gives way to a vessel on its port side",
    ),
    (
        12,
        "beyond/colreg.py",
        "if cheb(usv, vessel) > RANGE or not at_risk(usv, heading, vessel, path, safe):",
        "if cheb(usv, vessel) > RANGE:",
        "no risk asked: every vessel within range is an encounter",
    ),
    (
        12,
        "beyond/colreg.py",
        'return "head-on" if ahead > 0 and abs(side) <= 1 else "none"',
        'return "head-on" if ahead > 0 else "none"',
        "head-on however far aside: a vessel passing two columns off must be passed port to port",
    ),
    (
        12,
        "beyond/colreg.py",
        'return "overtaking" if ahead > 0 else "none"',
        'return "overtaking"',
        "overtaking a vessel astern of the USV",
    ),
    (
        12,
        "beyond/colreg.py",
        "if dot(d, h0) <= 0 and dot(d, starboard(h0)) >= 0:  # abeam on the wrong side",
        "if dot(d, h0) < 0 and dot(d, starboard(h0)) >= 0:  # abeam on the wrong side",
        "the passing side judged only once the vessel is astern, not when it comes abeam",
    ),
    (
        12,
        "beyond/colreg.py",
        "if step == port or not (freed or hold_unsafe or step == tuple(h0)):",
        "if step == port or not (freed or hold_unsafe or step in (tuple(h0), (0, 0))):",
        "standing on by stopping: Rule 17 asks for course and speed",
    ),
    (
        12,
        "beyond/colreg.py",
        "if step == port or not (freed or hold_unsafe or step == tuple(h0)):",
        "if not (freed or hold_unsafe or step == tuple(h0)):",
        "freed, the stand-on USV turns to port for a vessel on its port side (Rule 17(c))",
    ),
    (
        12,
        "beyond/colreg.py",
        "return RULES[kind] if to in bow else None",
        "return RULES[kind] if to in bow and step == (-1, 0) else None",
        "crossing ahead of the bow counted only when heading up, not at any heading",
    ),
]

# Wrong planners and wrong rules of the sea that the sea's and the planner's own tests must
# catch (tests/test_mistakes.py runs tests/test_plan.py and tests/test_sea.py on each): (file,
# what the code says, what the mutant says, the mistake in words). Each text occurs once in
# its file.
PLANNER_MUTANTS = [
    (
        "beyond/plan.py",
        "                        outcomes = sea.outcomes((r, c), phase, a)\n",
        "                        outcomes = [(p, u, 0.0 if hit else w, d and not hit, False)\n"
        "                                    for p, u, w, d, hit in sea.outcomes((r, c), phase, a)]\n",
        "a planner that sails through vessels (a vessel's cell is open water to it)",
    ),
    (
        "beyond/plan.py",
        "usable = (self.prob >= 1.0 if certain else self.prob > 0.0) & (self.reward >= 0)",
        "usable = self.prob >= 1.0 if certain else self.prob > 0.0",
        "a planner that counts bumps (-10) as waits",
    ),
    (
        "beyond/sea.py",
        " or came_from.get(via) == u1  # a swap on either leg",
        "  # a swap on the own move's leg only",
        "no swap on the drift's leg: a current carries the USV through a vessel unharmed",
    ),
    (
        "beyond/plan.py",
        "self.arrive[s, a, k] = done and rew > 0",
        "self.arrive[s, a, k] = done and not hit and cell == sea.goal",
        "arrival told from the cell, not the reward: a bump and then a drift onto G is a success",
    ),
    (
        "beyond/plan.py",
        "self.viable = np.isfinite(self.time_expanded_bfs(certain=False)) & self.open",
        "self.viable = self.open",
        "every open state counted viable",
    ),
]
