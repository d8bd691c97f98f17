"""How fast is each piece, as ratios measured in one process (absolute times on shared machines vary).

    python benchmarks/speed.py            # the full table, written to benchmarks/results.json
    python benchmarks/speed.py --quick    # tiny sizes, a few seconds (what the tests run)

1. SumTree find + update of a batch of 64 at growing capacities: the cost should grow like log N.
2. PrioritizedReplayBuffer.sample(64) + update_priorities against the per-sample Python-loop sum
   tree of most tutorials (benchmarks/reference.py): one descent and one walk up per transition.
3. agent.learn() against the bare network work inside it (forward of the batch through the
   online and target networks, one backward, one RMSprop step, timed alone).
4. Environment steps per second, alone and inside the training loop, and the wall time of
   `python train.py --map 2 --algo dueling` to convergence; a dynamic sea's step (beyond/sea.py, vessels
   and a random current) against a static step on the same map (target <= 1.5x).
5. Peak memory (VmHWM of /proc/self/status) of a short training run, for growing replay memories.

Every time is the median of `repeats` timings, each of `number` calls, after a warm-up.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as train.py: tiny matrices, no BLAS threads
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agent import Config, DQNAgent
from env import GridWorld
from beyond.sea import Sea, parse_sea
from loop import train
from study.recipe import build_run
from reference import ReferencePrioritizedBuffer, ReferenceSumTree
from sumtree import PrioritizedReplayBuffer, SumTree

BATCH = 64


def median_time(fn, number, repeats, warmup=3):
    """Median seconds per call of fn() over `repeats` timings of `number` calls each."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times))


# ------------------------------------------------------------------------- measurements
def bench_sumtree(capacities, number, repeats):
    """Seconds per find + update of a batch of 64, per capacity."""
    rng = np.random.default_rng(0)
    out = {}
    for capacity in capacities:
        tree = SumTree(capacity)
        tree.update(np.arange(capacity), rng.random(capacity) + 0.01)
        fractions = rng.random(BATCH)  # of the current total: updates change it
        priorities = rng.random(BATCH) + 0.01

        def step():
            idx = tree.find(fractions * tree.total)
            tree.update(idx, priorities)

        out[capacity] = median_time(step, number, repeats)
    return out


def filled(buffer, n, rng):
    for _ in range(n):
        buffer.add(rng.random(2), rng.integers(4), 0.0, rng.random(2), False)
    return buffer


def interleaved(fns, number, repeats, warmup=3):
    """median_time for several functions, timed in turn, so that machine drift hits all alike."""
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            times[name].append((time.perf_counter() - t0) / number)
    return {name: float(np.median(t)) for name, t in times.items()}


def bench_replay(capacity, number, repeats):
    """Seconds per sample(64) + update_priorities, ours and the per-sample reference; and the
    tree walks alone (find + update of 64), SumTree against ReferenceSumTree."""
    rng = np.random.default_rng(0)
    fns = {}
    for name, cls in (("ours", PrioritizedReplayBuffer), ("reference", ReferencePrioritizedBuffer)):
        buffer = filled(cls(capacity, 2, rng=np.random.default_rng(1)), capacity, rng)
        deltas = rng.normal(size=BATCH)

        def step(buffer=buffer, deltas=deltas):
            indices, _, _ = buffer.sample(BATCH)
            buffer.update_priorities(indices, deltas)

        fns[name] = step
    tree, ref = SumTree(capacity), ReferenceSumTree(capacity)
    p = rng.random(capacity) + 0.01
    tree.update(np.arange(capacity), p)
    for i, pi in enumerate(p):
        ref.update(i, pi)
    fractions, new = rng.random(BATCH), rng.random(BATCH) + 0.01  # fractions of the total

    def ours_tree():
        tree.update(tree.find(fractions * tree.total), new)

    def ref_tree():
        total = ref.tree[0]
        for f, pi in zip(fractions, new):
            ref.update(ref.find(f * total), pi)

    fns["tree_ours"], fns["tree_reference"] = ours_tree, ref_tree
    return interleaved(fns, number, repeats)


