"""train.py as a user runs it: subprocess smoke runs for both algorithms and every bad input."""

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from env import GridWorld

ROOT = Path(__file__).resolve().parent.parent
SUMMARY_KEYS = {
    "env_kind",
    "unlike_the_paper",
    "map_changes",
    "this_map",
    "map",
    "algo",
    "seed",
    "obs",
    "start",
    "edge",
    "collision",
    "max_steps",
    "window",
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


@pytest.mark.parametrize("algo", [pytest.param("dqn", marks=pytest.mark.slow), "dueling"])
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


@pytest.mark.slow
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


@pytest.mark.slow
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
        (["--seeds", 3], "unrecognized arguments: --seeds 3"),  # a flag of --compare only
        (["--compare", "--seed", 3], "unrecognized arguments: --seed 3"),  # of one run only
        (["--memory-size", 100, "--learn-start", 500], "learning would never begin"),
        (["--map", tmp_path / "huge.txt"], "largest supported is 64 x 64"),
    ]


@pytest.mark.slow  # many subprocess runs: the second tier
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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
    """One set of defaults: with no flag given, no setting is given (a run takes Config()'s and
    EnvConfig()'s plain defaults and the map's rules); a flag given is a setting given."""
    import train
    from agent import Config
    from study.recipe import build_run

    args = train.build_parser().parse_args([])
    assert train.given_settings(args) == {}
    assert build_run("2", train.given_settings(args)).agent.config == Config()
    given = train.given_settings(train.build_parser().parse_args(["--n-step", "3", "--gamma", "0.5"]))
    assert given == {"n_step": 3, "gamma": 0.5}, "the flags reach the settings"
    flags = ["--loss", "huber", "--clip-grad", "10", "--init", "torch", "--rms-rho", "0.99"]
    standard = build_run("2", train.given_settings(train.build_parser().parse_args(flags))).agent.config
    assert (standard.loss, standard.clip_grad, standard.init, standard.rms_rho) == (
        "huber",
        10.0,
        "torch",
        0.99,
    ), "the flags of the standard-strength setting reach the Config"


@pytest.mark.slow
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
    """A route beyond recipe.MEASURED_ROUTE (the 130-move tuning serpentine), or a map beyond
    MEASURED_SIDE (an open 33 x 33 sea, 64 moves): one line says so and the run goes on; map 2
    (18 moves) gets none. The long route's run records the map's long-route settings."""
    from study.recipe import MEASURED_ROUTE, MEASURED_SIDE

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
    assert (summary["episode_length"], config["gamma"]) == (4 * 130, 0.98), "a long route's horizon"
    assert (config["lr_end"], config["lr_decay_steps"]) == (0.0, 60), "a falling rate, over --steps"
    proc = run("--map", 2, "--steps", 60, "--quiet", "--out", tmp_path / "short")
    assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr


def test_a_closed_pipe_ends_quietly(tmp_path):
    """`train.py ... | head -1` once head has gone: output into a pipe nobody reads ends the run
    without a traceback, with status 141 (128 + SIGPIPE), as a Unix tool ends."""
    out = tmp_path / "run"
    read, write = os.pipe()
    os.close(read)  # the reader has gone before the first line: every write fails
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), "--map", "2", "--steps", "300",
                           "--quiet", "--out", str(out)], stdout=write, stderr=subprocess.PIPE,
                          text=True, timeout=120)  # fmt: skip
    os.close(write)
    assert proc.returncode == 141 and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.slow
def test_the_readme_sample_is_what_map_2_prints(tmp_path):
    """The README's sample output of `python train.py --map 2 --algo dueling`: its first line
    and its verdict are the run's; the route drawn, the counts and the time are one machine's
    (the README says so)."""
    readme = (ROOT / "README.md").read_text()
    sample = re.search(r"```\n(this map.*?)```", readme, flags=re.S).group(1).splitlines()
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), "--map", "2", "--algo",
                           "dueling", "--quiet", "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    lines = proc.stdout.splitlines()
    assert lines[0] == sample[0], f"README: {sample[0]}\nrun:    {lines[0]}"
    verdict = "greedy route: 18 moves; BFS optimum: 18 moves"
    assert verdict in sample and verdict in lines, proc.stdout
