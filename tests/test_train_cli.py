"""train.py as a user runs it: subprocess smoke runs for both algorithms and every bad input."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from env import GridWorld

ROOT = Path(__file__).resolve().parent.parent
SUMMARY_KEYS = {
    "map",
    "algo",
    "seed",
    "obs",
    "start",
    "edge",
    "collision",
    "max_steps",
    "episode_length",
    "config",
    "env_steps",
    "episodes",
    "converged_at_step",
    "greedy_path_length",
    "optimal_path_length",
    "reached_goal",
    "mean_episode_steps",
    "mean_episode_seconds",
    "wall_seconds",
}


def open_sea(h, w):
    """The text of an h x w map without obstacles, S in the top-left corner, G bottom-right."""
    return "\n".join(["S" + "." * (w - 1)] + ["." * w] * (h - 2) + ["." * (w - 1) + "G"])


def run(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("algo", ["dqn", "dueling"])
def test_smoke_run_writes_every_output(tmp_path, algo):
    out = tmp_path / "run"
    proc = run(
        "--map",
        2,
        "--algo",
        algo,
        "--steps",
        800,
        "--quiet",
        "--out",
        out,
        "--save",
        tmp_path / "a.npz",
        "--learn-start",
        200,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == SUMMARY_KEYS
    assert summary["map"] == 2 and summary["algo"] == algo and summary["env_steps"] == 800
    assert summary["optimal_path_length"] == 18
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    for col in [
        "episode",
        "env_steps",
        "return",
        "length",
        "loss",
        "epsilon",
        "beta",
        "seconds",
        "reached_goal",
    ]:
        assert col in header
    for png in ("curves.png", "route.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "BFS optimum: 18 moves" in proc.stdout


def test_same_seed_same_history(tmp_path):
    """Times aside, two runs with the same seed and arguments agree exactly."""
    outs = []
    for name in ("a", "b"):
        proc = run(
            "--map", 1, "--steps", 600, "--quiet", "--out", tmp_path / name, "--learn-start", 200
        )
        assert proc.returncode == 0, proc.stderr
        with open(tmp_path / name / "history.csv") as f:
            outs.append([{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)])
    assert outs[0] == outs[1]


def test_load_evaluates_and_continues(tmp_path):
    ckpt = tmp_path / "a.npz"
    first = run(
        "--map",
        2,
        "--steps",
        400,
        "--quiet",
        "--out",
        tmp_path / "r1",
        "--learn-start",
        100,
        "--save",
        ckpt,
    )
    assert first.returncode == 0, first.stderr
    proc = run("--map", 2, "--load", ckpt, "--out", tmp_path / "r2")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "r2" / "summary.json").read_text())["env_steps"] == 400
    proc = run("--map", 2, "--load", ckpt, "--steps", 200, "--quiet", "--out", tmp_path / "r3")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "r3" / "summary.json").read_text())["env_steps"] == 600


def test_map_file(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text("S....\n.###.\n...#G\n")
    proc = run("--map", path, "--steps", 300, "--quiet", "--out", tmp_path / "r")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["map"] == str(path)


def bad_inputs(tmp_path):
    (tmp_path / "binary.txt").write_bytes(b"\x00\xff\x10")
    (tmp_path / "ragged.txt").write_text("S..\n.G\n")
    (tmp_path / "not_ckpt.npz").write_text("nope")
    (tmp_path / "huge.txt").write_text("S" + "." * 64 + "\n" + "." * 64 + "G\n")  # 2 x 65
    return [
        (["--map", 9], "unknown map 9"),
        (["--map", tmp_path / "missing.txt"], "no such file"),
        (["--map", tmp_path], "cannot read map file"),
        (["--map", tmp_path / "binary.txt"], "binary"),
        (["--map", tmp_path / "ragged.txt"], "line 2"),
        (["--algo", "ppo"], "invalid choice"),
        (["--steps", 0], "must be positive"),
        (["--steps", "ten"], "expected a whole number"),
        (["--lr", -1], "--lr: must be above 0"),
        (["--lr", "nan"], "--lr: must be a finite number"),
        (["--gamma", "x"], "expected a number"),
        (["--load", tmp_path / "missing.npz"], "no such checkpoint"),
        (["--load", tmp_path / "not_ckpt.npz"], "not a checkpoint"),
        (["--seed", -1], "must be 0 or more"),
        (["--tau", 0], "must be above 0 and at most 1"),
        (["--save", tmp_path / "no_dir" / "a.npz"], "not writable"),
        (["--out", "/proc/no_such_dir"], "cannot create output directory"),
        (["--obs", "polar"], "invalid choice"),
        (["--start", "anywhere"], "invalid choice"),
        (["--n-step", 0], "--n-step: must be 1 or more"),
        (["--hidden", 50], "--hidden: expected 2 arguments"),
        (["--hidden", 50, 0], "--hidden: must be positive"),
        (["--alpha", -0.5], "--alpha: must be 0 or more"),
        (["--max-steps", 0], "--max-steps: must be 1 or more"),
        (["--preset", "fast"], "invalid choice"),
        (["--seeds", 3], "--seeds: applies only with --compare"),
        (["--compare", "--seed", 3], "--seed does not apply to --compare"),
        (["--memory-size", 100, "--learn-start", 500], "learning would never begin"),
        (["--map", tmp_path / "huge.txt"], "largest supported is 64 x 64"),
    ]


def test_bad_inputs_give_one_line_and_status_2(tmp_path):
    for args, message in bad_inputs(tmp_path):
        out = [] if "--out" in args else ["--out", tmp_path / "o"]
        proc = run(*args, *out)
        assert proc.returncode == 2, f"{args}: exit {proc.returncode}, stderr {proc.stderr!r}"
        lines = proc.stderr.strip().splitlines()
        assert (
            len(lines) == 1 and message in lines[0]
        ), f"{args}: expected one line with {message!r}, got {lines}"
        assert "Traceback" not in proc.stderr


def test_diverging_loss_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    """A NaN or inf loss (raised by DQNAgent.learn) ends train.py with status 1 and the message."""
    import train
    from agent import DQNAgent

    def diverge(self):
        raise FloatingPointError(f"loss became nan at learning step 7 (env step {self.env_steps})")

    monkeypatch.setattr(DQNAgent, "learn", diverge)
    with pytest.raises(SystemExit) as info:
        train.main(["--steps", "50", "--quiet", "--out", str(tmp_path / "o")])
    assert info.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "loss became nan at learning step 7" in err[0]


def test_ctrl_c_keeps_what_was_trained(tmp_path):
    """SIGINT mid-training: exit status 130, and history, summary and checkpoint are still written."""
    import signal
    import time

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "train.py"),
            "--steps",
            "200000",
            "--quiet",
            "--no-early-stop",
            "--out",
            str(out),
            "--save",
            str(tmp_path / "a.npz"),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not out.exists() and time.time() < deadline:  # the directory appears just before training
        time.sleep(0.1)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert 0 < summary["env_steps"] < 200000
    assert (tmp_path / "a.npz").exists()


def test_plot_values_and_animate_write_real_images(tmp_path):
    from PIL import Image

    out = tmp_path / "run"
    ckpt = tmp_path / "a.npz"
    proc = run(
        "--map",
        2,
        "--steps",
        1000,
        "--quiet",
        "--out",
        out,
        "--learn-start",
        200,
        "--plot-values",
        "--animate",
        "--save",
        ckpt,
    )
    assert proc.returncode == 0, proc.stderr
    with Image.open(out / "values.png") as im:
        assert im.format == "PNG" and im.size[0] >= 400 and im.size[1] >= 400
        assert np.asarray(im.convert("L")).std() > 10, "values.png looks blank"
    with Image.open(out / "route.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames >= 3, "one frame per checkpoint, and more"
        assert gif.size[0] >= 250 and np.asarray(gif.convert("L")).std() > 10
    # the values of a finished run, from its checkpoint, without training
    again = tmp_path / "again"
    proc = run("--map", 2, "--load", ckpt, "--plot-values", "--out", again, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert (again / "values.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (again / "route.gif").exists()


@pytest.mark.parametrize(
    "entry", ["exec(compile(open('train.py').read(), 'train.py', 'exec'))", "import agent"]
)
def test_older_python_gets_one_sentence_not_a_traceback(entry):
    """On Python 3.9 `int | None` in Config would be a TypeError at import; instead train.py and
    agent.py stop with one sentence that names the version needed (3.9 is simulated here)."""
    code = f"import sys; sys.version_info = (3, 9, 7); sys.argv = ['train.py']; {entry}"
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == (
        "this code needs Python 3.10 or later (it uses `int | None`); this is Python 3.9.7"
    )


def test_checkpoint_remembers_its_encoding_and_map_size(tmp_path):
    """A one-hot checkpoint has one input per cell of its map: loading it with another encoding,
    or on a map of another size, is a one-line error (status 2); on its own map it evaluates."""
    ckpt = tmp_path / "onehot.npz"
    proc = run("--map", 2, "--obs", "onehot", "--steps", 300, "--quiet", "--out", tmp_path / "a",
               "--save", ckpt, "--learn-start", 100)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["obs"] == "onehot"
    proc = run("--map", 3, "--obs", "onehot", "--load", ckpt, "--out", tmp_path / "b",
               "--plot-values")  # fmt: skip
    assert proc.returncode == 0, f"same size (10x10), same encoding: fits. {proc.stderr}"
    assert (tmp_path / "b" / "values.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for args, message in (
        (["--map", 2, "--obs", "xy"], "trained with --obs onehot, not xy"),
        (["--map", "maps/heldout_c.txt", "--obs", "onehot"], "is for a 10x10 map, this map is 12x12"),
    ):  # fmt: skip
        proc = run(*args, "--load", ckpt, "--out", tmp_path / "c")
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr


@pytest.mark.parametrize("obs", ["xy", "onehot", "rowcol"])
def test_value_map_reads_every_cell_in_its_encoding(tmp_path, obs):
    """plot_values draws Q of each open cell, whatever the encoding: a stand-in network whose
    Q is the row number it reads from its input must give a map of row numbers."""
    from PIL import Image

    import plots

    env = GridWorld(3, obs=obs)

    class RowValue:  # a stand-in agent: Q(s, a) = row of s, read back from the encoding
        dueling = False

        def q_values(self, x):
            row = {"xy": lambda: (x[:, 0] + 1) / 2 * (env.height - 1),
                   "onehot": lambda: np.argmax(x, axis=1) // env.width,
                   "rowcol": lambda: np.argmax(x[:, : env.height], axis=1)}[obs]()  # fmt: skip
            return np.repeat(np.asarray(row, float)[:, None], 4, axis=1)

    drawn = plots.plot_values(env, RowValue(), tmp_path / "v.png")
    expected = np.where(env.grid, np.nan, np.arange(env.height)[:, None] * np.ones(env.width))
    np.testing.assert_allclose(drawn, expected, atol=1e-6)
    with Image.open(tmp_path / "v.png") as im:
        assert np.asarray(im.convert("L"), float).std() > 10, "the value map looks blank"


def test_exploring_starts_flag_reaches_the_env_and_the_summary(tmp_path):
    """A corridor whose goal is 9 moves from S, with 5-step episodes: from S no episode can end
    early; from random cells some start within reach of the goal and do."""
    corridor = tmp_path / "corridor.txt"
    corridor.write_text("S........G\n")
    lengths = {}
    for start in ("fixed", "random"):
        out = tmp_path / start
        proc = run("--map", corridor, "--start", start, "--max-steps", 5, "--steps", 600,
                   "--learn-start", 100, "--quiet", "--out", out)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert json.loads((out / "summary.json").read_text())["start"] == start
        with open(out / "history.csv") as f:
            lengths[start] = [int(r["length"]) for r in csv.DictReader(f)]
    assert set(lengths["fixed"]) == {5}
    assert min(lengths["random"]) < 5


def test_edge_flag_reaches_the_env_and_the_summary(tmp_path):
    """A one-row map: with --edge collide the moves off the map are collisions (-10 each)."""
    corridor = tmp_path / "corridor.txt"
    corridor.write_text("S........G\n")
    for edge in ("stay", "collide"):
        out = tmp_path / edge
        proc = run("--map", corridor, "--edge", edge, "--steps", 300, "--learn-start", 100,
                   "--quiet", "--out", out)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert json.loads((out / "summary.json").read_text())["edge"] == edge
        with open(out / "history.csv") as f:
            returns = [float(r["return"]) for r in csv.DictReader(f)]
        if edge == "stay":  # no obstacle on the map: no -10 at all
            assert min(returns) >= 0
        else:  # half the actions (up, down) leave a one-row map
            assert min(returns) < 0
    proc = run("--map", corridor, "--edge", "wrap", "--quiet", "--out", tmp_path / "bad")
    assert proc.returncode == 2 and "--edge" in proc.stderr


def test_flag_defaults_are_the_env_and_config_defaults():
    """One set of defaults: with no flag given, train.py's settings are EnvConfig()'s and Config()
    (and no sea setting, which a static map would refuse)."""
    import train
    from agent import Config
    from env import EnvConfig

    args = train.build_parser().parse_args([])
    assert train.settings(args) == (Config(), EnvConfig().as_dict())
    changed, _ = train.settings(train.build_parser().parse_args(["--n-step", "3", "--gamma", "0.5"]))
    assert (changed.n_step, changed.gamma) == (3, 0.5), "the flags reach the Config"
    flags = ["--loss", "huber", "--clip-grad", "10", "--init", "torch", "--rms-rho", "0.99"]
    standard, _ = train.settings(train.build_parser().parse_args(flags))
    assert (standard.loss, standard.clip_grad, standard.init, standard.rms_rho) == (
        "huber",
        10.0,
        "torch",
        0.99,
    ), "the flags of the standard-strength setting reach the Config"


def test_step_budget_grows_with_the_map_beyond_20_by_20_and_doubles_beyond_88_moves():
    """loop.default_steps (deviations 43): 80,000 steps, or 200 per cell beyond 20 x 20; twice
    that on a shortest route of over 88 moves. Open seas of 45 x 45 (88 moves) and 46 x 46 (90
    moves) sit either side of the line."""
    from loop import default_steps

    assert default_steps(GridWorld(2)) == 80_000  # 10 x 10
    assert default_steps(GridWorld("S" + "." * 19 + "\n" + "." * 19 + "G")) == 80_000  # 2 x 20
    assert default_steps(GridWorld(open_sea(40, 40))) == 200 * 40 * 40  # 78 moves
    short, long = GridWorld(open_sea(45, 45)), GridWorld(open_sea(46, 46))
    assert (short.shortest_path_length(), long.shortest_path_length()) == (88, 90)
    assert (default_steps(short), default_steps(long)) == (200 * 45 * 45, 2 * 200 * 46 * 46)
    serpentine = GridWorld.from_file(ROOT / "maps" / "long" / "tuning" / "serpentine_24_seed103.txt")
    assert default_steps(serpentine) == 2 * 200 * 24 * 24, "130 moves on 24 x 24"


def test_double_target_and_a_faster_rate_beyond_88_moves_unless_given(tmp_path):
    """Deviations 44: on a shortest route of over 88 moves the double-DQN target
    (agent.double_for_map) and a rate that starts at 1e-3 (Config.for_map), the open seas of
    45 x 45 (88) and 46 x 46 (90) either side of the line; train.py takes the target unless
    --double or --no-double is given, and summary.json names what ran; a given lr is kept."""
    from agent import Config, double_for_map

    short, long = GridWorld(open_sea(45, 45)), GridWorld(open_sea(46, 46))
    assert not double_for_map(GridWorld(2))
    assert (double_for_map(short), double_for_map(long)) == (False, True)
    assert (double_for_map(short, True), double_for_map(long, False)) == (True, False), "given"
    assert (Config().for_map(short).lr, Config().for_map(long).lr) == (3e-4, 1e-3)
    assert Config(lr=2e-4).for_map(long).lr == 2e-4, "a given rate is kept"
    long_map = tmp_path / "sea46.txt"
    long_map.write_text(open_sea(46, 46) + "\n")
    expected = {(): "dueling+double", ("--no-double",): "dueling", ("--double",): "dueling+double"}
    for flags, algo in expected.items():
        out = tmp_path / f"run{len(flags)}{algo}"
        proc = run("--map", long_map, "--steps", 300, "--quiet", "--out", out, *flags)
        assert proc.returncode == 0, proc.stderr
        assert json.loads((out / "summary.json").read_text())["algo"] == algo, flags
    sys.path.insert(0, str(ROOT / "experiments"))
    from sweep import build  # a sweep's runs take the same rule, and --set double=False

    assert build({}, long_map, "dueling", 0, 300)[1].double
    assert not build({"double": False}, long_map, "dueling", 0, 300)[1].double
    out = tmp_path / "short"
    assert run("--map", 2, "--steps", 300, "--quiet", "--out", out).returncode == 0
    assert json.loads((out / "summary.json").read_text())["algo"] == "dueling", "18 moves: off"


def test_epsilon_decay_follows_the_map_unless_given():
    """Config.for_map: 20,000 env steps up to 200 cells, then 100 per cell; a given value stays."""
    from agent import Config, DQNAgent

    sea14, sea15, sea20 = (GridWorld(open_sea(n, n)) for n in (14, 15, 20))
    assert Config().for_map(GridWorld(2)).epsilon_decay_steps == 20_000  # 10 x 10
    assert Config().for_map(sea14).epsilon_decay_steps == 20_000  # 196 cells
    assert Config().for_map(sea15).epsilon_decay_steps == 22_500
    assert Config().for_map(sea20).epsilon_decay_steps == 40_000
    assert Config(epsilon_decay_steps=500).for_map(sea20).epsilon_decay_steps == 500
    assert DQNAgent(2, 4, Config()).config.epsilon_decay_steps == 20_000  # no map: a small map's


def test_the_horizon_follows_a_long_route_unless_given():
    """Config.for_map and GridWorld (deviations 41): up to 44 moves from S to G, gamma 0.95 and
    episodes of 4 * H * W moves; beyond, gamma 0.98 and episodes of 4 * L.
    Open seas of 23 x 23 (44 moves) and 24 x 24 (46 moves) sit either side of the line."""
    from agent import Config, DQNAgent

    short, long = GridWorld(open_sea(23, 23)), GridWorld(open_sea(24, 24))
    assert (short.shortest_path_length(), long.shortest_path_length()) == (44, 46)
    assert Config().for_map(short).gamma == 0.95
    assert Config().for_map(long).gamma == 0.98
    assert (short.max_steps, long.max_steps) == (4 * 23 * 23, 4 * 46)
    assert Config(gamma=0.9).for_map(long).gamma == 0.9, "a given gamma is kept"
    assert GridWorld(open_sea(24, 24), max_steps=99).max_steps == 99, "a given length is kept"
    assert DQNAgent(2, 4, Config()).config.gamma == 0.95, "no map: a short route's"


def test_the_learning_rate_decays_over_the_run_on_a_long_route_only():
    """Config.for_map (deviations 42): beyond 44 moves the rate falls to 0 over the run's steps;
    up to 44 it stays constant; a given end or length stays. Without the run's steps a long
    route's agent is refused by name rather than built with a constant rate."""
    from agent import Config, DQNAgent
    from loop import default_steps

    short, long = GridWorld(open_sea(23, 23)), GridWorld(open_sea(24, 24))
    assert (Config().for_map(short).lr_end, Config().for_map(short).lr_decay_steps) == (None, None)
    filled = Config().for_map(long, default_steps(long))
    assert (filled.lr_end, filled.lr_decay_steps) == (0.0, 115_200)
    assert Config().for_map(long, 5_000).lr_decay_steps == 5_000, "the run's own --steps"
    with pytest.raises(ValueError, match="needs lr_decay_steps.*for_map.env, steps"):
        DQNAgent(long.obs_dim, 4, Config().for_map(long))
    assert Config(lr_end=1e-5).for_map(long).lr_end == 1e-5, "a given end is kept"
    assert Config(lr_end=1e-5).for_map(short, 700).lr_decay_steps == 700, "given: on any map"
    kept = Config(lr_end=0.0, lr_decay_steps=300).for_map(long, 5_000)
    assert kept.lr_decay_steps == 300, "a given length is kept"