def full_agent(algo, dtype="float32", memory_size=3000):
    paper = algo == "dueling"
    cfg = Config(memory_size=memory_size, dtype=dtype)
    env = GridWorld(2)
    agent = DQNAgent(env.obs_dim, 4, cfg, dueling=paper, prioritized=paper, seed=0)
    obs, _ = env.reset(seed=0)
    while len(agent.memory) < memory_size:
        a = agent.act(obs)
        nxt, r, term, trunc, _ = env.step(a)
        agent.remember(obs, a, r, nxt, term)
        obs = env.reset()[0] if term or trunc else nxt
    return agent


def bench_learn(algo, dtype, number, repeats):
    """Seconds per agent.learn() and per bare network work on the same batch."""
    agent = full_agent(algo, dtype)
    _, batch, _ = agent.memory.sample(BATCH)
    obs, next_obs = batch["obs"], batch["next_obs"]
    dq = np.zeros((BATCH, agent.n_actions), agent.online.dtype)
    dq[np.arange(BATCH), batch["action"]] = 1e-3

    def bare():
        agent.target.forward(next_obs)
        agent.online.forward(obs)
        # one RMSprop step on the flat parameter vector, as learn() does (flatten included)
        agent.optimizer.step({"theta": agent.online.flatten(agent.online.backward(dq))})

    return interleaved({"learn": agent.learn, "bare": bare}, number, repeats)


def bench_obs_dim(dims, number, repeats):
    """Seconds per agent.learn() of the paper's method, per input width (obs_dim of an encoding)."""
    rng = np.random.default_rng(0)
    fns = {}
    for d in dims:
        agent = DQNAgent(d, 4, Config(), dueling=True, prioritized=True, seed=0)
        cells = np.eye(d)[rng.integers(d, size=agent.config.memory_size)]  # one-hot-like inputs
        for obs in cells:
            agent.remember(obs, int(rng.integers(4)), 0.0, obs, False)
        fns[d] = agent.learn
    return interleaved(fns, number, repeats)


def bench_env(steps):
    """Env steps per second: random actions alone, and act + remember + learn (train())."""
    env = GridWorld(2)
    rng = np.random.default_rng(0)
    actions = rng.integers(4, size=steps)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    alone = steps / (time.perf_counter() - t0)
    rates = {}
    for algo in ("dqn", "dueling"):
        agent = full_agent(algo)  # learning from the first step on
        t0 = time.perf_counter()
        train(env, agent, steps, early_stop=False)
        rates[algo] = steps / (time.perf_counter() - t0)
    return alone, rates


def bench_sea_step(steps, repeats):
    """Seconds per env step of maps/seas/tide_16.txt (a ferry, a current with p = 0.3) and of
    the same map without them, random actions, interleaved."""
    text = (ROOT / "maps" / "seas" / "tide_16.txt").read_text()
    envs = {"static": GridWorld(parse_sea(text)[0]), "sea": Sea(text)}
    actions = np.random.default_rng(0).integers(4, size=steps)

    def run(env):
        def go():
            env.reset(seed=0)
            for a in actions:
                _, _, term, trunc, _ = env.step(int(a))
                if term or trunc:
                    env.reset()

        return go

    times = interleaved({k: run(e) for k, e in envs.items()}, 1, repeats)
    return {k: t / steps for k, t in times.items()}


def fill_for_learning(env, agent, rng):
    """Store random-action transitions (from env.reset(seed=0)) until agent.learn() takes a step:
    learn_start plus one batch. Returns the last observation."""
    obs, _ = env.reset(seed=0)
    for _ in range(agent.config.learn_start + agent.config.batch_size):
        action = int(rng.integers(env.n_actions))
        next_obs, reward, term, trunc, _ = env.step(action)
        agent.remember(obs, action, reward, next_obs, term, trunc)
        obs = env.reset()[0] if term or trunc else next_obs
    return obs


