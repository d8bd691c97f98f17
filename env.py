"""The USV grid world of the paper (Huang, Liu, Zhang; section III-B rewards, III-C environment).

The unmanned surface vessel (USV) moves one cell UP, DOWN, LEFT or RIGHT on a grid of open water
('.') and obstacles ('#', the paper's black blocks), from a start 'S' to a target point 'G'.
Rewards are the paper's (section III-B): +10 on reaching the target point (the episode ends),
-10 for a collision with an obstacle, 0 otherwise. The observation is the USV's location only, as
in the paper ("the current USV location information as input"), in one of three encodings (`obs`):
its (row, column) scaled to [-1, 1] ("xy", the paper's literal reading), a one-hot vector of the
cell ("onehot"), or a one-hot row beside a one-hot column ("rowcol", the default: with two
coordinates the network cannot draw the walls of cluttered maps; docs/deviations.md).
Training episodes start at a random open cell (start="random", exploring starts); the route
that is evaluated always starts at S.

Two choices the paper leaves open (docs/deviations.md):
- collision="stay": the USV bounces back to the cell it came from and the episode goes
  on; collision="end" terminates the episode, as in the classic maze.
- edge="collide": the edge of the map is a shore, a move off it is a collision like
  an obstacle (-10, then the collision rule); edge="stay" keeps the USV in place with reward 0.

These settings besides the map are the fields of EnvConfig, each with its default (the first
reading above), its help and its check (settings.py); train.py's flags, a checkpoint and
summary.json are made from them. `judge` follows the greedy policy of an agent from S and
compares it with the BFS optimum: the loop asks every env this, whatever kind it is.

The map format, the four maps and BFS are chart.py's. The API follows the Gymnasium
conventions without depending on it:

    env = GridWorld(2)
    obs, info = env.reset(); obs, reward, terminated, truncated, info = env.step(RIGHT)
"""

from dataclasses import asdict, dataclass, fields

import numpy as np

from chart import MAPS, MOVES, bfs, parse_layout, read_map_file
from settings import AT_LEAST_1, check_fields, setting

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3  # the actions: rows of chart.MOVES

REWARD_GOAL = 10.0  # section III-B: "the reward value is 10"
REWARD_COLLISION = -10.0  # section III-B: "the reward value is set to -10 as a penalty"
REWARD_STEP = 0.0  # section III-B: no collision, no arrival

COLLISION_MODES = ("stay", "end")
EDGE_MODES = ("stay", "collide")  # a move off the map: stay with reward 0, or a collision
OBS_ENCODINGS = ("xy", "onehot", "rowcol", "local")  # what the network is given of the state
START_MODES = ("fixed", "random")  # where a training episode begins: at S, or anywhere open
GOAL_SCALE = 32  # obs="local": the goal's offset in cells over this, clipped to [-1, 1]

@dataclass(frozen=True)
class EnvConfig:
    """The settings of a GridWorld besides its map (docs/deviations.md gives each one's reason)."""

    obs: str = setting("rowcol", "location encoding (see GridWorld.encode)", choices=OBS_ENCODINGS)
    start: str = setting(
        "random", "training episodes start at S, or at a random open cell", choices=START_MODES
    )
    edge: str = setting(
        "collide", "a move off the map: collide (-10) or stay (0)", choices=EDGE_MODES
    )
    collision: str = setting(
        "stay", "after a collision: bounce back and go on, or end the episode",
        choices=COLLISION_MODES,
    )  # fmt: skip
    max_steps: int | None = setting(
        None, "episode length in moves; none: 4 * H * W, time for a random walk to cross the map",
        AT_LEAST_1,
    )  # fmt: skip
    window: int = setting(
        4, "obs=local: the radius R of the (2R + 1) x (2R + 1) window of the chart the USV sees",
        AT_LEAST_1,
    )  # fmt: skip

    def __post_init__(self):
        check_fields(self)

    def as_dict(self):
        """{setting: value}, as a checkpoint and summary.json record them."""
        return asdict(self)


