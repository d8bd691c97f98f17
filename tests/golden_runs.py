"""The golden cases' act half: each exercise's inputs drawn, and the code run on them.

make_exN(rng) draws exercise N's cases (a list of dicts of arrays), run_exN(case) runs the
exercise's code on one case's inputs and returns its outputs (a dict of arrays). The grade runs
run_exN in the student's process (tests/student.py) and compares on its own side with the
stored outputs (tests/golden.py), which never reach the student's process.

    outputs = run_ex1(golden.load(1)[0][0])
"""

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the teaching modules

from agent import Config, DQNAgent  # noqa: E402
from env import GridWorld  # noqa: E402
from golden import COURSES, KIND_NAMES, RULE_CODES, SCENARIOS, STEPS, listed, put_list  # noqa: E402
from network import (  # noqa: E402
    RMSprop,
    affine_backward,
    dueling_backward,
    dueling_forward,
    relu_backward,
)
from standins import StandInTree, Traffic, tree_with  # noqa: E402
from sumtree import PrioritizedReplayBuffer, SumTree  # noqa: E402


# ------------------------------------------------------------------ exercise 1


def make_ex1(rng):
    """SumTree(capacity) and 2-4 calls of update (scalar index, batch, repeats, one priority for
    many leaves) or of _set as the memory calls it (one 0-d leaf; a batch without dedupe).
    """
    capacities = [1, 2, 3, 5, 6, 7, 9, 11, 12, 13, 17, 20, 25, 31, 33, 4, 8, 16, 3, 10, 6, 19]
    kinds = ["scalar", "batch", "repeats", "broadcast", "add", "no-dedupe"]
    cases = []
    for i, capacity in enumerate(capacities):
        calls = [kinds[(i + j) % len(kinds)] for j in range(int(rng.integers(2, 5)))]
        idx, p = [], []
        for kind in calls:
            k = int(rng.integers(1, 2 * capacity + 2))
            if kind in ("scalar", "add"):
                idx.append(rng.integers(capacity))
                p.append(rng.random() * 3)
            elif kind == "batch" or kind == "no-dedupe":
                idx.append(rng.permutation(capacity)[: min(k, capacity)])
                p.append(rng.random(len(idx[-1])) * 3)
            elif kind == "repeats":
                idx.append(rng.integers(0, capacity, size=k))
                p.append(rng.random(k) * 3)
            else:  # broadcast
                idx.append(rng.integers(0, capacity, size=k))
                p.append(rng.random() * 3)
        case = {"capacity": np.array(capacity), "kinds": np.array(calls)}
        put_list(case, "idx", idx)
        put_list(case, "p", p)
        cases.append(case)
    return cases


def run_ex1(case):
    tree = SumTree(int(case["capacity"]))
    after = []
    for kind, idx, p in zip(case["kinds"], listed(case, "idx"), listed(case, "p")):
        if kind == "scalar":
            tree.update(int(idx), float(p))
        elif kind == "add":
            tree._set(np.asarray(int(idx)), float(p))
        elif kind == "no-dedupe":
            tree._set(idx.copy(), p.copy(), dedupe=False)
        elif kind == "broadcast":
            tree.update(idx, float(p))
        else:
            tree.update(idx, p)
        nodes = tree.nodes.copy()
        nodes[0] = 0.0  # unused
        after.append(nodes)
    return {f"the nodes after call {j + 1} (node 0 unused)": a for j, a in enumerate(after)}


# ------------------------------------------------------------------ exercise 2


def make_ex2(rng):
    """Priorities in steps of 1/4 (sums exact), zeros at the front, the back and in between;
    values on every boundary, at 0 and the total, and between; one scalar value."""
    cases = []
    for i in range(22):
        capacity = int([1, 2, 3, 5, 6, 7, 9, 12, 13, 20, 27, 33, 4, 8][i % 14])
        p = rng.integers(0, 17, size=capacity) / 4
        p[rng.random(capacity) < 0.3] = 0.0
        if i % 3 == 0:
            p[: rng.integers(1, capacity + 1)] = 0.0  # leading zeros
        if i % 3 == 1:
            p[capacity - rng.integers(1, capacity + 1) :] = 0.0  # trailing zeros
        if p.sum() == 0:
            p[rng.integers(capacity)] = 0.25 * rng.integers(1, 17)
        total = p.sum()
        bounds = np.concatenate([[0.0], np.cumsum(p)])
        values = np.concatenate([bounds, rng.random(12) * total, [total]])
        cases.append(
            {"p": p, "values": rng.permutation(values), "scalar": np.array(rng.choice(values))}
        )
    return cases