def bench_large_map(path, number, repeats):
    """Seconds per call of each part of a training step on a large map (the paper's method, its
    defaults for that map, a filled memory): learn(), act(), env.step(), and one greedy
    evaluation of the route from S (env.judge; train() runs it every EVAL_EVERY steps).
    """
    from loop import EVAL_EVERY

    run = build_run(path, {}, "dueling", seed=0)  # the map's settings, for a run of its budget
    env, agent = run.env, run.agent
    rng = np.random.default_rng(0)
    obs = fill_for_learning(env, agent, rng)
    length = env.shortest_path_length()

    def step():
        nonlocal obs
        obs, _, term, trunc, _ = env.step(int(rng.integers(4)))
        if term or trunc:
            obs, _ = env.reset()

    times = interleaved(
        {
            "learn": agent.learn,
            "act": lambda: agent.act(obs),
            "env_step": step,
            "evaluate": lambda: env.judge(agent),
        },
        number,
        repeats,
    )
    times["evaluate_per_step"] = times["evaluate"] / EVAL_EVERY
    times["map"] = f"{Path(path).name}: {env.height} x {env.width}, obs_dim {env.obs_dim}"
    times["route"] = length
    return times


def filled_learns(env, agents, number, repeats):
    """Seconds per agent.learn() of each agent (name -> DQNAgent), each memory filled on env
    first, timed interleaved."""
    for agent in agents.values():
        fill_for_learning(env, agent, np.random.default_rng(0))
    return interleaved({name: agent.learn for name, agent in agents.items()}, number, repeats)


def bench_sea_learn(path, number, repeats):
    """Seconds per agent.learn() of the paper's method on a sea, its defaults (256 x 256 since
    the map's rule) against the same agent at 128 x 128, each with a filled memory."""
    agents = {}
    for name, given in (("default_256x256", {}), ("hidden_128x128", {"hidden": (128, 128)})):
        run = build_run(path, given, "dueling", seed=0)
        env, agents[name] = run.env, run.agent
    times = filled_learns(env, agents, number, repeats)
    times["sea"] = f"{Path(path).name}: {env.height} x {env.width}, obs_dim {env.obs_dim}"
    return times


def products_of(agent):
    """The matrix products one agent.learn() cannot avoid, on arrays of the same shapes and dtype:
    the forward passes (the target net on s', the online net on s, and the online net on s'
    under double DQN), dW of every layer and dX of every layer but the first. Returns (a
    function that runs them once, how many there are)."""
    net, B = agent.online, agent.config.batch_size
    rng = np.random.default_rng(0)
    names = ["W1", "W2"] + (["W_v", "W_a"] if net.dueling else ["W3"])
    W = {n: net.params[n] for n in names}
    X = {n: rng.standard_normal((B, W[n].shape[0])).astype(net.dtype) for n in names}  # inputs
    D = {n: rng.standard_normal((B, W[n].shape[1])).astype(net.dtype) for n in names}  # dout
    passes = 3 if agent.double else 2

    def run():
        for _ in range(passes):
            for n in names:
                X[n] @ W[n]
        for n in names:
            X[n].T @ D[n]
        for n in names[1:]:
            D[n] @ W[n].T

    return run, passes * len(names) + 2 * len(names) - 1


