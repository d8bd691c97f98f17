"""Many charts, one agent: an env whose every episode is drawn on a chart of its own.

The paper trains one agent on one map and tells it only where it is, so the agent learns that
map by heart and is useless on any other. Learned navigation elsewhere trains one policy over
many generated worlds and tests it on held-out ones, with the surroundings and the goal's
direction as its input (PRIMAL, Sartoretti et al. 2019; POGEMA; gym-auv). Charts is that env:
each reset() draws a chart (from files, or from a generator), a start and a goal reachable
from it; the USV senses a window of the chart and the goal's offset (env.GridWorld.sense,
obs="local"), so that one network fits every chart. The agent and the loop do not change.

    env = Charts("islands:12-20:density=0.10-0.25", obs="local")
    obs, info = env.reset(seed=0); obs, reward, terminated, truncated, info = env.step(0)

A SPEC is a glob of map files ("maps/charts/train/*.txt") or a generator description
KIND:SIZES[:density=LOW-HIGH], KIND one of maps/generate.py's islands, archipelago, harbour,
SIZES a side or a range of sides ("12-24"), each episode's side and density drawn uniformly.
"""

import glob
import re
from dataclasses import dataclass

import numpy as np

from env import EnvConfig, GridWorld
from maps import generate
from settings import names, setting

GENERATED = ("islands", "archipelago", "harbour")  # the kinds a SPEC may draw from
VALIDATION = 20  # the tasks (chart, S, G) judge follows the greedy policy on, drawn once
SHAPING = ("none", "straight", "distance")  # training rewards: the paper's, or a potential on top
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


CHARTS_SETTINGS = tuple(n for n in names(ChartsConfig) if n not in names(EnvConfig))  # shaping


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
        self.obs_dim, self.n_actions = self.shown.obs_dim, self.shown.n_actions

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
        return self.world.reset()

    def step(self, action):
        """The task's step; with shaping the reward has F = gamma Phi(s') - Phi(s) added
        (`potential`), gamma the agent's discount: potential-based shaping
        (Ng, Harada and Russell 1999), which leaves the optimal policy of the paper's rewards
        unchanged; G's Phi is 0. Success and SPL, what is reported, do not see it."""
        before = self.world.position
        obs, reward, terminated, truncated, info = self.world.step(action)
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
        results = [world.greedy_route(agent) for world in self.validation]
        spl = [reached * world.shortest_path_length() / max(len(route) - 1, 1)
               for world, (route, reached) in zip(self.validation, results)]  # fmt: skip
        route, reached = results[0]
        return {"optimal": all(s == 1.0 for s in spl), "route": route, "reached": reached,
                "charts": {"success": float(np.mean([r for _, r in results])),
                           "spl": float(np.mean(spl)), "tasks": VALIDATION}}  # fmt: skip