def run_ex2(case):
    tree = tree_with(case["p"])
    out = {}
    for skip in (False, True):
        v = case["values"].copy()
        out[f"_descend(values, skip_empty={skip})"] = np.asarray(tree._descend(v, skip_empty=skip))
        out[f"values after _descend(skip_empty={skip})"] = v  # the walk must not change them
    out["find(values)"] = np.asarray(tree.find(case["values"].copy()))
    scalar = tree.find(float(case["scalar"]))
    out["find(scalar): the leaf and its number of dimensions"] = np.array(
        [int(scalar), np.ndim(scalar)]
    )
    return out


# ------------------------------------------------------------------ exercise 3


def make_ex3(rng):
    """A memory of a capacity that is not a power of two, full or not; alpha and beta mid-way;
    TD errors as floats, lists and arrays (zero and negative too); samples in a row, beta
    growing to 1."""
    cases = []
    for i in range(22):
        capacity = int([3, 5, 6, 7, 9, 10, 12, 13, 17, 20, 4, 8][i % 12])
        n_stored = capacity if i % 2 else int(rng.integers(1, capacity + 1))
        ops, args = [], []
        for j in range(int(rng.integers(3, 6))):
            if j % 2 == 0:
                kind = ["array", "list", "float"][(i + j) % 3]
                k = 1 if kind == "float" else int(rng.integers(1, n_stored + 1))
                indices = rng.permutation(n_stored)[:k]
                delta = rng.normal(size=k) * 2
                delta[rng.random(k) < 0.2] = 0.0
                ops.append(f"update:{kind}")
                args.append(np.stack([indices.astype(float), delta]))
            else:
                ops.append("sample")
                args.append(np.array([[rng.integers(1, 9)]], dtype=float))
        if "sample" not in ops:
            ops.append("sample")
            args.append(np.array([[4.0]]))
        case = {
            "capacity": np.array(capacity),
            "n_stored": np.array(n_stored),
            "alpha": np.array(rng.choice([0.0, 0.3, 0.6, 0.7, 1.0])),
            "beta": np.array(rng.choice([0.2, 0.4, 0.55, 0.9, 0.97])),
            "beta_increment": np.array(rng.choice([0.0, 0.01, 0.05, 0.2])),
            "priority_eps": np.array(rng.choice([0.01, 0.1, 0.5])),
            "seed": np.array(i),
            "ops": np.array(ops),
        }
        put_list(case, "args", args)
        cases.append(case)
    return cases


def run_ex3(case):
    capacity, n_stored = int(case["capacity"]), int(case["n_stored"])
    buffer = PrioritizedReplayBuffer(
        capacity,
        2,
        alpha=float(case["alpha"]),
        beta=float(case["beta"]),
        beta_increment=float(case["beta_increment"]),
        priority_eps=float(case["priority_eps"]),
        rng=np.random.default_rng(int(case["seed"])),
    )
    buffer.tree = StandInTree(capacity)
    for i in range(n_stored):
        buffer.add(np.full(2, i), i % 4, 0.0, np.zeros(2), False)
    out = {}
    for j, (op, arg) in enumerate(zip(case["ops"], listed(case, "args"))):
        if op == "sample":
            indices, _, w = buffer.sample(int(arg[0, 0]))
            out[f"op {j + 1} ({op}): indices"] = np.asarray(indices)
            out[f"op {j + 1} ({op}): weights"] = np.asarray(w, dtype=float)
            out[f"op {j + 1} ({op}): beta afterwards"] = np.array(buffer.beta)
        else:
            indices, delta = arg[0].astype(int), arg[1]
            kind = op.split(":")[1]
            if kind == "float":
                buffer.update_priorities(int(indices[0]), float(delta[0]))
            elif kind == "list":
                buffer.update_priorities(indices.tolist(), delta.tolist())
            else:
                buffer.update_priorities(indices, delta)
            out[f"op {j + 1} ({op}): the leaves"] = buffer.tree.get(np.arange(capacity)).copy()
    return out