def bench_learn_products(specs, number, repeats):
    """Per shape (a name -> (map, settings given, algo)): agent.learn() with the map's defaults
    and a filled memory, its matrix products alone (products_of), and the sum tree's part
    (a PER sample and priority update of one batch), timed interleaved in one process."""
    out = {}
    for name, (spec, given, algo) in specs.items():
        run = build_run(spec, given, algo, seed=0)
        env, agent = run.env, run.agent
        fill_for_learning(env, agent, np.random.default_rng(0))
        products, count = products_of(agent)
        fns = {"learn": agent.learn, "products": products}
        if agent.prioritized:
            deltas = np.random.default_rng(1).standard_normal(agent.config.batch_size)

            def tree(memory=agent.memory, B=agent.config.batch_size, deltas=deltas):
                indices, _, _ = memory.sample(B)
                memory.update_priorities(indices, deltas)

            fns["tree"] = tree
        times = interleaved(fns, number, repeats)
        times["n_products"] = count
        times["ratio"] = times["learn"] / times["products"]
        times["shape"] = (f"{Path(str(spec)).name}: obs_dim {env.obs_dim}, hidden "
                          f"{agent.config.hidden}, {agent.online.dtype}, batch "
                          f"{agent.config.batch_size}")  # fmt: skip
        out[name] = times
    return out


def bench_double_target(path, number, repeats):
    """Seconds per agent.learn() of the paper's method on a map of over 88 moves, its defaults
    there (the double-DQN target, the map's rule) against the same agent with the plain
    target: one more forward pass of the online network a step."""
    runs = {name: build_run(path, {"double": double}, "dueling", seed=0)
            for name, double in (("double", True), ("plain", False))}  # fmt: skip
    env = runs["double"].env
    agents = {name: run.agent for name, run in runs.items()}
    times = filled_learns(env, agents, number, repeats)
    moves = env.shortest_path_length()
    times["map"] = f"{Path(path).name}: {env.height} x {env.width}, {moves} moves"
    return times


def bench_cli(out_dir):
    """Wall seconds of the README's quick-start command, to convergence, and its summary."""
    t0 = time.perf_counter()
    cmd = [sys.executable, str(ROOT / "train.py"), "--map", "2", "--algo", "dueling"]
    subprocess.run(
        cmd + ["--out", str(out_dir), "--quiet"], check=True, cwd=ROOT, capture_output=True
    )
    wall = time.perf_counter() - t0
    summary = json.loads((Path(out_dir) / "summary.json").read_text())
    return wall, summary


MEMORY_PROBE = """
import resource, sys
import numpy as np
sys.path.insert(0, {root!r})
from agent import Config, DQNAgent
from env import GridWorld
from loop import train
env = GridWorld(2)
agent = DQNAgent(env.obs_dim, 4, Config(memory_size={m}), dueling=True, prioritized=True, seed=0)
rng = np.random.default_rng(0)
for obs in rng.uniform(-1, 1, size=({m}, env.obs_dim)):  # fill it (np.zeros pages are lazy)
    agent.remember(obs, 0, 0.0, obs, False)
train(env, agent, {steps}, early_stop=False)
m = agent.memory
allocated = sum(a.nbytes for a in (m.obs, m.action, m.reward, m.next_obs, m.done, m.tree.nodes))
try:  # this process's own high-water mark; ru_maxrss would carry over the parent's from fork
    peak = int(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])
except (OSError, IndexError):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(peak, allocated)
"""


def bench_memory(sizes, steps):
    """Peak resident set and replay-memory bytes (MiB) of a fresh process that fills a memory of
    each size and then trains `steps` steps."""
    out = {}
    for m in sizes:
        code = MEMORY_PROBE.format(root=str(ROOT), m=m, steps=steps)
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
        kib, allocated = map(int, proc.stdout.split()[-2:])  # both in KiB on Linux
        out[m] = {"peak_rss_mib": kib / 1024, "replay_memory_mib": allocated / 2**20}
    return out


