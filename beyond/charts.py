"""Many charts, one agent: an env whose every episode is drawn on a chart of its own.

The paper trains one agent on one map and tells it only where it is, so the agent learns that
map by heart and is useless on any other. Learned navigation elsewhere trains one policy over
many generated worlds and tests it on held-out ones, with the surroundings and the goal's
direction as its input (PRIMAL, Sartoretti et al. 2019; POGEMA; gym-auv). Charts is that env:
each reset() draws a chart (from files, or from a generator), a start and a goal reachable
from it; the USV senses a window of the chart and the goal's offset (env.GridWorld.sense,
obs="local"), so that one network fits every chart, and it may remember its episode (Memory:
its track, the chart seen so far), which a reactive policy needs against loops. The agent and
the loop do not change.

    env = Charts("islands:12-20:density=0.10-0.25", obs="local")
    obs, info = env.reset(seed=0); obs, reward, terminated, truncated, info = env.step(0)

A SPEC is a glob of map files ("maps/charts/train/*.txt") or a generator description
KIND:SIZES[:density=LOW-HIGH], KIND one of maps/generate.py's islands, archipelago, harbour,
SIZES a side or a range of sides ("12-24"), each episode's side and density drawn uniformly.
"""

import glob
import re
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from env import EnvConfig, GridWorld
from maps import generate
from settings import names, setting

GENERATED = ("islands", "archipelago", "harbour")  # the kinds a SPEC may draw from
VALIDATION = 20  # the tasks (chart, S, G) judge follows the greedy policy on, drawn once
SHAPING = ("none", "straight", "distance")  # training rewards: the paper's, or a potential on top
MEMORY = ("none", "track", "chart", "both")  # what the USV remembers of its episode (Memory)
UNSEEN = 0.5  # memory="chart": how a cell never seen reads, between water (0) and land (1)
SHAPING_GAMMA = 0.95  # the discount the shaping is exact for, until the run sets the agent's
EPISODE_PER_MOVE = 4  # an episode's length: this many moves per move of the task's BFS route
_SPEC = re.compile(r"(?P<kind>\w+):(?P<low>\d+)(?:-(?P<high>\d+))?(?::density=(?P<d>[\d.]+)"
                   r"(?:-(?P<d_high>[\d.]+))?)?")  # fmt: skip


@dataclass(frozen=True)
class ChartsConfig(EnvConfig):
    """Charts' settings: env.EnvConfig's (obs must be "local") and the training rewards'."""

    shaping: str = setting("straight", "over many charts: the paper's rewards (none), or with "
                           "potential-based shaping on top, by the straight-line distance to G "
                           "(straight) or the BFS distance (distance)", choices=SHAPING)  # fmt: skip
    memory: str = setting("track", "over many charts: what the USV remembers of its episode: "
                          "nothing (none), its track as a second channel of the window (track), "
                          "the chart seen so far in a window twice as wide instead of the "
                          "current view (chart), or both", choices=MEMORY)  # fmt: skip


CHARTS_SETTINGS = tuple(n for n in names(ChartsConfig) if n not in names(EnvConfig))  # shaping


