"""One run built: its settings, its env, what its map changes (each with its reason), its agent.

The paper's modules hold one plain default per setting (agent.Config, env.EnvConfig,
loop.DEFAULT_STEPS): the values the built-in 10 x 10 maps train with. Larger maps, longer routes
and the dynamic sea were measured to need other values (docs/deviations.md, docs/research/);
those rules live here and nowhere else. A setting that is given (a flag, a preset, a sweep's
--set, a checkpoint's record) is never changed by a rule. `build_run` builds every run that
train.py, study/compare.py and experiments/sweep.py train, a new one or one from a checkpoint
(nanoGPT's init_from); a run's files are written elsewhere (study/runs.py).

    run = build_run("maps/long/serpentine_24.txt", {}, "dueling", seed=0)
    print(run.describe())  # this map (a route of 122 moves on 24 x 24): gamma 0.98, ...
    history, evals, interrupted = loop.train(run.env, run.agent, run.steps)
"""

import importlib
import os
import re
from dataclasses import asdict, dataclass, field

from agent import Config, DQNAgent
from env import MAPS, EnvConfig, GridWorld
from loop import DEFAULT_STEPS
from settings import check_values, names
from study import checkpoint
from study.cli import flag

# --preset NAME: settings under the ones given beside it (the table of docs/deviations.md).
PRESETS = {
    "paper": dict(  # section III-C as written; where it is silent, its most literal reading
        lr=1e-4, gamma=0.9, tau=0.01, epsilon_start=0.5, batch_size=64, memory_size=3000,
        alpha=0.6, beta=0.4, beta_increment=0.001, hidden=(50, 20),
        obs="xy", start="fixed", edge="stay",  # the location as two coordinates, from S
    ),  # fmt: skip
    "standard": dict(loss="huber", rms_rho=0.99),  # a standard-strength DQN (Stable-Baselines3)
}
CONFIG_KEYS = names(Config)
RUN_KEYS = ("double",)  # a DQNAgent argument that is a setting too
TRAIN_MAPS = "train-maps:"  # a spec of many charts (beyond/charts.py), as train.py --train-maps gives it
KEPT_BY_LOAD = set(CONFIG_KEYS) | {"algo", "per", "double", "preset", "seed"}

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

@dataclass
class Change:
    """One setting the map changes: its name, its value, how a run's line shows it, and why."""

    name: str
    value: object
    words: str
    reason: str


def map_changes(env, given=(), steps=None, route=None):
    """The settings the map of `env` changes from the plain defaults, in the order they are
    shown; a name in `given` is left alone. steps: the run's budget if given (not a change);
    route: the BFS route's length, if known."""
    if env.kind == "charts":
        return charts_changes(given)
    route = env.shortest_path_length() if route is None else route
    cells, sea = env.height * env.width, env.kind == "sea"
    ruled = getattr(env, "rules", None) is not None  # a sea with the rules of the road on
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
    elif ruled:
        change("lr_end", 0.0, "a rate falling to 0 over the run", "with the rules on, a compliant "
               "route is found and lost again at a constant rate: the value of a turn that keeps "
               "a rule differs from one that breaks it by less than the noise of the steps")  # fmt: skip
    if very_long:
        change("double", True, "the double-DQN target", "the max of Eq. (1) leaves the values "
               "far from G too high, by more than a detour costs (van Hasselt et al. 2016)")  # fmt: skip
    if cells > SMALL_MAP_CELLS:
        decay = EPSILON_STEPS_PER_CELL * cells
        change("epsilon_decay_steps", decay, f"epsilon decaying over {decay:,} env steps",
               f"a map of {cells} cells takes longer to explore: {EPSILON_STEPS_PER_CELL} env "
               "steps a cell")  # fmt: skip
    per_cell = SEA_STEPS_PER_CELL if sea else STEPS_PER_CELL
    budget = max(DEFAULT_STEPS, per_cell * cells) * (2 if very_long or sea else 1)
    if steps is None and budget != DEFAULT_STEPS:
        why = [f"{per_cell} env steps a cell on {cells} cells"] if per_cell * cells > DEFAULT_STEPS else []
        why += ["twice the budget beyond 88 moves, where runs converge late"] if very_long else []
        if sea:
            why.append("twice the budget on a sea, whose late seeds converge after the single one")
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