def test_load_refuses_to_train_on_when_the_rate_has_decayed_to_0(tmp_path):
    """A checkpoint whose learning rate has reached 0 would not learn: --load with --steps is
    refused in one line (exit 2); evaluating it (no --steps) still works."""
    ckpt = tmp_path / "a.npz"
    proc = run("--map", 2, "--steps", 400, "--lr-end", 0, "--lr-decay-steps", 300,
               "--learn-start", 50, "--quiet", "--out", tmp_path / "r", "--save", ckpt)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run("--map", 2, "--load", ckpt, "--steps", 100, "--quiet", "--out", tmp_path / "r2")
    assert proc.returncode == 2 and "learning rate has decayed to 0" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 + proc.stderr.count("usage:"), proc.stderr
    proc = run("--map", 2, "--load", ckpt, "--quiet", "--out", tmp_path / "r3")
    assert proc.returncode == 0, proc.stderr


def test_a_sea_has_its_own_learning_rate_and_width_unless_given():
    """Config.for_map: lr 3e-4 and 128 x 128 on a static map, 1e-3 and 256 x 256 on a dynamic
    sea (deviations 40); a value given is kept; an agent built without a map gets the static."""
    from agent import Config, DQNAgent
    from sea import Sea, parse_sea

    sea = Sea((ROOT / "maps" / "seas" / "harbour_12.txt").read_text())
    static = GridWorld(parse_sea((ROOT / "maps" / "seas" / "harbour_12.txt").read_text())[0])
    got = [(c.lr, c.hidden) for c in (Config().for_map(static), Config().for_map(sea))]
    assert got == [(3e-4, (128, 128)), (1e-3, (256, 256))], got
    given = Config(lr=5e-4, hidden=(64, 32)).for_map(sea)
    assert (given.lr, given.hidden) == (5e-4, (64, 32)), "a given lr and width are kept"
    agent = DQNAgent(2, 4, Config())
    assert (agent.config.lr, agent.config.hidden) == (3e-4, (128, 128))
    assert agent.online.params["W1"].shape == (2, 128), "the network is built with those units"