# ------------------------------------------------------------------ exercise 4


def make_ex4(rng):
    """Affine layers of every shape (batch 1, D != M); ReLU inputs with exact zeros."""
    cases = []
    for i in range(22):
        B, D, M = (int(rng.integers(1, 7)), int(rng.integers(1, 8)), int(rng.integers(1, 8)))
        x = rng.normal(size=(B, D))
        x[rng.random((B, D)) < 0.25] = 0.0  # zeros occur: a network with weights 0
        cases.append(
            {
                "x": x,
                "W": rng.normal(size=(D, M)),
                "dout": rng.normal(size=(B, M)),
                "relu_dout": rng.normal(size=(B, D)),
            }
        )
    return cases


def run_ex4(case):
    x, W, dout, relu_dout = (case[k].copy() for k in ("x", "W", "dout", "relu_dout"))
    dx, dW, db = affine_backward(dout, (x, W))
    out = {"affine dx": np.asarray(dx), "affine dW": np.asarray(dW), "affine db": np.asarray(db)}
    out["affine: dout, x, W unchanged"] = np.array(
        [np.array_equal(a, case[k]) for a, k in ((dout, "dout"), (x, "x"), (W, "W"))]
    )
    out["relu dx"] = np.asarray(relu_backward(relu_dout, x))
    out["relu: dout unchanged"] = np.array(np.array_equal(relu_dout, case["relu_dout"]))
    return out


# ------------------------------------------------------------------ exercise 5


def make_ex5(rng):
    """Batches of 1 to 6 states, 2 to 7 actions."""
    cases = []
    for i in range(22):
        B, n = int(rng.integers(1, 7)), int(rng.integers(2, 8))
        cases.append(
            {
                "v": rng.normal(size=(B, 1)),
                "a": rng.normal(size=(B, n)) * 3,
                "dq": rng.normal(size=(B, n)),
            }
        )
    return cases


def run_ex5(case):
    q, cache = dueling_forward(case["v"].copy(), case["a"].copy())
    dv, da = dueling_backward(case["dq"].copy(), cache)
    return {"q": np.asarray(q), "dv": np.asarray(dv), "da": np.asarray(da)}


# ------------------------------------------------------------------ exercise 6


def make_ex6(rng):
    """One to four parameters of several shapes, 1-4 steps in a row, zero gradients too."""
    shapes = [(1,), (3,), (2, 3), (4, 1), (5,), (3, 2)]
    cases = []
    for i in range(22):
        n_params, n_steps = 1 + i % 4, int(rng.integers(1, 5))
        names = [f"p{k}" for k in range(n_params)]
        case = {
            "names": np.array(names),
            "lr": np.array(rng.choice([1e-3, 0.01, 0.1, 0.5])),
            "rho": np.array(rng.choice([0.5, 0.9, 0.99])),
            "eps": np.array(rng.choice([0.0, 1e-8, 0.1])),
            "n_steps": np.array(n_steps),
        }
        for k, name in enumerate(names):
            shape = shapes[int(rng.integers(len(shapes)))]
            case[f"init {name}"] = rng.normal(size=shape)
            for s in range(n_steps):
                g = rng.normal(size=shape)
                if rng.random() < 0.2:
                    g[...] = 0.0
                case[f"grad {name} {s}"] = g
        if case["eps"] == 0:  # a zero gradient with eps 0 would divide 0 by 0
            for key in case:
                if key.startswith("grad") and not case[key].any():
                    case[key] = rng.normal(size=case[key].shape)
        cases.append(case)
    return cases