class Memory:
    """What the USV remembers in one episode on `task` (a GridWorld with obs="local"), and its
    observation with it. kind (MEMORY):
    - "none": the current view (env.GridWorld.sense);
    - "track": the current view, then a second window of the same size with 1 on every cell
      the USV has been on this episode (its own cell included), 0 elsewhere and beyond the edge;
    - "chart": the chart seen so far, in a window of radius 2R around the USV instead of the
      current view (land and beyond the edge 1, water 0, a cell never seen UNSEEN), then the
      goal's offset and G in sight as in sense;
    - "both": the remembered chart, the goal's offset and G in sight, then the track.
    The observation is then a function of the episode, not of the cell: the greedy policy is
    followed episode by episode (rollout), never looked up cell by cell."""

    def __init__(self, task, kind):
        self.task, self.kind, self.R = task, kind, task.settings.window
        self.track = np.zeros(task.grid.shape)  # (H, W) 1 where the USV has been
        self.seen = np.full(task.grid.shape, UNSEEN)  # (H, W) the chart as far as seen
        self.version = 0  # how many visits have changed what is remembered

    @staticmethod
    def obs_dim(R, kind):
        """The observation's size for a window of radius R."""
        view = (4 * R + 1) ** 2 if kind in ("chart", "both") else (2 * R + 1) ** 2
        return view + 3 + ((2 * R + 1) ** 2 if kind in ("track", "both") else 0)

    def visit(self, cell):
        """Remember `cell` (the USV is on it) and what its window shows."""
        R, grid = self.R, self.task.grid
        rows = slice(max(cell[0] - R, 0), cell[0] + R + 1)
        cols = slice(max(cell[1] - R, 0), cell[1] + R + 1)
        if self.track[cell] == 0 or (self.seen[rows, cols] == UNSEEN).any():
            self.version += 1
        self.track[cell] = 1.0
        self.seen[rows, cols] = grid[rows, cols]

    def observe(self, cell):
        """The observation at `cell` after visit(cell): (obs_dim,)."""
        sensed = self.task.sense(cell[0], cell[1])  # (2R+1)^2 view, offset (2), in sight (1)
        parts = [sensed]
        if self.kind in ("chart", "both"):
            parts = [around(self.seen, cell, 2 * self.R, 1.0).ravel(), sensed[-3:]]
        if self.kind in ("track", "both"):
            parts.append(around(self.track, cell, self.R, 0.0).ravel())
        return np.concatenate(parts)


def around(values, cell, radius, beyond):
    """values (H, W) in the (2 radius + 1)^2 window centred on `cell`, `beyond` off the map.

    A student copy holds around_by_window under this name instead (exercises.COPY_FORMS): this
    form is exercise 11's answer for one cell."""
    padded = np.pad(values, radius, constant_values=beyond)
    return padded[cell[0] : cell[0] + 2 * radius + 1, cell[1] : cell[1] + 2 * radius + 1]


def around_by_window(values, cell, radius, beyond):
    """around, read through the USV's own window, GridWorld.window (1 on land and off the
    map), one level of the values at a time: the same numbers, so that a student copy's
    charts use the student's window. About twice as slow as the padded slice."""
    height, width = values.shape

    def window(land):  # land: (H, W) bool
        chart = SimpleNamespace(grid=land, height=height, width=width, shape=land.shape,
                                settings=SimpleNamespace(window=radius))  # fmt: skip
        return GridWorld.window(chart, cell[0], cell[1])

    levels = [x for x in np.unique(values) if x != 0 and x != beyond]
    if beyond == 0:
        view = np.zeros((2 * radius + 1,) * 2)
    elif beyond == 1:
        view = window(values == 1)  # 1 where the values are 1 and off the map
    else:
        view = beyond * window(np.zeros((height, width), dtype=bool))
        levels = [x for x in np.unique(values) if x != 0]
    for level in levels:
        view = view + level * (1.0 - window(values != level))  # level on the map where it is
    return view


def rollout(agent, task, memory="none", choose=None):
    """Follow the agent's greedy policy on `task` episode by episode, with `memory`: (route,
    outcome), outcome "reached", "collision" (a move into land or off the map), "loop" (a
    cell and a memory met before: the policy, deterministic, goes round for ever) or "timeout"
    (max_steps). choose(q, task, cell, visited): the action, given the Q-values and the cells
    visited so far (default: argmax); the choice may depend on them, so they count as memory."""
    mem = Memory(task, memory)
    cell, route, visited, states = task.start, [task.start], {task.start}, set()
    remembers = memory != "none" or choose is not None
    for _ in range(task.max_steps):
        mem.visit(cell)
        state = (cell, mem.version if remembers else 0)  # what decides the next action
        if state in states:
            return route, "loop"
        states.add(state)
        q = agent.q_values(mem.observe(cell)[None])[0]  # (n_actions,)
        action = int(np.argmax(q)) if choose is None else choose(q, task, cell, visited)
        cell, reward, _ = task.move(cell, action)
        if reward < 0:
            return route, "collision"
        route.append(cell)
        visited.add(cell)
        if cell == task.goal:
            return route, "reached"
    return route, "timeout"


