"""Navigation judged on charts: K seeded (S, G) pairs per chart, each followed by a policy.

A policy is followed from S until it reaches G, bumps (its action from a cell hits land or the
edge: with collision="stay" it would bump there for ever), loops (a reactive policy that comes
back to a cell it has left never gets out) or runs out of moves (max_steps). Each pair's SPL
is success * BFS length / max(route length, BFS length) (Anderson et al. 2018, "On Evaluation
of Embodied Navigation Agents"). The policies:
- an agent's greedy policy (python -m study.evaluate, a checkpoint);
- the agent's Q-values under the rule's mask (masked): they choose only among the moves into
  water the window shows, never back onto a visited cell while another is free; the rule's
  memory lent to the agent;
- the hand-written rule: step to the free neighbour closest to G in a straight line, never back
  to a cell visited this episode while another neighbour is free (it needs the window of
  radius 1 and the goal's offset, so it senses no more than the agent);
- the free-space planner (free_space), what a navigator would use with the agent's sensing:
  every cell the window has shown is remembered, every unseen cell is taken for water, and the
  shortest route to G on that chart is planned again at every step (the free-space assumption
  of D* Lite, Koenig and Likhachev 2002, replanned here from scratch by a BFS). It knows the
  chart's extent, as D* Lite knows its grid's;
- BFS on the whole chart: the optimum, SPL 1.

    rows = evaluate(["maps/charts/heldout/islands_16_seed1.txt"], {"agent": greedy(agent)})
"""

import csv
import glob
import json
import zlib

import numpy as np

from beyond.charts import draw_pair, rollout, task
from env import MOVES, EnvConfig, GridWorld
from maps.generate import distances
from settings import names

PAIRS = 20  # (S, G) pairs per chart
MASKS = ("none", "fresh-water")  # how the agent's greedy choice is made at decision time
OUTCOMES = ("reached", "collision", "loop", "timeout")


def pairs(grid, k, rng):
    """k (S, G) pairs on `grid`, each drawn as Charts draws a task's (charts.draw_pair)."""
    found = []
    while len(found) < k:
        pair = draw_pair(grid, rng)
        if pair is not None:
            found.append(pair)
    return found


def world(grid, start, goal, settings):
    """The task as a GridWorld with S and G, in `settings` (env.EnvConfig's)."""
    return task(grid, start, goal, settings)


def task_settings(record):
    """The env settings a checkpoint's tasks are built in: the EnvConfig fields it records."""
    return {k: record[k] for k in names(EnvConfig) if k in record}


def greedy(agent, memory="none"):
    """The agent's greedy policy as a follower: (world) -> (route, outcome); with a memory
    (charts.Memory) it is followed episode by episode (charts.rollout)."""

    def follow(task):
        if memory != "none":
            return rollout(agent, task, memory)
        route, reached = task.greedy_route(agent)
        if reached:
            return route, "reached"
        rows, cols = np.array([route[-1][0]]), np.array([route[-1][1]])
        action = int(np.argmax(agent.q_values(task.encode(rows, cols)), axis=1)[0])
        _, reward, _ = task.move(route[-1], action)
        return route, ("collision" if reward < 0 else "loop")

    return follow


def water_moves(task, cell):
    """[(action, next cell)] of the moves from `cell` into water on the chart (what a window of
    radius 1 or more shows)."""
    moves = []
    for action, (dr, dc) in enumerate(MOVES):
        n = (int(cell[0] + dr), int(cell[1] + dc))
        if 0 <= n[0] < task.height and 0 <= n[1] < task.width and not task.grid[n]:
            moves.append((action, n))
    return moves


def fresh_first(moves, visited):
    """The moves to a cell not visited yet, or all of them if every one is visited."""
    return [(a, n) for a, n in moves if n not in visited] or moves


def rule(task):
    """The hand-written rule (module docstring): (route, outcome)."""
    cell, route, visited = task.start, [task.start], {task.start}
    goal = np.array(task.goal)
    for _ in range(task.max_steps):
        moves = fresh_first(water_moves(task, cell), visited)
        cell = min((n for _, n in moves), key=lambda n: float(np.hypot(*(goal - n))))
        route.append(cell)
        visited.add(cell)
        if cell == task.goal:
            return route, "reached"
    return route, "timeout"


def masked(agent, memory="none"):
    """The agent's greedy choice among the moves the rule allows, as a follower: (world) ->
    (route, outcome). The mask is the rule's memory lent to the agent: the Q-values rank only
    the moves into water, and never one back onto a visited cell while another is free."""

    def choose(q, task, cell, visited):
        return max(fresh_first(water_moves(task, cell), visited), key=lambda m: q[m[0]])[0]

    return lambda task: rollout(agent, task, memory, choose)