class GridWorld:
    """The USV grid world.

    layout: a map number (1-4, see MAPS) or a layout string in the same format.
    settings: the fields of EnvConfig as keywords (obs, start, edge, collision, max_steps);
        e.g. GridWorld(2, obs="xy", start="fixed"). The episode is truncated after max_steps
        moves.
    """

    Settings = EnvConfig  # the dataclass of this kind of env's settings
    kind = "static"  # what a checkpoint records of the env it was trained on
    episode_gif = "episode.gif"  # --animate's file of the final greedy episode, step by step

    def __init__(self, layout=2, *, source=None, **settings):
        if isinstance(layout, (int, np.integer)) and not isinstance(layout, bool):
            if layout not in MAPS:
                raise ValueError(f"unknown map {layout}; built-in maps are {sorted(MAPS)}")
            source = source or f"map {layout}"
            layout = MAPS[layout]
        elif not isinstance(layout, str):
            raise ValueError(f"layout must be a map number {sorted(MAPS)} or a layout string")
        unknown = sorted(set(settings) - {f.name for f in fields(self.Settings)})
        if unknown:
            raise ValueError(
                f"unknown {type(self).__name__} setting(s) {unknown}; see {self.Settings.__name__}"
            )
        self.settings = self.Settings(**settings)
        self.grid, self.start, self.goal = parse_layout(layout, source or "layout")
        self.height, self.width = self.grid.shape
        self._optimum = None  # the BFS route from S to G, searched when first asked
        cfg = self.settings
        self.max_steps = int(cfg.max_steps or 4 * self.height * self.width)
        self.collision, self.edge, self.obs = cfg.collision, cfg.edge, cfg.obs
        self.random_start = cfg.start == "random"
        self.rng = np.random.default_rng()
        self.n_actions = 4
        self.obs_dim = {
            "xy": 2,
            "onehot": self.height * self.width,
            "rowcol": self.height + self.width,
            "local": (2 * cfg.window + 1) ** 2 + 3,  # the window, the goal's offset, G in sight
        }[self.obs]
        # encode() of every cell, computed once, so that step() looks its observation up
        self._cell_obs = self.encode(*np.indices(self.grid.shape))  # (H, W, obs_dim)
        self.position = None
        self.steps = 0
        self._done = True

    @classmethod
    def from_file(cls, path, **kwargs):
        """Read a map from a text file in the format of MAPS."""
        text = read_map_file(path)
        return cls(text, source=str(path), **kwargs)

    def encode(self, row, col):
        """Observation of cells (row, col), in the encoding `self.obs`; arrays give (..., obs_dim).

        xy: (row, col) scaled to [-1, 1], 2 inputs: the network must carve every wall out of
            the plane with its ReLU kinks.
        onehot: 1 at input row * W + col, H * W inputs: each cell gets its own first-layer weights.
        rowcol: a one-hot row followed by a one-hot column, H + W inputs.
        local: what the USV senses, not where it is (`sense`): the same size on every map.
        """
        if self.obs == "local":
            return self.sense(row, col)
        if self.obs == "xy":
            row = np.asarray(row, dtype=np.float64)
            col = np.asarray(col, dtype=np.float64)
            y = 2.0 * row / max(self.height - 1, 1) - 1.0
            x = 2.0 * col / max(self.width - 1, 1) - 1.0
            return np.stack([y, x], axis=-1)  # (..., 2)
        row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
        if self.obs == "onehot":
            return np.eye(self.height * self.width)[row * self.width + col]  # (..., H * W)
        return np.concatenate([np.eye(self.height)[row], np.eye(self.width)[col]], axis=-1)

    def window(self, row, col):
        """The chart around cells (row, col) as the USV sees it: (..., 2R + 1, 2R + 1), R the
        `window` setting, 1 on land and beyond the map's edge, 0 on open water; the USV's own
        cell in the middle, rows down and columns across as on the map."""
        # EXERCISE 11: the USV's window on the chart, padded beyond the edge (local sensing)
        R = self.settings.window
        side = 2 * R + 1
        padded = np.pad(self.grid, R, constant_values=True)  # (H + 2R, W + 2R): the edge is land
        views = np.lib.stride_tricks.sliding_window_view(padded, (side, side))  # (H, W, side, side)
        return views[np.asarray(row), np.asarray(col)].astype(np.float64)  # (..., side, side)
        # END EXERCISE

    def sense(self, row, col):
        """obs="local" at cells (row, col): (..., (2R + 1)^2 + 3), the window flattened row by
        row, the goal's offset (rows, columns) over GOAL_SCALE clipped to [-1, 1] (the same
        meaning on every map size), and 1 if G lies inside the window. No absolute location:
        one network fits every chart, as PRIMAL's field of view and POGEMA's window."""
        row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
        R = self.settings.window
        rows, cols = self.goal[0] - row, self.goal[1] - col
        view = self.window(row, col).reshape(*row.shape, -1)
        offset = np.clip(np.stack([rows, cols], axis=-1) / GOAL_SCALE, -1.0, 1.0)
        in_sight = ((np.abs(rows) <= R) & (np.abs(cols) <= R)).astype(np.float64)[..., None]
        return np.concatenate([view, offset, in_sight], axis=-1)

    def move(self, position, action):
        """The dynamics without state: (next_position, reward, terminated) for one move."""
        # EXERCISE 9: the environment's step and rewards (paper section III-B)
        dr, dc = MOVES[action]
        r, c = position[0] + dr, position[1] + dc
        if not (0 <= r < self.height and 0 <= c < self.width):
            if self.edge == "collide":  # the edge of the chart is a shore, like a black block
                return position, REWARD_COLLISION, self.collision == "end"
            return position, REWARD_STEP, False  # off the edge: stay in place
        if self.grid[r, c]:
            return position, REWARD_COLLISION, self.collision == "end"
        if (r, c) == self.goal:
            return (r, c), REWARD_GOAL, True
        return (r, c), REWARD_STEP, False
        # END EXERCISE

    def reset(self, seed=None):
        """Start an episode at S, or at a random open cell with random_start ("exploring starts").

        `seed` (re)seeds the generator of the start cells, as in Gymnasium; the moves are
        deterministic.
        """
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.position = self.start
        if self.random_start:
            rows, cols = np.nonzero(~self.grid)
            i = self.rng.integers(len(rows))
            while (rows[i], cols[i]) == self.goal:
                i = self.rng.integers(len(rows))
            self.position = (int(rows[i]), int(cols[i]))
        self.steps = 0
        self._done = False
        return self._cell_obs[self.position].copy(), {"position": self.position}

    def step(self, action):
        """Apply an action in 0-3; returns (obs, reward, terminated, truncated, info)."""
        valid = isinstance(action, (int, np.integer)) and not isinstance(action, bool)
        if not valid or not 0 <= action < self.n_actions:
            raise ValueError(
                f"action must be an integer 0-3 (UP, DOWN, LEFT, RIGHT), got {action!r}"
            )
        if self.position is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset() to start a new one")
        before = self.position
        self.position, reward, terminated = self.move(before, int(action))
        self.steps += 1
        truncated = not terminated and self.steps >= self.max_steps
        self._done = terminated or truncated
        info = {"position": self.position, "collision": reward == REWARD_COLLISION}
        return self._cell_obs[self.position].copy(), reward, terminated, truncated, info

    def shortest_path(self):
        """The BFS-optimal route from S to G as a list of cells, S and G included."""
        if self._optimum is None:
            self._optimum = bfs(self.grid, self.start, self.goal)
        return list(self._optimum)

    def shortest_path_length(self):
        """The optimal number of moves from S to G (breadth-first search)."""
        return len(self.shortest_path()) - 1

    # --------------------------------------------------------------------- the greedy policy
    def greedy_route(self, agent):
        """Follow argmax_a Q from S: (route as a list of cells, reached_goal).

        agent: anything with q_values(obs (B, obs_dim)) -> (B, n_actions). The greedy action of
        every open cell comes from one batched forward pass; the route stops at the goal, at a
        collision, or when it revisits a cell (a loop never reaches the goal).
        """
        rows, cols = self.free_cells()
        actions = np.zeros(self.grid.shape, dtype=np.int64)  # (H, W)
        actions[rows, cols] = np.argmax(agent.q_values(self.encode(rows, cols)), axis=1)
        position, route, seen = self.start, [self.start], {self.start}
        while True:
            position, reward, terminated = self.move(position, actions[position])
            if position == self.goal:
                return route + [position], True
            if terminated or position in seen:
                return route, False
            route.append(position)
            seen.add(position)

    def judge(self, agent):
        """The greedy policy of `agent` from S against the BFS optimum: {"optimal": the route
        reaches G in the optimal number of moves, "route": its cells, "reached": it reaches G}."""
        route, reached = self.greedy_route(agent)
        optimal = reached and len(route) - 1 == self.shortest_path_length()
        return {"optimal": optimal, "route": route, "reached": reached}

    def episode_frames(self, agent):
        """One greedy episode from S as frames for a GIF: [(cell, phase, caption)]; on a static
        map the greedy route cell by cell (phase 0: nothing moves)."""
        route, reached = self.greedy_route(agent)
        end = "reached G" if reached else "stuck"
        return [(cell, 0, end if i == len(route) - 1 else "") for i, cell in enumerate(route)]

    def marks(self, phase=None):
        """What moves on the map, for a figure: vessels' tracks and cells in `phase`, currents as
        (cells, directions, probabilities). A static map has none of them."""
        return {"tracks": [], "vessels": np.zeros((0, 2)), "currents": None}

    def free_cells(self):
        """Every open cell as (rows, cols) arrays, for one batched forward pass over the grid."""
        return np.nonzero(~self.grid)

    def render(self, path=None):
        """The map as text; cells of `path` (a list of (row, col)) are drawn as '*'."""
        chars = np.where(self.grid, "#", ".")
        for r, c in path or ():
            chars[r, c] = "*"
        chars[self.start] = "S"
        chars[self.goal] = "G"
        return "\n".join("".join(row) for row in chars)
