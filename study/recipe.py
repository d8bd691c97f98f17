"""What a map changes: the settings that follow the map, each with its reason, and a run built.

The paper's modules hold one plain default per setting (agent.Config, env.EnvConfig,
loop.DEFAULT_STEPS): the values the built-in 10 x 10 maps train with. Larger maps, longer routes
and the dynamic sea were measured to need other values (docs/deviations.md, docs/research/);
those rules live here and nowhere else. A setting that is given (a flag, a preset, a sweep's
--set) is never changed by a rule. train.py, study/compare.py and experiments/sweep.py build
every run with `build_run`.

    run = build_run("maps/long/serpentine_24.txt", {}, "dueling", seed=0)
    print(run.describe())  # this map (a route of 122 moves on 24 x 24): gamma 0.98, ...
    history, evals, interrupted = loop.train(run.env, run.agent, run.steps)
"""

from dataclasses import dataclass, field

from agent import Config, DQNAgent
from loop import DEFAULT_STEPS
from env import EnvConfig
from settings import names
from study.runs import CHARTS_SETTINGS, SEA_SETTINGS, check_window, load_env

LONG_ROUTE = 44  # beyond this many moves from S to G: gamma, episodes and the rate change
VERY_LONG_ROUTE = 88  # ... beyond this many: twice the budget, rate from 1e-3, double target
SMALL_MAP_CELLS = 200  # up to this many cells (14 x 14) epsilon decays over the plain 20,000
EPSILON_STEPS_PER_CELL = 100  # ... on a larger map over this many env steps per cell
STEPS_PER_CELL = 200  # the budget of a static map over 20 x 20: this many env steps per cell
SEA_STEPS_PER_CELL = 375  # ... of a sea over 14 x 14, whose states are its cells times phases
SMALL_SEA_CELLS = 100  # a sea of up to this many cells (the 9 x 9 encounters) keeps 128 x 128
CHARTS_STEPS = 600_000  # the budget of one agent over many charts (beyond/charts.py)
CHARTS_EPSILON_STEPS = 150_000  # ... and the env steps its epsilon decays over
MEASURED_ROUTE = 128  # every measured map of up to this many moves is planned (README, Limits)
MEASURED_SIDE = 32  # ... and the longest side of a map they were measured on

ENV_KEYS = names(EnvConfig) + SEA_SETTINGS + CHARTS_SETTINGS  # the env's, the sea's, Charts'

CONFIG_KEYS = names(Config)
RUN_KEYS = ("double",)  # a DQNAgent argument that is a setting too


@dataclass
class Change:
    """One setting the map changes: its name, its value, how a run's line shows it, and why."""

    name: str
    value: object
    words: str
    reason: str


def map_changes(env, given=(), steps=None):
    """The settings the map of `env` changes from the plain defaults, in the order they are
    shown; a name in `given` is left alone. steps: the run's budget if given (not a change)."""
    if env.kind == "charts":
        return charts_changes(given)
    route, cells, sea = env.shortest_path_length(), env.height * env.width, env.kind == "sea"
    long_route, very_long = route > LONG_ROUTE, route > VERY_LONG_ROUTE
    changes = []

    def change(name, value, words, reason):
        if name not in given:
            changes.append(Change(name, value, words, reason))

    if long_route:
        change("gamma", 0.98, "gamma 0.98", "at 0.95 the value of S is below 1 beyond 44 moves "
               "(10 x 0.95^45 = 0.99), and a detour hardly changes it")  # fmt: skip
        change("max_steps", 4 * route, f"episodes of 4 x {route} moves", "short episodes restart "
               "the exploring starts often enough for G's reward to spread back along the route")  # fmt: skip
    if sea:
        change("lr", 1e-3, "a rate of 1e-3", "on a sea the values of one cell differ from phase "
               "to phase by a few steps' wait: a faster rate learns the differences")  # fmt: skip
        if cells > SMALL_SEA_CELLS:  # measured: 128 x 128 learns the 9 x 9 encounter seas as well
            change("hidden", (256, 256), "256 x 256 hidden units", "a sea's states are its "
                   "cells times its phases")  # fmt: skip
    elif very_long:
        change("lr", 1e-3, "a rate of 1e-3", "far from G the values start too high and the TD "
               "errors that bring them down are small: a larger step")  # fmt: skip
    if long_route:
        change("lr_end", 0.0, "a rate falling to 0 over the run", "at a constant rate the noise "
               "of the steps is larger than the value a detour costs, so the route comes and goes")  # fmt: skip
    if very_long:
        change("double", True, "the double-DQN target", "the max of Eq. (1) leaves the values "
               "far from G too high, by more than a detour costs (van Hasselt et al. 2016)")  # fmt: skip
    if cells > SMALL_MAP_CELLS:
        decay = EPSILON_STEPS_PER_CELL * cells
        change("epsilon_decay_steps", decay, f"epsilon decaying over {decay:,} env steps",
               f"a map of {cells} cells takes longer to explore: {EPSILON_STEPS_PER_CELL} env "
               "steps a cell")  # fmt: skip
    per_cell = SEA_STEPS_PER_CELL if sea else STEPS_PER_CELL
    budget = max(DEFAULT_STEPS, per_cell * cells) * (2 if very_long else 1)
    if steps is None and budget != DEFAULT_STEPS:
        why = [f"{per_cell} env steps a cell on {cells} cells"] if per_cell * cells > DEFAULT_STEPS else []
        why += ["twice the budget beyond 88 moves, where runs converge late"] if very_long else []
        change("steps", budget, f"a budget of {budget:,} env steps", "; ".join(why))
    return changes