def run_ex6(case):
    names = [str(n) for n in case["names"]]
    params = {n: case[f"init {n}"].copy() for n in names}
    arrays = dict(params)
    opt = RMSprop(params, lr=float(case["lr"]), rho=float(case["rho"]), eps=float(case["eps"]))
    out = {}
    for s in range(int(case["n_steps"])):
        opt.step({n: case[f"grad {n} {s}"].copy() for n in names})
        for n in names:
            out[f"{n} after step {s + 1}"] = params[n].copy()
            out[f"v[{n}] after step {s + 1}"] = np.asarray(opt.v[n]).copy()
    out["every parameter array updated in place"] = np.array(
        [params[n] is arrays[n] and np.array_equal(arrays[n], params[n]) for n in names]
    )
    return out


# ------------------------------------------------------------------ exercise 7


class ScriptedRng:
    """A generator whose draws are given: random() is `coin`, an integer in [low, high) is
    low + floor(u * (high - low)), so that an action drawn from the wrong range shows.
    """

    def __init__(self, coin, u):
        self.coin, self.u = float(coin), float(u)

    def random(self, size=None):
        assert size is None, "act draws one number at a time"
        return self.coin

    def uniform(self, low=0.0, high=1.0, size=None):
        assert size is None, "act draws one number at a time"
        return low + self.coin * (high - low)

    def integers(self, low, high=None, size=None, endpoint=False):
        assert size is None, "act draws one action at a time"
        low, high = (0, low) if high is None else (low, high)
        high = high + 1 if endpoint else high
        return np.int64(low + math.floor(self.u * (high - low)))

    def choice(self, a, size=None):
        n = a if np.ndim(a) == 0 else len(a)
        k = self.integers(int(n), size=size)
        return k if np.ndim(a) == 0 else np.asarray(a)[k]

    def __getattr__(self, name):
        raise AttributeError(
            f"the test's scripted generator has no {name}(): draw the coin with random() and the "
            "action with integers() (or choice())"
        )


