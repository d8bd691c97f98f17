"""The map's rules (study/recipe.py): which settings a map changes, that a given one never
changes, and that the run built from them is the one train.py, --compare and sweep.py train.

Open seas of n x n (S top-left, G bottom-right, a route of 2n - 2 moves) sit either side of each
line: 23 x 23 (44 moves) and 24 x 24 (46) around the long-route rules, 45 x 45 (88) and 46 x 46
(90) around the very long ones, 14 x 14 (196 cells) and 15 x 15 around the exploration rule.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from agent import Config, DQNAgent
from env import GridWorld
from loop import DEFAULT_STEPS
from beyond.sea import Sea, parse_sea
from study.recipe import (
    MEASURED_ROUTE, MEASURED_SIDE, beyond_measured, build_run, map_changes,
)  # fmt: skip

ROOT = Path(__file__).resolve().parent.parent
HARBOUR = ROOT / "maps" / "seas" / "harbour_12.txt"


def open_sea(n, tmp_path=None):
    """The text of an n x n map without obstacles (or, with tmp_path, a file holding it)."""
    text = "\n".join(["S" + "." * (n - 1)] + ["." * n] * (n - 2) + ["." * (n - 1) + "G"]) + "\n"
    if tmp_path is None:
        return text
    path = tmp_path / f"open_{n}.txt"
    path.write_text(text)
    return str(path)


def changed(env, given=()):
    """{setting: value} of what the map of env changes."""
    return {c.name: c.value for c in map_changes(env, given)}


def test_the_plain_defaults_are_the_papers_table_and_a_small_map_changes_none():
    """Config's plain defaults are the values the built-in maps train with; on map 2 (10 x 10,
    18 moves) no rule applies, so its agent is Config() exactly and its budget 80,000 steps."""
    assert changed(GridWorld(2)) == {}
    run = build_run("2", {}, "dueling", seed=0)
    assert run.agent.config == Config() and run.steps == DEFAULT_STEPS == 80_000
    assert (Config().lr, Config().gamma, Config().hidden) == (3e-4, 0.95, (128, 128))
    assert run.describe().endswith(": the plain defaults"), run.describe()


def test_the_horizon_follows_a_long_route_beyond_44_moves():
    """Beyond 44 moves: gamma 0.98, episodes of 4 L moves, a rate falling to 0 over the run."""
    short, long = GridWorld(open_sea(23)), GridWorld(open_sea(24))
    assert (short.shortest_path_length(), long.shortest_path_length()) == (44, 46)
    assert {"gamma", "max_steps", "lr_end"} & set(changed(short)) == set()
    assert {k: changed(long)[k] for k in ("gamma", "max_steps", "lr_end")} == {
        "gamma": 0.98, "max_steps": 4 * 46, "lr_end": 0.0}  # fmt: skip
    assert short.max_steps == 4 * 23 * 23, "the env's own plain default: 4 H W moves"


def test_beyond_88_moves_the_budget_doubles_the_rate_starts_at_1e3_and_the_target_is_double():
    short, long = GridWorld(open_sea(45)), GridWorld(open_sea(46))
    assert (short.shortest_path_length(), long.shortest_path_length()) == (88, 90)
    s, l = changed(short), changed(long)
    assert (s["steps"], l["steps"]) == (200 * 45 * 45, 2 * 200 * 46 * 46)
    assert ("double" in s, l["double"]) == (False, True)
    assert ("lr" in s, l["lr"]) == (False, 1e-3)
    assert "steps" not in changed(GridWorld(open_sea(20))), "400 cells: 80,000 is 200 a cell"
    assert changed(GridWorld(open_sea(21)))["steps"] == 200 * 21 * 21


def test_exploration_follows_the_number_of_cells_beyond_200():
    assert "epsilon_decay_steps" not in changed(GridWorld(open_sea(14)))  # 196 cells
    assert changed(GridWorld(open_sea(15)))["epsilon_decay_steps"] == 22_500
    assert changed(GridWorld(open_sea(20)))["epsilon_decay_steps"] == 40_000


def test_a_sea_has_its_own_rate_width_and_budget():
    """On a sea: lr 1e-3, 256 x 256 and twice the budget; the same chart without its traffic
    keeps the plain."""
    sea = Sea(HARBOUR.read_text())
    static = GridWorld(parse_sea(HARBOUR.read_text())[0])
    assert {k: changed(sea)[k] for k in ("lr", "hidden")} == {"lr": 1e-3, "hidden": (256, 256)}
    assert {"lr", "hidden", "steps"} & set(changed(static)) == set()
    assert changed(sea)["steps"] == 2 * 80_000, "144 cells: 375 a cell is below 80,000"
    big = Sea(open_sea(20) + "lane 5,0 5,10 back\n")
    assert changed(big)["steps"] == 2 * 375 * 20 * 20
    assert "lr_end" not in changed(sea), "a constant rate without the rules"


def test_with_the_rules_on_the_rate_falls_to_zero_over_the_whole_budget():
    sea = Sea(HARBOUR.read_text(), rules="colreg")
    assert changed(sea)["lr_end"] == 0.0
    run = build_run(str(HARBOUR), {"rules": "colreg"}, "dueling", 0)
    assert (run.agent.config.lr_end, run.agent.config.lr_decay_steps) == (0.0, run.steps)
    given = build_run(str(HARBOUR), {"rules": "colreg"}, "dueling", 0, steps=1000)
    assert given.agent.config.lr_decay_steps == 1000, "the rate falls over the budget given"
    small = Sea(open_sea(9) + "lane 5,0 5,8 back\n")  # 81 cells: the plain width is enough
    assert changed(small)["lr"] == 1e-3 and "hidden" not in changed(small)


def test_a_given_setting_is_never_changed_by_a_rule(tmp_path):
    """Every rule leaves a given setting alone: in map_changes, in build_run, on the command line."""
    long = open_sea(46, tmp_path)
    rules = changed(GridWorld.from_file(long))
    assert set(rules) == {"gamma", "max_steps", "lr", "lr_end", "double",
                          "epsilon_decay_steps", "steps"}  # fmt: skip
    assert changed(GridWorld.from_file(long), given=set(rules)) == {}
    given = {"gamma": 0.9, "max_steps": 99, "lr": 2e-4, "lr_end": 1e-5, "double": False,
             "epsilon_decay_steps": 500}  # fmt: skip
    run = build_run(long, given, "dueling", seed=0, steps=700)
    cfg = run.agent.config
    assert (cfg.gamma, cfg.lr, cfg.lr_end, cfg.epsilon_decay_steps) == (0.9, 2e-4, 1e-5, 500)
    assert (run.env.max_steps, run.agent.double, run.steps) == (99, False, 700)
    assert cfg.lr_decay_steps == 700, "a decaying rate falls over the run's own steps"
    assert "given, so kept" in run.describe(), run.describe()


def test_a_rate_given_an_end_falls_over_the_run_on_any_map():
    run = build_run("2", {"lr_end": 1e-5}, "dueling", seed=0, steps=700)
    assert (run.agent.config.lr_end, run.agent.config.lr_decay_steps) == (1e-5, 700)
    with pytest.raises(ValueError, match="lr_end=0.0 needs lr_decay_steps"):
        Config(lr_end=0.0)  # outside a run the decay needs its length


def test_the_run_line_says_what_the_map_changed_and_summary_json_records_it(tmp_path):
    """train.py prints one line naming the map's changes; summary.json records each with its
    reason in words."""
    out = tmp_path / "r"
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), "--map", open_sea(24, tmp_path),
                           "--steps", "60", "--quiet", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.splitlines()[0]
    assert line.startswith("this map (a map of 24 x 24, a route of 46 moves): gamma 0.98"), line
    assert "episodes of 4 x 46 moves" in line and "a rate falling to 0" in line, line
    summary = json.loads((out / "summary.json").read_text())
    assert line.startswith(summary["this_map"] + "; unlike the paper's section III-C"), line
    assert summary["unlike_the_paper"]["gamma"] == {"value": 0.98, "paper": 0.9}
    recorded = {c["setting"]: c for c in summary["map_changes"]}
    assert recorded["gamma"]["value"] == 0.98 and len(recorded["gamma"]["reason"]) > 20
    assert (summary["config"]["gamma"], summary["episode_length"]) == (0.98, 4 * 46)
    assert (summary["config"]["lr_end"], summary["config"]["lr_decay_steps"]) == (0.0, 60)


def test_an_agent_built_without_a_run_takes_the_plain_defaults():
    agent = DQNAgent(2, 4)
    assert agent.config == Config()
    assert agent.online.params["W1"].shape == (2, 128), "the network is built with those units"


def test_the_measured_suite_is_within_the_warning_and_longer_routes_are_not():
    """beyond_measured: no map of the measured long-route suite is warned of; the 130-move
    tuning serpentine and an open 33 x 33 sea are."""
    suite = sorted((ROOT / "maps" / "long").glob("*.txt"))
    suite += sorted((ROOT / "maps" / "long" / "generated").glob("*.txt"))
    warned = [p.name for p in suite if beyond_measured(GridWorld.from_file(p)) is not None]
    assert len(suite) == 12 and warned == [], "the measured suite (docs/results.md) is within"
    serpentine = GridWorld.from_file(ROOT / "maps/long/tuning/serpentine_24_seed103.txt")
    assert serpentine.shortest_path_length() == 130 > MEASURED_ROUTE
    assert "130 moves" in beyond_measured(serpentine)
    wide = GridWorld(open_sea(MEASURED_SIDE + 1))
    assert "33 x 33" in beyond_measured(wide)
    assert beyond_measured(GridWorld(2)) is None


@pytest.mark.research
def test_train_compare_and_sweep_build_the_same_run(tmp_path):
    """The one recipe: a sweep's build and --compare's run_one give the agent train.py gives."""
    sys.path.insert(0, str(ROOT / "experiments"))
    from sweep import build

    long = open_sea(46, tmp_path)
    env, agent, steps = build({}, long, "dueling", 0)
    run = build_run(long, {}, "dueling", seed=0)
    assert (agent.config, agent.double, steps, env.max_steps) == (
        run.agent.config, run.agent.double, run.steps, run.env.max_steps)  # fmt: skip
    assert not build({"double": False}, long, "dueling", 0, 300)[1].double