def charts_changes(given=()):
    """What training over many charts (beyond/charts.py) changes (docs/results.md has what they give)."""
    rules = [
        Change("steps", CHARTS_STEPS, f"a budget of {CHARTS_STEPS:,} env steps", "one agent "
               "for every chart: a new task every episode; with the track, 600,000 reach 82% of "
               "the held-out island pairs where 300,000 reach 73% (three seeds each)"),
        Change("epsilon_decay_steps", CHARTS_EPSILON_STEPS, f"epsilon decaying over "
               f"{CHARTS_EPSILON_STEPS:,} env steps", "long enough to explore a new chart's "
               "bays; the rest of the budget learns at epsilon 0.05"),
        Change("loss", "huber", "the Huber loss", "the shaped values reach tens: the one run "
               "with the squared loss (and a rate of 1e-3) diverged, the Huber runs did not"),
    ]  # fmt: skip
    return [c for c in rules if c.name not in given]


@dataclass
class Run:
    """A run ready to train: its env and agent, its budget, and what its map changed.

    given: the settings as given (a flag, a preset, a checkpoint's record); env_settings: the
    env's settings as given, before the map's changes (summary.json's env keys)."""

    env: object
    agent: DQNAgent
    steps: int
    changes: list = field(default_factory=list)
    given: dict = field(default_factory=dict)
    env_settings: dict = field(default_factory=dict)

    def describe(self, unchanged="the plain defaults"):
        """One line: what the map changed from the plain defaults (`unchanged` if nothing), and
        the given settings that a rule would have changed."""
        env = self.env
        where = (f"a {'sea' if env.kind == 'sea' else 'map'} of {env.height} x {env.width}, "
                 f"a route of {env.shortest_path_length()} moves")  # fmt: skip
        if env.kind == "charts":
            where = env.spec
        changed = ", ".join(c.words for c in self.changes) or unchanged
        kept = sorted(set(self.given) & _ruled(env))
        kept_words = f"; given, so kept: {', '.join(kept)}" if kept else ""
        what = "these charts" if env.kind == "charts" else "this map"
        return f"{what} ({where}): {changed}{kept_words}"

    def record(self):
        """What summary.json records of the map's changes: [{setting, value, reason}]."""
        return [{"setting": c.name, "value": c.value, "reason": c.reason} for c in self.changes]


def _ruled(env):
    """The names of the settings a rule changes on `env` when they are not given."""
    return {c.name for c in map_changes(env)}


def map_env(spec, env_settings, given=None):
    """(env, changes): the env of map `spec` with `env_settings` and the env settings its map
    changes (the episode length), unless in `given` (default: the keys of env_settings)."""
    given = set(env_settings) if given is None else set(given)
    env = load_env(str(spec), **env_settings)
    changes = [c for c in map_changes(env, given) if c.name in ENV_KEYS]
    return _with_env_changes(spec, env_settings, env, changes), changes


def _with_env_changes(spec, env_settings, env, changes):
    """`env`, built again with the env settings among `changes` (the episode length), if any."""
    ruled = {c.name: c.value for c in changes if c.name in ENV_KEYS}
    return load_env(str(spec), **env_settings, **ruled) if ruled else env


def build_run(spec, settings, algo="dueling", seed=0, steps=None, per=None):
    """The run of (map, settings, algorithm, seed): env, agent and budget, the map's rules
    applied to every setting not in `settings`.

    settings: {name: value} of the settings given (Config's, EnvConfig's, SeaConfig's, and
    "double"); algo "dueling" (with PER, the paper's method) or "dqn" (uniform replay), per
    overriding the replay; steps: the budget if given. ValueError naming a bad setting."""
    unknown = sorted(set(settings) - set(ENV_KEYS) - set(CONFIG_KEYS) - set(RUN_KEYS))
    if unknown:
        raise ValueError(f"unknown setting(s) {', '.join(unknown)}")
    env_given = {k: v for k, v in settings.items() if k in ENV_KEYS}
    check_window(spec, env_given)
    env = load_env(str(spec), **env_given)
    given = set(settings) | ({"steps"} if steps is not None else set())
    changes = map_changes(env, given, steps)
    env = _with_env_changes(spec, env_given, env, changes)
    ruled = {c.name: c.value for c in changes}
    steps = steps if steps is not None else ruled.get("steps", DEFAULT_STEPS)
    values = {**{k: v for k, v in ruled.items() if k in CONFIG_KEYS},
              **{k: v for k, v in settings.items() if k in CONFIG_KEYS}}  # fmt: skip
    if values.get("lr_end") is not None and values.get("lr_decay_steps") is None:
        values["lr_decay_steps"] = steps  # a decaying rate falls over the whole run
    dueling = algo == "dueling"
    if env.kind == "charts":
        env.gamma = Config(**values).gamma  # the shaping is exact for the agent's discount
    agent = DQNAgent(env.obs_dim, env.n_actions, Config(**values), dueling=dueling,
                     prioritized=dueling if per is None else bool(per),
                     double=bool(settings.get("double", ruled.get("double", False))),
                     seed=seed)  # fmt: skip
    stated = type(env.settings)(**env_given).as_dict()
    return Run(env, agent, steps, changes, dict(settings), stated)


def beyond_measured(env):
    """A one-line warning if env's shortest route is longer, or its map larger, than the
    defaults were shown to plan, else None (over many charts: none)."""
    if env.kind == "charts":
        return None
    length, side = env.shortest_path_length(), max(env.height, env.width)
    if length <= MEASURED_ROUTE and side <= MEASURED_SIDE:
        return None
    return (
        f"warning: the shortest route here is {length} moves on a {env.height} x {env.width} "
        f"map; the defaults are measured to plan routes of up to {MEASURED_ROUTE} moves on maps "
        f"of up to {MEASURED_SIDE} x {MEASURED_SIDE} (README, Limits): the greedy route may "
        "never reach G"
    )