@pytest.mark.parametrize("flags, decay", [([], 40_000), (["--epsilon-decay-steps", "900"], 900)])
def test_train_gives_the_agent_the_maps_epsilon_decay(tmp_path, flags, decay):
    from study import checkpoint

    sea = tmp_path / "sea20.txt"
    sea.write_text(open_sea(20, 20) + "\n")
    proc = run("--map", sea, "--steps", 50, "--learn-start", 10, "--quiet", "--out", tmp_path / "r",
               "--save", tmp_path / "a.npz", *flags)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    agent, _ = checkpoint.load(tmp_path / "a.npz")
    assert agent.config.epsilon_decay_steps == decay


def test_a_route_longer_or_a_map_larger_than_measured_gets_a_one_line_warning(tmp_path):
    """A route beyond loop.MEASURED_ROUTE (the 130-move tuning serpentine), or a map beyond
    MEASURED_SIDE (an open 33 x 33 sea, 64 moves): one line says so and the run goes on; map 2
    (18 moves) gets none. The long route's run records item 41's and item 42's settings."""
    from loop import MEASURED_ROUTE, MEASURED_SIDE

    serpentine = ROOT / "maps" / "long" / "tuning" / "serpentine_24_seed103.txt"
    wide = tmp_path / "wide.txt"
    wide.write_text(open_sea(MEASURED_SIDE + 1, MEASURED_SIDE + 1) + "\n")
    assert GridWorld.from_file(serpentine).shortest_path_length() == 130 > MEASURED_ROUTE
    assert GridWorld.from_file(wide).shortest_path_length() <= MEASURED_ROUTE
    for path, route in ((serpentine, "130 moves"), (wide, "64 moves on a 33 x 33 map")):
        out = tmp_path / path.stem
        proc = run("--map", path, "--steps", 60, "--quiet", "--out", out)
        assert proc.returncode == 0, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and route in lines[0], lines
        assert f"up to {MEASURED_ROUTE} moves on maps of up to {MEASURED_SIDE}" in lines[0], lines
    summary = json.loads((tmp_path / serpentine.stem / "summary.json").read_text())
    config = summary["config"]
    assert (summary["episode_length"], config["gamma"]) == (4 * 130, 0.98), "item 41"
    assert (config["lr_end"], config["lr_decay_steps"]) == (0.0, 60), "item 42: over --steps"
    proc = run("--map", 2, "--steps", 60, "--quiet", "--out", tmp_path / "short")
    assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr
    from loop import beyond_measured

    suite = sorted((ROOT / "maps" / "long").glob("*.txt"))
    suite += sorted((ROOT / "maps" / "long" / "generated").glob("*.txt"))
    warned = [p.name for p in suite if beyond_measured(GridWorld.from_file(p)) is not None]
    assert len(suite) == 12 and warned == [], "the measured suite (docs/results.md) is within"
