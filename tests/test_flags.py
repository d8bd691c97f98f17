"""train.py's flags and --compare's: one per setting, each honoured or refused, presets under the flags.

Every field of agent.Config and env.EnvConfig must have a flag (made from the field), and every
flag of a parser must either change what a run or a comparison does or be refused in one line:
a flag that is given is never dropped. A flag only one job has belongs to that job's parser
(train.py's, study/compare.py's, beyond/evaluate.py's), so the others do not know it.
"""

import argparse
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

import train
from agent import Config
from beyond.charts import CHARTS_SETTINGS, ChartsConfig
from env import EnvConfig
from study import checkpoint, compare
from beyond.sea import SEA_SETTINGS, SeaConfig
from study.cli import flag, given_dests

ROOT = Path(__file__).resolve().parent.parent
SEA = str(ROOT / "maps" / "seas" / "harbour_12.txt")
PARSER = train.build_parser()
OPTIONS = [a for a in PARSER._actions if a.option_strings and a.dest != "help"]
COMPARE = compare.build_parser()
COMPARE_OPTIONS = [a for a in COMPARE._actions if a.option_strings and a.dest != "help"]
RUN_OWN = {"train_maps", "map", "algo", "per", "double", "preset", "steps", "seed", "out", "save", "quiet",
           "plot_values", "animate", "no_early_stop", "eval_every", "patience"}  # fmt: skip


def other_value(action, tmp_path):
    """Command-line words that set `action` to a valid value other than its default."""
    name = action.option_strings[0]
    if action.nargs == 0:  # store_true / store_false
        return [name]
    fields = {f.name: f for f in dataclasses.fields(Config) + dataclasses.fields(SeaConfig)}
    special = {
        "map": ["3"],
        "preset": ["paper"],
        "out": [str(tmp_path / "elsewhere")],
        "save": [str(tmp_path / "a.npz")],
        "load": [str(tmp_path / "missing.npz")],
        "maps": ["1", "2"],
        "hidden": ["50", "20"],
        "gamma": ["0.9"],
        "lr_decay_steps": ["1000", "--lr-end", "1e-4"],  # a decay's length needs its end
        "window": ["3", "--obs", "local"],  # the window is what local sensing sees
        "safe": ["1", "--rules", "colreg"],  # a rule of the road; at 3 the harbour has no route
        "train_maps": ["islands:10-12"],
        "shaping": ["none", "--train-maps", "islands:10-12"],  # a setting of many charts
        "memory": ["chart", "--train-maps", "islands:10-12"],
    }
    if action.dest in special:
        return [name, *special[action.dest]]
    f = fields.get(action.dest)
    default = f.default if f is not None else action.default
    if action.choices:
        return [name, next(c for c in action.choices if c != default)]
    if default is None:
        return [name, "5"]
    if isinstance(default, float):
        return [name, repr(default / 2)]
    return [name, str(default + 1)]