# ------------------------------------------------------------------------- the maps
def beyond(name):
    """The module beyond/<name>.py, imported when a map or a job needs it, or None in a student
    copy made without the exercise that brings it (exercises.py make: the sea with exercise 10, many charts with exercise 11)."""
    try:
        return importlib.import_module(f"beyond.{name}")
    except ModuleNotFoundError as e:
        if e.name not in ("beyond", f"beyond.{name}"):
            raise  # the module is there but imports something missing: that is a bug to see
        return None


def setting_classes(kinds=("static",), given=()):
    """The settings dataclasses of a run on maps of `kinds` (env.kind's words): Config,
    EnvConfig, and SeaConfig on a sea, ChartsConfig over many charts (both if `given` names a
    setting neither paper class has, so that a misplaced one is named where it belongs).
    Nothing of beyond/ is imported for a static map."""
    paper = (Config, EnvConfig)
    misplaced = set(given) - set(RUN_KEYS) - set(CONFIG_KEYS) - set(names(EnvConfig))
    wanted = {"sea", "charts"} if misplaced else set(kinds)
    sea = beyond("sea") if "sea" in wanted else None
    charts = beyond("charts") if "charts" in wanted else None
    return [*paper, *([sea.SeaConfig] if sea else []), *([charts.ChartsConfig] if charts else [])]


def check_window(spec, given):
    """ValueError (one line) if the settings `given` (a dict) set a window without local
    sensing; over many charts (TRAIN_MAPS + a SPEC) local sensing is the default."""
    if str(spec).startswith(TRAIN_MAPS):
        return
    if "window" in given and given.get("obs") != "local":
        raise ValueError("--window: applies only with --obs local (the window the USV senses)")


def load_env(spec, **settings):
    """A GridWorld from a map number ('1'-'4') or a map file path, a Sea (beyond/sea.py) from a
    file with lane or current lines, or Charts (beyond/charts.py) from TRAIN_MAPS + a SPEC;
    settings: env.EnvConfig's (on a sea also SeaConfig's, over many charts ChartsConfig's) as
    keywords. ValueError naming the problem. beyond/ is imported only for what needs it."""
    kind, extra = map_kind(spec), set(settings) - set(names(EnvConfig))
    sea = beyond("sea") if kind == "sea" or extra else None
    charts = beyond("charts") if kind == "charts" or extra else None
    sea_given = sorted(extra & set(sea.SEA_SETTINGS if sea else ()))
    charts_given = sorted(extra & set(charts.CHARTS_SETTINGS if charts else ()))
    if kind == "charts":
        if sea_given:
            raise ValueError(f"{flag(sea_given[0])}: applies only to a dynamic sea, not with "
                             "--train-maps")  # fmt: skip
        if charts is None:
            raise ValueError(_not_in_copy("many charts", "beyond/charts.py", 11))
        return charts.Charts(str(spec)[len(TRAIN_MAPS) :], **settings)
    if charts_given:
        raise ValueError(f"{flag(charts_given[0])}: applies only with --train-maps")
    if kind == "sea":
        if sea is None:
            raise ValueError(f"{spec}: " + _not_in_copy("a dynamic sea", "beyond/sea.py", 10))
        return sea.Sea.from_file(spec, **settings)
    if sea_given:
        raise ValueError(f"{flag(sea_given[0])}: applies only to a dynamic sea (a map file with "
                         f"lane or current lines); {spec} is a static map")  # fmt: skip
    if spec.strip().lstrip("-").isdigit():
        number = int(spec)
        if number not in MAPS:
            raise ValueError(
                f"unknown map {spec}: built-in maps are {sorted(MAPS)}, or give a map file"
            )
        return GridWorld(number, **settings)
    if not os.path.exists(spec):
        raise ValueError(f"map file {spec}: no such file (or give a map number {sorted(MAPS)})")
    return GridWorld.from_file(spec, **settings)