# ------------------------------------------------------------------------- report
def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny sizes: checks that it runs")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results.json"))
    args = p.parse_args()
    q = args.quick
    # many short interleaved timings: a burst of load on a shared machine moves few of them
    number, repeats = (5, 3) if q else (50, 25)
    capacities = [2**10, 2**14] if q else [2**10, 2**14, 2**17, 2**20]
    results = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}"
    }
    results["numpy"] = np.__version__
    rows = []

    tree = bench_sumtree(capacities, number, repeats)
    base = tree[capacities[0]]
    results["sumtree_find_update_64"] = {str(c): t for c, t in tree.items()}
    for c, t in tree.items():
        rows.append(
            (
                f"SumTree find+update, batch 64, capacity 2^{c.bit_length() - 1}",
                f"{t * 1e6:.0f} us",
                f"{t / base:.2f}x capacity 2^10 (target <= 2.5x at 2^20)",
            )
        )

    replay = bench_replay(3000, number, repeats)
    replay["speedup"] = replay["reference"] / replay["ours"]
    replay["tree_speedup"] = replay["tree_reference"] / replay["tree_ours"]
    results["per_sample_update_64"] = replay
    rows.append(
        (
            "PER sample(64) + update_priorities, capacity 3000",
            f"{replay['ours'] * 1e6:.0f} us",
            f"per-sample loop reference {replay['reference'] * 1e6:.0f} us: "
            f"{replay['speedup']:.1f}x faster (target >= 8x)",
        )
    )
    rows.append(
        (
            "  the tree walks alone: find + update of 64, capacity 3000",
            f"{replay['tree_ours'] * 1e6:.0f} us",
            f"per-sample loops {replay['tree_reference'] * 1e6:.0f} us: "
            f"{replay['tree_speedup']:.1f}x faster",
        )
    )

    results["learn"] = {}
    for dtype in ("float32", "float64"):
        for algo, label in (("dqn", "DQN, uniform"), ("dueling", "dueling + PER")):
            r = bench_learn(algo, dtype, number, repeats)
            r["ratio"] = r["learn"] / r["bare"]
            results["learn"][f"{algo}_{dtype}"] = r
            rows.append(
                (
                    f"agent.learn(), {label}, {dtype}",
                    f"{r['learn'] * 1e6:.0f} us",
                    f"bare network work {r['bare'] * 1e6:.0f} us: {r['ratio']:.2f}x (target <= 1.5x)",
                )
            )

    # obs_dim of: xy; rowcol 10 x 10; rowcol 20 x 20; onehot 10 x 10; onehot 20 x 20
    widths = bench_obs_dim([2, 20, 40, 100, 400], number, repeats)
    results["learn_by_obs_dim"] = {str(d): t for d, t in widths.items()}
    for d, t in widths.items():
        rows.append(
            (
                f"agent.learn(), dueling + PER, obs_dim {d}",
                f"{t * 1e6:.0f} us",
                f"{t / widths[2]:.2f}x obs_dim 2 (xy)",
            )
        )

    alone, rates = bench_env(500 if q else 10_000)
    results["env_steps_per_s"] = {"alone": alone, **{f"training_{k}": v for k, v in rates.items()}}
    rows.append(("env steps/s, random actions", f"{alone:,.0f}", ""))
    for algo, rate in rates.items():
        rows.append(
            (f"env steps/s inside training ({algo}, learning every step)", f"{rate:,.0f}", "")
        )

    sea = bench_sea_step(500 if q else 20_000, repeats)
    sea["ratio"] = sea["sea"] / sea["static"]
    results["sea_step"] = sea
    rows.append(
        (
            "env step, dynamic sea (tide_16: a ferry, a p = 0.3 current)",
            f"{sea['sea'] * 1e6:.2f} us",
            f"static step on the same map {sea['static'] * 1e6:.2f} us: {sea['ratio']:.2f}x "
            "(target <= 1.5x)",
        )
    )

    shapes = {
        "map 2, dueling + PER": ("2", {}, "dueling"),
        "map 2, DQN with uniform replay": ("2", {}, "dqn"),
        "a sea, 256 x 256": (ROOT / "maps" / "seas" / "ferries_20.txt", {}, "dueling"),
        "a long route, double DQN": (
            ROOT / "maps" / "long" / "generated" / "maze_32_seed44.txt", {}, "dueling"),
    }  # fmt: skip
    if q:
        shapes = {k: v for k, v in shapes.items() if k.startswith("map 2")}
    by_shape = bench_learn_products(shapes, number, repeats)
    results["learn_against_products"] = by_shape
    for name, r in by_shape.items():
        tree = f", the sum tree's sample + update {r['tree'] * 1e6:.0f} us" if "tree" in r else ""
        rows.append(
            (
                f"agent.learn(), {name}",
                f"{r['learn'] * 1e6:.0f} us",
                f"its {r['n_products']} matrix products alone {r['products'] * 1e6:.0f} us: "
                f"{r['ratio']:.2f}x (target <= 2.0x){tree}",
            )
        )

    sea_learn = bench_sea_learn(ROOT / "maps" / "seas" / "ferries_20.txt", number, repeats)
    results["sea_learn"] = sea_learn
    rows.append(
        (
            f"agent.learn() on a sea ({sea_learn['sea'].split(':')[0]}), 256 x 256, the default",
            f"{sea_learn['default_256x256'] * 1e6:.0f} us",
            f"128 x 128: {sea_learn['hidden_128x128'] * 1e6:.0f} us "
            f"({sea_learn['default_256x256'] / sea_learn['hidden_128x128']:.1f}x)",
        )
    )

    double = bench_double_target(ROOT / "maps" / "long" / "generated" / "maze_32_seed44.txt",
                                 number, repeats)  # fmt: skip
    results["double_target_learn"] = double
    rows.append(
        (
            f"agent.learn(), double target ({double['map'].split(':')[0]}, its default)",
            f"{double['double'] * 1e6:.0f} us",
            f"plain target: {double['plain'] * 1e6:.0f} us "
            f"({double['double'] / double['plain']:.2f}x)",
        )
    )

    large = bench_large_map(ROOT / "maps" / "long" / "basin_32.txt", number, repeats)
    results["large_map_step"] = large
    per_step = sum(large[k] for k in ("learn", "act", "env_step", "evaluate_per_step"))
    for part, label in (
        ("learn", "agent.learn()"),
        ("act", "agent.act() (one forward pass)"),
        ("env_step", "env.step() (the observation a table look-up)"),
        (
            "evaluate_per_step",
            f"greedy evaluation of the {large['route']}-move route, per step",
        ),
    ):
        rows.append(
            (
                f"{large['map'].split(':')[0]} training step: {label}",
                f"{large[part] * 1e6:.0f} us",
                f"{large[part] / per_step:.0%} of a step's {per_step * 1e6:.0f} us",
            )
        )

    if not q:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            wall, summary = bench_cli(tmp)
        results["quickstart"] = {
            "wall_s": wall,
            "env_steps": summary["env_steps"],
            "converged_at": summary["converged_at_step"],
        }
        rows.append(
            (
                "python train.py --map 2 --algo dueling",
                f"{wall:.1f} s wall",
                f"{summary['env_steps']} env steps, converged at {summary['converged_at_step']}",
            )
        )

    sizes = [3000, 30_000] if q else [3000, 30_000, 300_000]
    memory = bench_memory(sizes, 200 if q else 1000)
    results["memory"] = {str(m): v for m, v in memory.items()}
    for m, v in memory.items():
        rows.append(
            (
                f"peak memory, memory_size {m:,} (filled)",
                f"{v['peak_rss_mib']:.0f} MiB",
                f"of which replay memory + sum tree {v['replay_memory_mib']:.1f} MiB",
            )
        )

    width = max(len(r[0]) for r in rows)
    print(f"{'measurement'.ljust(width)} | value | compared with")
    for name, value, note in rows:
        print(f"{name.ljust(width)} | {value} | {note}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