def make_ex7(rng):
    """Plain agents with 3-5 actions at any point of the epsilon schedule (start, mid-way, end,
    past it); coins just below and just above epsilon, greedy calls too."""
    cases = []
    for i in range(22):
        start, end = float(rng.choice([0.5, 0.9, 1.0])), float(rng.choice([0.0, 0.05, 0.1]))
        decay = int(rng.integers(50, 500))
        env_steps = [0, decay // 3, decay // 2, decay, 2 * decay][i % 5]
        eps = start + min(1.0, env_steps / decay) * (end - start)
        n_calls = 6
        coin = np.clip(eps + rng.choice([-0.02, 0.02, -0.3, 0.3], size=n_calls), 0.0, 0.999)
        cases.append(
            {
                "obs_dim": np.array(int(rng.integers(2, 5))),
                "n_actions": np.array(3 + i % 3),
                "epsilon": np.array([start, end, decay, env_steps]),
                "seed": np.array(i),
                "obs": rng.normal(size=(n_calls, 4)),
                "greedy": rng.random(n_calls) < 0.25,
                "coin": coin,
                "u": rng.random(n_calls),
            }
        )
    return cases


def run_ex7(case):
    start, end, decay, env_steps = case["epsilon"]
    cfg = Config(
        epsilon_start=start, epsilon_end=end, epsilon_decay_steps=int(decay), hidden=(8, 8)
    )
    agent = DQNAgent(int(case["obs_dim"]), int(case["n_actions"]), cfg, seed=int(case["seed"]))
    agent.env_steps = int(env_steps)
    actions, kinds = [], []
    for obs, greedy, coin, u in zip(case["obs"], case["greedy"], case["coin"], case["u"]):
        agent.rng = ScriptedRng(coin, u)
        a = agent.act(obs[: int(case["obs_dim"])], greedy=bool(greedy))
        actions.append(int(a))
        kinds.append(type(a).__name__)
    return {"actions": np.array(actions), "types": np.array(kinds)}


# ------------------------------------------------------------------ exercise 8


def make_ex8(rng):
    """Random online and target networks (so states differ), n_step 1 to 5, double or not,
    terminal and non-terminal transitions, batches of 1 to 7."""
    cases = []
    for i in range(24):
        B, obs_dim, n_actions = (int(rng.integers(1, 8)), int(rng.integers(2, 5)), 2 + i % 4)
        cases.append(
            {
                "gamma": np.array(rng.choice([0.5, 0.9, 0.95, 0.99])),
                "n_step": np.array([1, 2, 3, 5][i % 4]),
                "double": np.array(i % 2 == 1),
                "n_actions": np.array(n_actions),
                "seed": np.array(i),
                "reward": rng.choice([-10.0, 0.0, 10.0, 3.5], size=B),
                "next_obs": rng.normal(size=(B, obs_dim)),
                "done": (rng.random(B) < 0.4).astype(float),
            }
        )
    return cases


def run_ex8(case):
    cfg = Config(
        gamma=float(case["gamma"]), n_step=int(case["n_step"]), hidden=(8, 8), dtype="float64"
    )  # float64: a right answer that multiplies in another order agrees to 1e-9
    obs_dim, seed = case["next_obs"].shape[1], int(case["seed"])
    agent = DQNAgent(obs_dim, int(case["n_actions"]), cfg, double=bool(case["double"]), seed=seed)
    noise = np.random.default_rng(seed + 1000)
    for p in agent.target.params.values():  # theta^- != theta, so the two networks disagree
        p += noise.normal(scale=0.5, size=p.shape)
    y = agent.td_target(case["reward"].copy(), case["next_obs"].copy(), case["done"].copy())
    return {"y": np.asarray(y)}


# ------------------------------------------------------------------ exercise 9


def random_map(rng, h, w, land):
    """An h x w map's text with `land` of its cells land and S and G on two cells, or None if
    G cannot be reached from S."""
    grid = np.where(rng.random((h, w)) < land, "#", ".")
    s, g = rng.choice(h * w, size=2, replace=False)
    grid.flat[s], grid.flat[g] = "S", "G"
    text = "\n".join("".join(row) for row in grid)
    try:
        GridWorld(text)
    except ValueError:
        return None
    return text


def make_ex9(rng):
    """Maps of 2-7 rows and columns (rarely square), every setting of collision and edge, every
    action from every open cell: all four edges, obstacles and G."""
    cases = []
    settings = [(c, e) for c in ("stay", "end") for e in ("collide", "stay")]
    while len(cases) < 24:
        h, w = int(rng.integers(2, 8)), int(rng.integers(2, 8))
        if h == w and rng.random() < 0.8:
            continue
        text = random_map(rng, h, w, 0.25)
        if text is None:  # G unreachable: draw again
            continue
        collision, edge = settings[len(cases) % 4]
        cases.append(
            {"map": np.array(text), "collision": np.array(collision), "edge": np.array(edge)}
        )
    return cases


def run_ex9(case):
    env = GridWorld(str(case["map"]), collision=str(case["collision"]), edge=str(case["edge"]))
    rows = []
    for r in range(env.height):
        for c in range(env.width):
            if env.grid[r, c] or (r, c) == env.goal:
                continue
            for action in range(4):
                (nr, nc), reward, terminated = env.move((r, c), action)
                rows.append([r, c, action, nr, nc, reward, bool(terminated)])
    return {"moves": np.array(rows, dtype=float)}


# ------------------------------------------------------------------ exercise 10


def make_ex10(rng):
    """Seas of 1-3 vessels with periods of 2 to 6 (the sea's period their least common
    multiple), G on a lane or not; steps that meet a vessel, swap with one, follow one, wait,
    drift two cells, reach G, come with a bump's -10 and cross the end of the period."""
    cases = []
    while len(cases) < 22:
        h, w = int(rng.integers(3, 7)), int(rng.integers(3, 8))
        tracks = [lane(rng, h, w) for _ in range(int(rng.integers(1, 4)))]
        if not vessels_apart(tracks):
            continue
        goal = rng.choice(tracks[0]) if len(cases) % 4 == 0 else (rng.integers(h), rng.integers(w))
        sea = Traffic(tracks, goal)
        queries = []
        for _ in range(16):
            phase = int(rng.integers(sea.period)) if rng.random() < 0.8 else sea.period - 1
            nxt = (phase + 1) % sea.period
            vessel = rng.integers(len(tracks))
            now, then = (tuple(tracks[vessel][k % len(tracks[vessel])]) for k in (phase, nxt))
            kind = rng.integers(6)
            if kind == 0:  # into the vessel's next cell
                u1 = then
                u0 = near(rng, u1, h, w)
            elif kind == 1:  # a swap with it
                u0, u1 = then, now
            elif kind == 2:  # into the cell it has just left
                u1 = now
                u0 = near(rng, u1, h, w)
            elif kind == 3:  # onto G
                u1 = sea.goal
                u0 = near(rng, u1, h, w)
            else:  # anywhere, drifted two cells or waiting
                u0 = (int(rng.integers(h)), int(rng.integers(w)))
                u1 = near(rng, near(rng, u0, h, w), h, w)
            reward = -10.0 if rng.random() < 0.2 else 0.0
            queries.append([*u0, *u1, phase, reward])
        case = {"goal": np.array(sea.goal), "width": np.array(w), "queries": np.array(queries)}
        put_list(case, "tracks", tracks)
        cases.append(case)
    return cases


def lane(rng, h, w):
    """A vessel's track: back and forth along a straight run of 2-4 cells, or a 2 x 2 loop."""
    if rng.random() < 0.3:
        r, c = int(rng.integers(h - 1)), int(rng.integers(w - 1))
        return np.array([(r, c), (r, c + 1), (r + 1, c + 1), (r + 1, c)])
    length = int(rng.integers(2, 5))
    if rng.random() < 0.5:
        r, c = int(rng.integers(h)), int(rng.integers(max(1, w - length + 1)))
        run = [(r, c + k) for k in range(min(length, w - c))]
    else:
        r, c = int(rng.integers(max(1, h - length + 1))), int(rng.integers(w))
        run = [(r + k, c) for k in range(min(length, h - r))]
    return np.array(run + run[-2:0:-1])


def vessels_apart(tracks):
    """No two vessels in one cell at one phase, and none swap (as Sea refuses)."""
    for k in range(math.lcm(*(len(t) for t in tracks))):  # the sea's period
        cells = [tuple(t[k % len(t)]) for t in tracks]
        before = [tuple(t[(k - 1) % len(t)]) for t in tracks]
        if len(set(cells)) < len(cells):
            return False
        for i in range(len(tracks)):
            for j in range(len(tracks)):
                if i != j and cells[i] == before[j] and cells[j] == before[i]:
                    return False
    return True


def near(rng, cell, h, w):
    """The cell itself or a neighbour on the map."""
    dr, dc = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)][rng.integers(5)]
    return (min(max(cell[0] + dr, 0), h - 1), min(max(cell[1] + dc, 0), w - 1))