def draw_pair(grid, rng):
    """(S, G) on `grid`: S on a random open cell, G on a random other cell reachable from it;
    None if no cell is reachable from the S drawn."""
    open_cells = np.argwhere(~grid)
    start = tuple(int(x) for x in open_cells[rng.integers(len(open_cells))])
    reach = np.argwhere(generate.distances(grid, start) > 0)
    if not len(reach):
        return None
    return start, tuple(int(x) for x in reach[rng.integers(len(reach))])


def task(grid, start, goal, settings, source="chart"):
    """The GridWorld of one task: `grid` with S and G, every episode from S, in `settings` (a
    dict of env.EnvConfig's; its "start" is overruled)."""
    return GridWorld(generate.render(grid, start, goal), source=source,
                     **{**settings, "start": "fixed"})  # fmt: skip


def parse_spec(spec):
    """("files", [paths]) or ("generate", kind, (side low, high), (density low, high)) of a
    SPEC; ValueError (one line) if it matches no file or does not parse."""
    m = _SPEC.fullmatch(spec)
    if m and m["kind"] in GENERATED:
        low, high = int(m["low"]), int(m["high"] or m["low"])
        d_low = float(m["d"]) if m["d"] else generate.DENSITY[m["kind"]]
        d_high = float(m["d_high"]) if m["d_high"] else d_low
        if not 8 <= low <= high <= 64:
            raise ValueError(f"--train-maps {spec}: sides must be 8-64, low to high")
        if not 0 <= d_low <= d_high < 0.5:
            raise ValueError(f"--train-maps {spec}: densities must be in [0, 0.5), low to high")
        return ("generate", m["kind"], (low, high), (d_low, d_high))
    if ":" in spec and not glob.glob(spec):
        raise ValueError(f"--train-maps {spec}: expected KIND:SIDES[:density=LOW-HIGH] with KIND "
                         f"one of {', '.join(GENERATED)} (e.g. islands:12-24:density=0.10-0.25), "
                         "or a glob of map files")  # fmt: skip
    paths = sorted(glob.glob(spec))
    if not paths:
        raise ValueError(f"--train-maps {spec}: no map file matches")
    return ("files", paths)