def _not_in_copy(what, module, exercise):
    return (f"{what} needs {module}, which is not in this student copy (exercises.py make "
            f"brings it with exercise {exercise})")  # fmt: skip


SEA_LINE = re.compile(r"\s*(lane|current)\b")  # as beyond/sea.py's is_sea_text, without loading it


def is_sea_file(spec):
    """Whether `spec` names a file with lane or current lines (a dynamic sea)."""
    try:
        with open(spec, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError):
        return False  # a map number, or a file load_env reports on
    return any(SEA_LINE.match(line) for line in text.splitlines())


def map_kind(spec):
    """"sea" if `spec` names a file with lane or current lines, "charts" for TRAIN_MAPS + a
    SPEC, else "static" (env.kind)."""
    if str(spec).startswith(TRAIN_MAPS):
        return "charts"
    return "sea" if is_sea_file(spec) else "static"


# ------------------------------------------------------------------------- the builder
def build_run(spec, settings=None, algo="dueling", seed=0, steps=None, per=None, *, preset=None,
              init_from=None):
    """The run of (map, settings, algorithm, seed), read top to bottom: the settings, the env,
    what the map changes, the agent, the Run. ValueError (one line) naming what is wrong.

    spec: a map number, a map file, or TRAIN_MAPS + a SPEC; settings: {name: value} of the
    settings given (Config's, EnvConfig's, SeaConfig's, ChartsConfig's, and "double"), over
    the preset's, over a checkpoint's record; algo "dueling" (with PER, the paper's method) or
    "dqn" (uniform replay), per overriding the replay; steps: the budget if given.
    init_from: None for a new agent, or a checkpoint file (study/checkpoint.py) to go on from in
    its own env settings; it keeps its algorithm, hyperparameters and seed, and trains `steps`
    more (none unless given)."""
    given = {**PRESETS.get(preset, {}), **(settings or {})}
    agent = record = None
    if init_from is not None:
        refuse(set(settings or {}) & KEPT_BY_LOAD | ({"preset"} if preset else set()),
               "a loaded checkpoint keeps its algorithm, settings and seed")  # fmt: skip
        agent, record = checkpoint.load(init_from)
        checkpoint.check_kind(record, map_kind(spec), init_from, spec)
    # --- the settings: the checkpoint's record, then the preset, then the flags; checked once
    kinds = {map_kind(spec)} | ({checkpoint.recorded_kind(record)} if record else set())
    classes = setting_classes(kinds, given)
    env_names = set().union(*(names(c) for c in classes[1:]))
    unknown = sorted(set(given) - env_names - set(CONFIG_KEYS) - set(RUN_KEYS))
    if unknown:
        raise ValueError(f"unknown setting(s) {', '.join(unknown)}")
    for settings_class in classes:
        check_values(settings_class, given)
    env_given = {k: v for k, v in given.items() if k in env_names}
    check_window(spec, env_given)
    env_given = {**{k: v for k, v in (record or {}).items() if k in env_names}, **env_given}
    # --- the env, and what its map changes (the env built again only if a rule changes it)
    env = first = load_env(str(spec), **env_given)
    route = None if env.kind == "charts" else env.shortest_path_length()
    ruled = map_changes(env, route=route)
    kept = set(given) | set(env_given) | ({"steps"} if steps is not None else set())
    changes = [c for c in ruled if c.name not in kept]
    if agent is not None:  # a checkpoint's hyperparameters and budget are its own
        changes = [c for c in changes if c.name in env_names]
    env_changes = {c.name: c.value for c in changes if c.name in env_names}
    if env_changes:
        env = load_env(str(spec), **env_given, **env_changes)
    # --- the agent: new, or the checkpoint's
    if agent is None:
        rule = {c.name: c.value for c in changes}
        values = {k: v for k, v in {**rule, **given}.items() if k in CONFIG_KEYS}
        steps = steps if steps is not None else rule.get("steps", DEFAULT_STEPS)
        if values.get("lr_end") is not None and values.get("lr_decay_steps") is None:
            values["lr_decay_steps"] = steps  # a decaying rate falls over the whole run
        if env.kind == "charts":
            env.gamma = Config(**values).gamma  # the shaping is exact for the agent's discount
        double = given.get("double", rule.get("double", False))
        dueling = algo == "dueling"
        agent = DQNAgent(env.obs_dim, env.n_actions, Config(**values), dueling=dueling,
                         prioritized=dueling if per is None else bool(per), double=bool(double),
                         seed=seed)  # fmt: skip
        stated = asdict(first.settings)  # the env's settings as given, before the map's changes
        line = None
    else:
        checkpoint.check_fits(record, agent, env, init_from)
        if steps and agent.learning_rate == 0:  # a decaying rate has reached its end of 0
            raise ValueError(f"{init_from}: its learning rate has decayed to 0 (lr_end 0 after "
                             f"{agent.config.lr_decay_steps} env steps): more steps would not "
                             "change it")  # fmt: skip
        steps, stated, given = steps or 0, asdict(env.settings), env_given
        line = checkpoint.describe(init_from, agent, record, env)
    # --- the Run, with its warning and its description
    run = Run(env, agent, steps, changes, dict(given), stated, {c.name for c in ruled}, route,
              beyond_measured(env, route), line)  # fmt: skip
    run.line = run.line or run.describe("no setting changed by the map")
    return run