def run_ex10(case):
    tracks = [[tuple(c) for c in t] for t in listed(case, "tracks")]
    sea = Traffic(tracks, tuple(case["goal"]))
    rows = []
    for r0, c0, r1, c1, phase, reward in case["queries"]:
        u0, u1 = (int(r0), int(c0)), (int(r1), int(c1))
        (r, c), got, terminated, hit = sea.settle(u0, u1, int(phase), float(reward))
        rows.append([r0, c0, r1, c1, phase, reward, r, c, got, bool(terminated), bool(hit)])
    return {"settle": np.array(rows, dtype=float)}


# ------------------------------------------------------------------ exercise 11


def make_ex11(rng):
    """Maps of 1-9 rows and columns (rarely square), radii 1-4 (windows larger than the map
    too), every cell: all four corners and edges, land next to the edge."""
    cases = []
    while len(cases) < 22:
        h, w = int(rng.integers(1, 10)), int(rng.integers(1, 10))
        if h * w < 2 or (h == w and rng.random() < 0.8):
            continue
        text = random_map(rng, h, w, 0.3)
        if text is None:  # G unreachable: draw again
            continue
        cases.append({"map": np.array(text), "window": np.array(int(rng.integers(1, 5)))})
    return cases


def run_ex11(case):
    env = GridWorld(str(case["map"]), obs="local", window=int(case["window"]))
    rows, cols = np.indices(env.grid.shape)
    return {"windows": env.window(rows, cols)}  # (H, W, 2R + 1, 2R + 1)