class Charts:
    """An env over many charts (module docstring): reset() draws a chart, S and G.

    spec: a SPEC. settings: env.EnvConfig's; obs must be "local" (a location encoding has one
    input per row or cell of one map size). The chart on show (render, the figures, the route
    judge reports) is the first validation task; every other attribute is that chart's.
    """

    Settings = ChartsConfig
    kind = "charts"  # a checkpoint's kind: an agent for static charts of any size
    episode_gif = "episode.gif"

    def __init__(self, spec, **settings):
        settings.setdefault("obs", "local")
        if settings["obs"] != "local":
            raise ValueError(f"--train-maps: needs --obs local (the {settings['obs']} encoding "
                             "has one input per row or cell of one map size)")  # fmt: skip
        if settings.get("start", "random") != "random":
            raise ValueError("--start: with --train-maps every episode starts at a drawn S")
        self.settings = ChartsConfig(**settings)
        self.spec, self.source = spec, parse_spec(spec)
        # the tasks' settings: EnvConfig's (task() starts each episode at its own S)
        self.chart_settings = {k: v for k, v in self.settings.as_dict().items()
                               if k in names(EnvConfig) and k != "start"}  # fmt: skip
        self.gamma = SHAPING_GAMMA  # the agent's discount: recipe.build_run sets it
        self.rng = np.random.default_rng()
        self._charts = {}  # path -> its grid, read once
        checking = np.random.default_rng(2**32 - 1)  # the validation tasks, the same every run
        self.validation = [self.draw(checking) for _ in range(VALIDATION)]
        self.shown = self.validation[0]
        self.world = self.shown
        self.memory = None  # the episode's Memory, with settings.memory other than "none"
        self.obs_dim = Memory.obs_dim(self.settings.window, self.settings.memory)
        self.n_actions = self.shown.n_actions

    def __getattr__(self, name):  # the chart on show answers for everything else
        if name == "shown":
            raise AttributeError(name)
        return getattr(self.shown, name)

    # --------------------------------------------------------------------- drawing a task
    def chart(self, rng):
        """A grid (H, W) bool, True = land: one of the files, or a new generated chart."""
        if self.source[0] == "files":
            path = self.source[1][rng.integers(len(self.source[1]))]
            if path not in self._charts:
                self._charts[path] = GridWorld.from_file(path).grid
            return self._charts[path]
        _, kind, (low, high), (d_low, d_high) = self.source
        side, density = int(rng.integers(low, high + 1)), float(rng.uniform(d_low, d_high))
        text = getattr(generate, kind)(side, density, rng)
        return generate.grid_of(text)[0]

    def draw(self, rng):
        """A task: a GridWorld on a chart with S on a random open cell and G on another cell
        reachable from it; its episodes last EPISODE_PER_MOVE moves per move of the BFS route
        (unless max_steps is given), its `distance` is every cell's BFS distance to G."""
        while True:
            grid = self.chart(rng)
            pair = draw_pair(grid, rng)
            if pair is not None:
                start, goal = pair
                distance = generate.distances(grid, goal)  # (H, W), -1 where G is out of reach
                limit = self.chart_settings.get("max_steps") or EPISODE_PER_MOVE * distance[start]
                drawn = task(grid, start, goal, {**self.chart_settings, "max_steps": int(limit)},
                             self.spec)  # fmt: skip
                drawn.distance = distance
                return drawn

    # --------------------------------------------------------------------- the env's API
    def reset(self, seed=None, options=None):
        """A new task (chart, S, G) and its first observation."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.world = self.draw(self.rng)
        obs, info = self.world.reset()
        if self.settings.memory == "none":
            return obs, info
        self.memory = Memory(self.world, self.settings.memory)
        self.memory.visit(self.world.position)
        return self.memory.observe(self.world.position), info

    def step(self, action):
        """The task's step; with shaping the reward has F = gamma Phi(s') - Phi(s) added
        (`potential`), gamma the agent's discount: potential-based shaping
        (Ng, Harada and Russell 1999), which leaves the optimal policy of the paper's rewards
        unchanged; G's Phi is 0. Success and SPL, what is reported, do not see it."""
        before = self.world.position
        obs, reward, terminated, truncated, info = self.world.step(action)
        if self.memory is not None:
            self.memory.visit(self.world.position)
            obs = self.memory.observe(self.world.position)
        if self.settings.shaping != "none":
            reward += self.gamma * self.potential(self.world.position) - self.potential(before)
        return obs, reward, terminated, truncated, info

    def potential(self, cell):
        """Phi(cell) = -(distance to G): the straight line (what the USV senses: the goal's
        offset) or the BFS route (what only the chart knows); 0 at G."""
        if self.settings.shaping == "distance":
            return -float(self.world.distance[cell])
        return -float(np.hypot(cell[0] - self.world.goal[0], cell[1] - self.world.goal[1]))

    @property
    def steps(self):
        return self.world.steps

    def judge(self, agent):
        """The greedy policy on the VALIDATION tasks: {"optimal": every task reached on a BFS
        route, "route", "reached": the first task's (the chart on show), "charts": the share of
        tasks reached and the mean SPL}."""
        if self.settings.memory == "none":
            results = [world.greedy_route(agent) for world in self.validation]
        else:  # the observation depends on the episode: follow it
            results = []
            for world in self.validation:
                route, outcome = rollout(agent, world, self.settings.memory)
                results.append((route, outcome == "reached"))
        spl = [reached * world.shortest_path_length() / max(len(route) - 1, 1)
               for world, (route, reached) in zip(self.validation, results)]  # fmt: skip
        route, reached = results[0]
        return {"optimal": all(s == 1.0 for s in spl), "route": route, "reached": reached,
                "charts": {"success": float(np.mean([r for _, r in results])),
                           "spl": float(np.mean(spl)), "tasks": VALIDATION}}  # fmt: skip