def refuse(dests, why):
    """ValueError "--flag: why" naming the first of the settings `dests` given, if any."""
    if dests:
        raise ValueError(f"{flag(sorted(dests)[0])}: {why}")


@dataclass
class Run:
    """A run ready to train: its env and agent, its budget, and what its map changed.

    given: the settings as given (a flag, a preset, a checkpoint's record); env_settings: the
    env's settings as given, before the map's changes (summary.json's env keys); ruled: the
    settings a rule changes on this map when not given; route: the BFS route's length in moves
    (None over many charts); warning: beyond_measured's line or None; line: what train.py
    prints of it (the line on a loaded checkpoint, else what the map changed)."""

    env: object
    agent: DQNAgent
    steps: int
    changes: list = field(default_factory=list)
    given: dict = field(default_factory=dict)
    env_settings: dict = field(default_factory=dict)
    ruled: set = field(default_factory=set)
    route: int | None = None
    warning: str | None = None
    line: str | None = None

    def describe(self, unchanged="the plain defaults"):
        """One line: what the map changed from the plain defaults (`unchanged` if nothing), and
        the given settings that a rule would have changed."""
        env = self.env
        route = self.route if self.route is not None else env.shortest_path_length()
        where = (f"a {'sea' if env.kind == 'sea' else 'map'} of {env.height} x {env.width}, "
                 f"a route of {route} moves")  # fmt: skip
        if env.kind == "charts":
            where = env.spec
        changed = ", ".join(c.words for c in self.changes) or unchanged
        kept = sorted(set(self.given) & self.ruled)
        kept_words = f"; given, so kept: {', '.join(kept)}" if kept else ""
        what = "these charts" if env.kind == "charts" else "this map"
        return f"{what} ({where}): {changed}{kept_words}"

    def record(self):
        """What summary.json records of the map's changes: [{setting, value, reason}]."""
        return [{"setting": c.name, "value": c.value, "reason": c.reason} for c in self.changes]


def beyond_measured(env, route=None):
    """A one-line warning if env's shortest route (`route` moves, if known) is longer, or its
    map larger, than the defaults were shown to plan, else None (over many charts: none)."""
    if env.kind == "charts":
        return None
    length = env.shortest_path_length() if route is None else route
    side = max(env.height, env.width)
    if length <= MEASURED_ROUTE and side <= MEASURED_SIDE:
        return None
    return (
        f"warning: the shortest route here is {length} moves on a {env.height} x {env.width} "
        f"map; the defaults are measured to plan routes of up to {MEASURED_ROUTE} moves on maps "
        f"of up to {MEASURED_SIDE} x {MEASURED_SIDE} (README, Limits): the greedy route may "
        "never reach G"
    )