def free_space(task):
    """The free-space planner (module docstring) with the task's window: (route, outcome).

    At every step: remember the window around the USV, plan the BFS route to G over the chart
    with the land seen so far and every unseen cell taken for water, take its first move. It
    never enters land (the window shows every neighbour); "timeout" if G is cut off."""
    radius = task.settings.window
    assert radius >= 1, "the planner needs a window that shows the neighbouring cells"
    seen_land = np.zeros(task.grid.shape, dtype=bool)  # (H, W) land the window has shown
    cell, route = task.start, [task.start]
    for _ in range(task.max_steps):
        rows = slice(max(cell[0] - radius, 0), cell[0] + radius + 1)
        cols = slice(max(cell[1] - radius, 0), cell[1] + radius + 1)
        seen_land[rows, cols] = task.grid[rows, cols]
        to_goal = distances(seen_land, task.goal)  # (H, W) BFS distance to G, -1: cut off
        if to_goal[cell] < 0:
            return route, "timeout"
        cell = next(n for _, n in water_moves(task, cell) if to_goal[n] == to_goal[cell] - 1)
        route.append(cell)
        if cell == task.goal:
            return route, "reached"
    return route, "timeout"


def bfs(task):
    """The optimum: the BFS route."""
    return task.shortest_path(), "reached"


def references(agent, mask="none", memory="none"):
    """{name: follower}: the agent (greedy, or under the mask, with its memory), then the rule,
    the free-space planner and BFS, as study/evaluate.py shows them."""
    name, follow = ("agent", greedy(agent, memory)) if mask == "none" else (
        f"agent, mask {mask}", masked(agent, memory))  # fmt: skip
    return {name: follow, "rule": rule, "free-space": free_space, "BFS": bfs}


def evaluate(paths, policies, settings=None, k=PAIRS, seed=0):
    """One row per chart and policy: {"chart", "size", "policy", "pairs", "success", "spl",
    "collision", "loop", "timeout"} (shares of the k pairs; SPL averaged over all k, 0 where
    G was not reached). policies: {name: follower}; settings: per policy name, the env
    settings its tasks are built in (default: the plain defaults). The pairs depend on the
    chart's cells and the seed only, so every policy gets the same ones. paths: the charts'
    files, or {path: env} of charts already read (each read once)."""
    settings = settings or {}
    rows = []
    read = paths if isinstance(paths, dict) else dict.fromkeys(paths)
    for path, env in read.items():
        if env is None:
            env = GridWorld(int(path)) if str(path).isdigit() else GridWorld.from_file(path)
        grid = env.grid
        tasks = pairs(grid, k, np.random.default_rng([seed, zlib.crc32(grid.tobytes())]))
        for name, follow in policies.items():
            got = {o: 0 for o in OUTCOMES}
            spl = []
            for start, goal in tasks:
                task = world(grid, start, goal, settings.get(name, {}))
                route, outcome = follow(task)
                got[outcome] += 1
                best = task.shortest_path_length()
                spl.append(best / max(len(route) - 1, best) if outcome == "reached" else 0.0)
            rows.append({"chart": str(path), "size": f"{grid.shape[0]}x{grid.shape[1]}",
                         "policy": name, "pairs": k, "success": got["reached"] / k,
                         "spl": float(np.mean(spl)), "collision": got["collision"] / k,
                         "loop": got["loop"] / k, "timeout": got["timeout"] / k})  # fmt: skip
    return rows


def expand(specs):
    """The chart files of `specs` (paths or globs, in order, each once); ValueError (one line)
    for one that matches no file."""
    paths = []
    for spec in specs:
        found = sorted(glob.glob(spec)) or ([spec] if spec.isdigit() else [])
        if not found:
            raise ValueError(f"--maps {spec}: no map file matches")
        paths += [p for p in found if p not in paths]
    return paths


def summary(rows):
    """Per policy, the means over its rows (charts): success, SPL, collisions, loops, timeouts."""
    names = list(dict.fromkeys(r["policy"] for r in rows))
    keys = ("success", "spl", "collision", "loop", "timeout")
    return {n: {k: float(np.mean([r[k] for r in rows if r["policy"] == n])) for k in keys}
            for n in names}  # fmt: skip


def report(rows):
    """evaluate's rows as lines: per chart the share of pairs reached, SPL, collisions, loops,
    then the mean per policy."""

    def cells(m):
        return (f"{m['success']:.0%} | {m['spl']:.2f} | {m['collision']:.0%} | {m['loop']:.0%} "
                f"| {m['timeout']:.0%}")  # fmt: skip

    lines = ["chart | size | policy | reached | SPL | collisions | loops | timeouts"]
    lines += [f"{r['chart']} | {r['size']} | {r['policy']} | {cells(r)}" for r in rows]
    means = summary(rows)
    n = len(rows) // len(means)
    lines += [f"mean over {n} chart{'s' * (n != 1)} | | {name} | {cells(m)}"
              for name, m in means.items()]  # fmt: skip
    return "\n".join(lines)


def write(rows, out, about):
    """summary.json ({about..., "charts": rows, "mean": summary(rows)}) and evaluation.csv
    (one row per chart and policy) in `out`; returns their paths."""
    paths = [out / "summary.json", out / "evaluation.csv"]
    paths[0].write_text(json.dumps({**about, "charts": rows, "mean": summary(rows)}, indent=2,
                                   allow_nan=False) + "\n")  # fmt: skip
    with open(paths[1], "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return paths
