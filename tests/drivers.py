"""The act halves of the lab's tests: each builds an exercise's inputs, calls the student's code
and returns what came out, as plain data (numbers, arrays, strings, lists, tuples, dicts).

The check halves, the tests of tests/test_exercises.py, compare what came out with what is
expected; they reach these functions through tests/student.py, so that when the teacher grades,
these run in the student's own process and the expected values stay on the other side. A
function here holds inputs and calls, never an expected value.

    nodes_and_totals = ex1_update_by_hand()
"""

import numpy as np

from agent import Config, DQNAgent
from env import GridWorld
from network import RMSprop, affine_backward, dueling_backward, dueling_forward, relu_backward
from standins import StandInTree, Traffic, ferry, tree_with
from sumtree import PrioritizedReplayBuffer, SumTree


def as_returned(value):
    """What a call returned, told as plain data: whether it was an array, and its value."""
    return {"array": isinstance(value, np.ndarray), "value": np.asarray(value)}


# ------------------------------------------------------------------ exercise 1: tree update
def ex1_update_by_hand():
    """SumTree(4) after update(0..3, [1, 2, 3, 4]), then after update(2, 0.5)."""
    tree = SumTree(4)
    tree.update(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    first = (tree.nodes.copy(), tree.total)
    tree.update(2, 0.5)
    return {"nodes": [first[0], tree.nodes.copy()], "total": [first[1], tree.total]}


def ex1_deep_tree():
    """A tree of 3000 after one update of every leaf and 20 batch updates of 64."""
    rng = np.random.default_rng(0)
    tree = SumTree(3000)  # not a power of two: 4096 leaf slots, the last 1096 stay 0
    tree.update(np.arange(3000), rng.random(3000))
    for _ in range(20):
        tree.update(rng.integers(0, 3000, 64), rng.random(64))
    return {"nodes": tree.nodes.copy(), "size": tree.size, "total": tree.total}


def ex1_repeated_index():
    tree = SumTree(4)
    tree.update(np.array([1, 1, 1]), np.array([5.0, 6.0, 7.0]))
    return {"nodes": tree.nodes.copy(), "total": tree.total}


# ------------------------------------------------------------------ exercise 2: tree find
def ex2_descend(priorities, values):
    """tree._descend(values) on a tree whose sums the stand-in set."""
    return as_returned(tree_with(priorities)._descend(np.asarray(values).copy()))


def ex2_find(priorities, values):
    return as_returned(tree_with(priorities).find(values))


def ex2_find_deep():
    """2000 values found in a tree of 3000 random priorities, some 0."""
    rng = np.random.default_rng(1)
    p = rng.random(3000) * (rng.random(3000) > 0.1)
    tree = tree_with(p)
    values = rng.random(2000) * tree.total
    return {"p": p, "values": values, "leaves": np.asarray(tree.find(values))}


# ------------------------------------------------------------------ exercise 3: PER (Eqs. 5-6)
def per_buffer(capacity, **kwargs):
    """A full PrioritizedReplayBuffer on the stand-in tree (exercise 3 needs no exercise 1)."""
    buffer = PrioritizedReplayBuffer(capacity, 2, rng=np.random.default_rng(0), **kwargs)
    buffer.tree = StandInTree(capacity)
    for _ in range(capacity):
        buffer.add(np.zeros(2), 0, 0.0, np.zeros(2), False)
    return buffer


def ex3_priorities(capacity, deltas, **kwargs):
    buffer = per_buffer(capacity, **kwargs)
    buffer.update_priorities(np.arange(len(deltas)), np.asarray(deltas))
    return buffer.tree.get(np.arange(len(deltas)))


def ex3_sample(capacity, priorities, batch, **kwargs):
    """sample(batch) with the stand-in tree's leaves set to `priorities`."""
    buffer = per_buffer(capacity, **kwargs)
    buffer.tree.update(np.arange(len(priorities)), priorities)
    indices, _, w = buffer.sample(batch)
    return {"indices": np.asarray(indices), "w": np.asarray(w), "beta": buffer.beta}


# ------------------------------------------------------------------ exercise 4: backward
def ex4_affine_backward(dout, x, W):
    return tuple(np.asarray(g) for g in affine_backward(dout, (x, W)))


def ex4_relu_backward(dout, x):
    dx = relu_backward(dout, x)
    return {"dx": np.asarray(dx), "dout": dout}


# ------------------------------------------------------------------ exercise 5: dueling
def ex5_dueling_forward(v, a):
    """dueling_forward(v, a), which must be a pair (q, cache)."""
    out = dueling_forward(v, a)
    if not (isinstance(out, tuple) and len(out) == 2):
        return {"pair": False, "text": str(out)[:120]}
    return {"pair": True, "q": np.asarray(out[0])}


def ex5_dueling_backward(v, a, dq):
    _, cache = dueling_forward(v, a)
    return tuple(np.asarray(g) for g in dueling_backward(dq, cache))


def ex5_dueling_forward_many(vs, As):
    """Q of each pair (v, a): the forward at the points of a finite difference."""
    return [np.asarray(dueling_forward(v, a)[0]) for v, a in zip(vs, As)]


# ------------------------------------------------------------------ exercise 6: RMSprop
def ex6_rmsprop_two_steps():
    """RMSprop(lr 0.1, rho 0.9, eps 0) on w = [1], a step with g = 2, then one with g = -1."""
    w = np.array([1.0])
    params = {"w": w}
    opt = RMSprop(params, lr=0.1, rho=0.9, eps=0.0)
    opt.step({"w": np.array([2.0])})
    first = {"v": float(opt.v["w"][0]), "w": float(params["w"][0])}
    opt.step({"w": np.array([-1.0])})
    return {"first": first, "w": float(params["w"][0]), "same": params["w"] is w,
            "original": float(w[0])}  # fmt: skip


def ex6_rmsprop_eps():
    params = {"w": np.array([0.0])}
    opt = RMSprop(params, lr=1.0, rho=0.9, eps=0.1)
    opt.step({"w": np.array([1.0])})
    return float(params["w"][0])


# ------------------------------------------------------------------ exercise 7: epsilon-greedy
def plain_agent(epsilon, q_row):
    """A plain (not dueling) agent with constant epsilon whose Q is q_row in every state."""
    cfg = Config(epsilon_start=epsilon, epsilon_end=epsilon)
    agent = DQNAgent(2, len(q_row), cfg, seed=0)
    for p in agent.online.params.values():
        p[...] = 0.0
    agent.online.params["b3"][...] = q_row
    return agent


def ex7_actions(epsilon, q_row, calls, greedy=False, agents=1):
    """The actions of `calls` calls of act on a zero state, for each of `agents` fresh agents,
    and whether each was a Python int."""
    runs = []
    for _ in range(agents):
        agent = plain_agent(epsilon, q_row)
        runs.append([agent.act(np.zeros(2), greedy=greedy) for _ in range(calls)])
    ints = all(isinstance(a, int) for run in runs for a in run)
    return {"runs": [[int(a) for a in run] for run in runs], "ints": ints}


# ------------------------------------------------------------------ exercise 8: TD target
def ex8_td_target(q_next, rewards, next_obs, done, double=False, online=None):
    """td_target of an agent (gamma 0.9) whose target network gives q_next in every state (and
    whose online network gives `online`, if given)."""
    agent = DQNAgent(2, len(q_next), Config(gamma=0.9), double=double, seed=0)
    for net, row in ((agent.target, q_next), (agent.online, online)):
        if row is not None:
            for p in net.params.values():
                p[...] = 0.0
            net.params["b3"][...] = row
    return np.asarray(agent.td_target(rewards, next_obs, done))


# ------------------------------------------------------------------ exercise 9: env step
def ex9_move(text, position, action, **kwargs):
    return tuple(GridWorld(text, **kwargs).move(position, action))


# ------------------------------------------------------------------ exercise 10: sea.Sea.settle
def ex10_settle(u0, u1, phase, tracks=None, goal=None, **kwargs):
    """settle on the one-ferry sea (or on a Traffic of `tracks` and `goal`), or the words of
    the IndexError a phase past the period raises."""
    sea = ferry() if tracks is None else Traffic(tracks, goal=goal)
    try:
        return sea.settle(u0, u1, phase, **kwargs)
    except IndexError as e:
        return f"IndexError ({e})"


# ------------------------------------------------------------------ exercise 11: GridWorld.window
def ex11_window(text, radius, rows, cols):
    """GridWorld(text, obs="local", window=radius).window(rows, cols), or the words of the
    IndexError a window off the padded map raises (the env asks for every cell's window when
    it is built), so that the assertion, not the error, tells the student what was expected."""
    try:
        return np.asarray(GridWorld(text, obs="local", window=radius).window(rows, cols))
    except IndexError as e:
        return f"IndexError ({e})"


# ------------------------------------------------------------------ exercise 12: rules of the road
def colreg():
    """beyond/colreg.py, imported when a test of exercise 12 runs (a copy without it skips)."""
    from beyond import colreg as module

    return module


def ex12_encounter(usv, heading, vessel, course, path, safe):
    return colreg().encounter(usv, heading, vessel, course, path, safe)


def ex12_starboard(heading):
    return colreg().starboard(heading)


def ex12_forbidden(kind, heading, freed, step, to, after, bow, hold_unsafe):
    return colreg().forbidden(kind, heading, freed, step, to, after, frozenset(bow), hold_unsafe)