# ------------------------------------------------------------------ exercise 12


def _path(vessel, course, pace, n=8):
    """A vessel's next n cells on `course`, `pace` steps a cell (a diagonal as a staircase)."""
    cells, cell, k = [], tuple(vessel), 0
    while len(cells) < n:
        k += 1
        if k % pace == 0:
            dr, dc = course
            if dr and dc:  # a staircase: the row step on odd cells, the column's on even
                step = (dr, 0) if (k // pace) % 2 else (0, dc)
            else:
                step = (dr, dc)
            cell = (cell[0] + step[0], cell[1] + step[1])
        cells.append(cell)
    return cells


def make_ex12(rng):
    """Scenarios near the USV: a vessel within 5 cells on one of eight courses, at full or half
    speed, some leaving the chart; the safe distance 1 or 2; and for `forbidden` every kind of
    obligation with a random move, the vessel's next cell and its bow's cells (reaching the
    move's cell in three cases of four)."""
    cases = []
    for _ in range(20):
        n = SCENARIOS
        usv = rng.integers(0, 12, size=(n, 2))
        offsets = rng.integers(-5, 6, size=(n, 2))
        offsets[np.all(offsets == 0, axis=1)] = (2, 0)  # never the USV's own cell
        cases.append({"usv": usv, "heading": rng.integers(0, 4, size=n), "vessel": usv + offsets,
                      "course": rng.integers(0, 8, size=n), "pace": rng.integers(1, 3, size=n),
                      "gone": rng.integers(1, 12, size=n), "safe": rng.integers(1, 3, size=n),
                      "kind": rng.integers(0, 4, size=n), "h0": rng.integers(0, 4, size=n),
                      "freed": rng.random(n) < 0.5, "step": rng.integers(0, 5, size=n),
                      "after": usv + rng.integers(-2, 3, size=(n, 2)),
                      "back": rng.integers(0, 4, size=n),  # 1-3: the bow reaches the move's cell
                      "hold": rng.random(n) < 0.3})  # fmt: skip
    return cases


def run_ex12(case):
    from beyond import colreg  # a student copy without exercise 12 has no beyond/colreg.py

    kinds, rules = [], []
    for i in range(len(case["usv"])):
        usv = tuple(int(x) for x in case["usv"][i])
        heading = tuple(int(x) for x in STEPS[case["heading"][i]])
        vessel = tuple(int(x) for x in case["vessel"][i])
        course = tuple(int(x) for x in COURSES[case["course"][i]])
        path = _path(vessel, course, int(case["pace"][i]))
        path = path[: int(case["gone"][i])] + [None] * (8 - int(case["gone"][i]))
        kind = colreg.encounter(usv, heading, vessel, course, path, int(case["safe"][i]))
        kinds.append(KIND_NAMES.index(kind))
        step = (0, 0) if case["step"][i] == 4 else tuple(int(x) for x in STEPS[case["step"][i]])
        to = (usv[0] + step[0], usv[1] + step[1])
        back = int(case["back"][i])  # a bow that reaches `to` from `back` cells astern of it
        origin = (to[0] - back * course[0], to[1] - back * course[1]) if back else vessel
        bow = frozenset(_path(origin, course, 1, 4))
        after = tuple(int(x) for x in case["after"][i])
        rule = colreg.forbidden(KIND_NAMES[case["kind"][i]],
                                tuple(int(x) for x in STEPS[case["h0"][i]]),
                                bool(case["freed"][i]), step, to, after, bow,
                                bool(case["hold"][i]))  # fmt: skip
        rules.append(RULE_CODES.index(rule))
    return {"kinds": np.array(kinds), "rules": np.array(rules)}