def test_every_setting_has_a_flag_in_help():
    """`python train.py --help` lists --<field> for every Config and EnvConfig field."""
    proc = subprocess.run(
        [sys.executable, "train.py", "--help"], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    for f in dataclasses.fields(Config) + dataclasses.fields(EnvConfig):
        assert flag(f.name) in proc.stdout, f"--help lists no flag for the field {f.name}"


def test_given_dests_sees_a_flag_given_at_its_default():
    """--seed 0 is given even though 0 is the default: the refusal checks rely on this."""
    assert given_dests(PARSER, ["--seed", "0", "--quiet"]) == {"seed", "quiet"}
    assert given_dests(PARSER, ["--lr=0.001"]) == {"lr"}
    assert given_dests(PARSER, []) == set()


def compare_plan(argv, tmp_path):
    """What --compare would do with argv (check_args), or the one-line error it gives."""
    argv = ["--out", str(tmp_path / "cmp"), *argv]
    args = COMPARE.parse_args(argv)
    own = {a.dest for a in COMPARE._actions if a.default is not argparse.SUPPRESS}
    flags = {k: v for k, v in vars(args).items() if k not in own}
    try:
        return compare.check_args(args, {**train.PRESETS.get(args.preset, {}), **flags}), args
    except ValueError as e:
        return str(e), args


@pytest.mark.slow  # builds every map's env once per flag
def test_compare_honours_or_refuses_every_flag(tmp_path):
    """Each flag of --compare either changes the recorded setting (or what compare() reads:
    the variants, the maps, the output directory, the seeds, the workers, the progress) or is
    refused in one line that names it (a sea's setting on the static maps 1-4)."""
    (base_variants, base_envs, base_out, base_setting), base_args = compare_plan([], tmp_path)
    for action in COMPARE_OPTIONS:
        if action.dest == "out":
            continue
        words = other_value(action, tmp_path)
        (tmp_path / "cmp" / "setting.json").unlink(missing_ok=True)
        plan, args = compare_plan(words, tmp_path)
        if isinstance(plan, str):
            assert action.dest in SEA_SETTINGS, f"{words} refused: {plan}"
            named = plan.split(":")[0]  # the flag refused: this one, or the one it needs with it
            assert named in words and "applies only to a dynamic sea" in plan, (words, plan)
            (tmp_path / "cmp" / "setting.json").unlink(missing_ok=True)
            on_sea, _ = compare_plan([*words, "--maps", SEA], tmp_path)
            assert str(on_sea[3]["env"][action.dest]) == words[1], f"{words} on a sea: {on_sea}"
            continue
        variants, envs, out, setting = plan
        changed = (
            setting != base_setting
            or variants != base_variants
            or list(envs) != list(base_envs)
            or out != base_out
            or action.dest in ("seeds", "jobs", "quiet")
            and getattr(args, action.dest) != getattr(base_args, action.dest)
        )
        assert changed, f"{words} was accepted by --compare but changes nothing"
    out_plan, _ = compare_plan(["--out", str(tmp_path / "o2")], tmp_path)
    assert out_plan[2] == tmp_path / "o2"


def test_a_flag_of_one_job_is_unknown_to_the_others():
    """A single run's --map or --save beside --compare, and --compare's --seeds or the
    evaluation's --pairs beside a single run, end in one line naming the flag, exit status 2."""
    for argv in (["--compare", "--map", "3"], ["--compare", "--save", "a.npz"],
                 ["--map", "2", "--seeds", "3"], ["--map", "2", "--pairs", "3"]):  # fmt: skip
        proc = run(*argv)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (argv, proc.stderr)
        assert "unrecognized arguments" in lines[0] and argv[-2] in lines[0], (argv, lines)


def test_compare_records_what_changes_a_run(tmp_path):
    """setting.json holds the budget, the evaluation and every setting given: the map's rules
    (study/recipe.py) fill in the rest the same way at every rerun."""
    plan, _ = compare_plan(["--eval-every", "100", "--patience", "3", "--edge", "stay",
                            "--collision", "end", "--max-steps", "99", "--alpha", "0"], tmp_path)  # fmt: skip
    held = json.loads((tmp_path / "cmp" / "setting.json").read_text())
    assert (held["eval_every"], held["patience"]) == (100, 3)
    assert held["env"] == {"edge": "stay", "collision": "end", "max_steps": 99}
    assert held["config"] == {"alpha": 0.0}
    again, _ = compare_plan(["--collision", "stay"], tmp_path)
    assert isinstance(again, str) and "holds runs of another setting" in again
    assert "env.collision" in again and "eval_every" in again


@pytest.mark.parametrize("action", [
    pytest.param(a, marks=pytest.mark.slow) if a.dest in SEA_SETTINGS else a for a in OPTIONS
], ids=lambda a: a.option_strings[0])  # a sea's setting builds a sea and plans its optimum: slow
def test_a_single_run_honours_or_refuses_every_flag(action, tmp_path):
    """A single run's flag: a setting's reaches the agent's Config or the env's settings (a
    sea's is refused in one line on a static map); the rest are the run's own."""
    if action.dest in ("compare", "load"):
        return  # --compare switches mode; --load has its own test below
    words = other_value(action, tmp_path)
    argv = [*words, "--out", str(tmp_path / "run")] if action.dest != "out" else words
    args = PARSER.parse_args(argv)
    given = given_dests(PARSER, argv)
    if action.dest in SEA_SETTINGS:  # refused on a static map, honoured on a sea
        with pytest.raises(ValueError, match="applies only to a dynamic sea") as refused:
            train.build(args, given)
        assert str(refused.value).split(":")[0] in words, f"{words}: {refused.value}"
        argv += ["--map", SEA]
        run, _ = train.build(PARSER.parse_args(argv), given_dests(PARSER, argv))
        assert getattr(run.env.settings, action.dest) != getattr(SeaConfig(), action.dest)
        return
    run, out = train.build(args, given)
    env, agent = run.env, run.agent
    config_names = {f.name for f in dataclasses.fields(Config)}
    env_names = {f.name for f in dataclasses.fields(EnvConfig)}
    if action.dest in config_names:
        assert getattr(agent.config, action.dest) != getattr(Config(), action.dest)
    elif action.dest in env_names or action.dest in CHARTS_SETTINGS:
        assert getattr(env.settings, action.dest) != getattr(ChartsConfig(), action.dest)
    else:  # read by train.main (or build) itself; a flag added to the parser must be placed
        assert action.dest in RUN_OWN, f"{words}: neither refused nor read by a single run"


def test_a_preset_sets_and_a_flag_beside_it_wins(tmp_path):
    """--preset paper gives section III-C's values; --lr beside it overrides only the lr."""
    run, _ = train.build(PARSER.parse_args(["--preset", "paper", "--out", str(tmp_path)]), set())
    config, env = run.agent.config, run.env.settings
    assert (config.lr, config.gamma, config.memory_size, config.hidden) == (1e-4, 0.9, 3000, (50, 20))
    assert (config.alpha, config.beta, config.beta_increment, config.tau) == (0.6, 0.4, 0.001, 0.01)
    assert (env.obs, env.start, env.edge) == ("xy", "fixed", "stay")
    args = PARSER.parse_args(["--preset", "paper", "--lr", "0.001", "--obs", "rowcol"])
    run, _ = train.build(args, {"preset", "lr", "obs"})
    assert (run.given["lr"], run.given["gamma"], run.given["obs"]) == (0.001, 0.9, "rowcol")
    assert (run.agent.config.lr, run.env.settings.obs) == (0.001, "rowcol")
    run, _ = train.build(PARSER.parse_args(["--preset", "standard"]), {"preset"})
    assert run.given == {"loss": "huber", "rms_rho": 0.99}, "the rest: the plain defaults"


def test_every_preset_key_is_a_setting():
    """A misspelt preset key would be dropped silently: each must be a Config or EnvConfig field."""
    names = {f.name for f in dataclasses.fields(Config) + dataclasses.fields(EnvConfig)}
    for preset, values in train.PRESETS.items():
        assert set(values) <= names, f"preset {preset}: {sorted(set(values) - names)}"


def run(*args):
    return subprocess.run([sys.executable, "train.py", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=240)  # fmt: skip


@pytest.mark.slow  # trains, then runs train.py five times
def test_load_uses_the_checkpoints_env_settings_and_refuses_others(tmp_path):
    """--load keeps the checkpoint's algorithm, hyperparameters and env rules: the env flags not
    given come from the checkpoint (said in one line), a different one or a hyperparameter flag
    is refused in one line."""
    ckpt = tmp_path / "a.npz"
    proc = run("--map", 2, "--edge", "stay", "--start", "fixed", "--collision", "end", "--steps",
               200, "--learn-start", 50, "--quiet", "--out", tmp_path / "a", "--save", ckpt)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run("--map", 2, "--load", ckpt, "--out", tmp_path / "b")
    assert proc.returncode == 0, proc.stderr
    assert "env settings obs rowcol, start fixed, edge stay, collision end" in proc.stdout
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert (summary["edge"], summary["start"], summary["collision"]) == ("stay", "fixed", "end")
    for args, message in (
        (["--edge", "collide"], "trained with --edge stay, not collide"),
        (["--lr", "0.1"], "--lr: a loaded checkpoint keeps"),
        (["--algo", "dqn"], "--algo: a loaded checkpoint keeps"),
        (["--preset", "paper"], "--preset: a loaded checkpoint keeps"),
    ):
        proc = run("--map", 2, "--load", ckpt, "--out", tmp_path / "c", *args)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], (args, lines)
    agent, record = checkpoint.load(ckpt)
    assert record["edge"] == "stay" and agent.env_steps == 200


def test_a_preset_writes_to_its_own_directory(tmp_path, monkeypatch):
    """The default output directory names the preset, so that `--preset paper` never
    overwrites the defaults' run of the same map and seed (nor --compare's folder)."""
    monkeypatch.chdir(tmp_path)  # the default directories are relative: make them here
    args = PARSER.parse_args(["--preset", "paper", "--map", "3"])
    _, out = train.build(args, {"preset", "map"})
    assert out.name == "map3-dueling-paper-seed0"
    args = COMPARE.parse_args(["--preset", "paper"])
    plan = compare.check_args(args, train.PRESETS["paper"])
    assert plan[2] == Path("results/compare-paper")
