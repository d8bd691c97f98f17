"""python train.py --compare: statistics against hand-computed cases, and the command end to end."""

import csv
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from study import compare
from study import runs
from study import stats
from study import tables

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ["fig6_maps.png", "fig7_paths.png", "fig8_loss.png", "fig9_reward.png"]


def run(*args, timeout=240):
    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "--compare", *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def assert_png(path, min_size=(300, 300)):
    """A real, non-blank PNG of at least min_size (width, height) pixels."""
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG file"
    img = matplotlib.image.imread(path)
    h, w = img.shape[:2]
    assert w >= min_size[0] and h >= min_size[1], f"{path.name} is only {w}x{h} pixels"
    assert img[..., :3].std() > 0.05, f"{path.name} looks blank (pixel std {img.std():.3f})"


# ------------------------------------------------------------------------- statistics
def test_average_ranks_share_ties():
    np.testing.assert_array_equal(stats.average_ranks([3, 1, 2, 2]), [4, 1, 2.5, 2.5])
    np.testing.assert_array_equal(
        stats.average_ranks([math.inf, 5, math.inf]), [2.5, 1, 2.5]
    ), "runs that never converged (inf) tie with each other, above every finite value"


def test_bootstrap_ci_of_constant_and_spread_samples():
    assert stats.bootstrap_ci([7, 7, 7]) == (7.0, 7.0), "no spread, no interval"
    low, high = stats.bootstrap_ci([1, 2, 3, 4, 100])
    # The bootstrap median of 5 values is always one of the values, and with 10k resamples
    # both 1 (all draws <= 1 ... needs >= 3 of 5 draws equal to 1: P = 0.058) and 100 are rare
    # enough that the 95% interval is [1 or 2, 4 or 100]; it must contain the sample median 3.
    assert low in (1.0, 2.0) and high in (4.0, 100.0) and low <= 3 <= high
    assert stats.bootstrap_ci([1, 2, 3], seed=5) == stats.bootstrap_ci([1, 2, 3], seed=5)


def test_bootstrap_ci_keeps_inf_for_runs_that_did_not_converge():
    low, high = stats.bootstrap_ci([1000, math.inf, math.inf, math.inf])
    assert high == math.inf, "most runs never converged: the upper bound cannot be finite"
    assert low == 1000.0 or low == math.inf


def test_permutation_test_on_separated_and_equal_samples():
    # Exact one-sided p for complete separation of 5 vs 5 is 1 / C(10, 5) = 1/252 = 0.00397.
    p = stats.permutation_test([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
    assert 0.002 < p < 0.007, f"p = {p}, expected about 1/252 = 0.004"
    assert stats.permutation_test([6, 7, 8, 9, 10], [1, 2, 3, 4, 5]) > 0.99
    assert stats.permutation_test([5, 5, 5], [5, 5, 5]) == 1.0, "no difference: p = 1"
    # Censored runs: the 'slower' group never converged, the other always did.
    p = stats.permutation_test([9000, 11000, 12000], [math.inf] * 3)
    assert 0.03 < p < 0.07, f"p = {p}, expected about 1/C(6,3) = 0.05"


# ------------------------------------------------------------------------- the command
@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    proc = run("--seeds", 2, "--maps", 1, 3, "--steps", 800, "--jobs", 2, "--out", out)
    return out, proc


@pytest.mark.slow  # the `small` fixture runs a comparison
def test_small_comparison_writes_every_output(small):
    out, proc = small
    assert proc.returncode == 0, proc.stderr
    assert "runs 8/8 done" in proc.stderr, "a progress line counts the runs"
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == sorted(
        f"{a}_map{m}_seed{s}" for a in ("dqn", "dueling") for m in (1, 3) for s in (0, 1)
    )
    for d in (out / "runs").iterdir():
        summary = json.loads((d / "summary.json").read_text())
        assert summary["env_steps"] == 800, "fixed budget, no early stopping"
        assert (d / "history.csv").read_text().startswith("episode,")
    with open(out / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["map"], r["algo"]) for r in rows] == [
        ("1", "dqn"),
        ("1", "dueling"),
        ("3", "dqn"),
        ("3", "dueling"),
    ]
    assert all(r["seeds"] == "2" for r in rows)
    assert {float(r["paper_episode_steps"]) for r in rows} == {175.3, 111.3, 196.2, 170.4}
    md = (out / "table.md").read_text()
    assert md.count("| dueling |") == 2
    verdicts = [line for line in md.splitlines() if line.startswith("- map ")]
    assert [v.split(":")[0] for v in verdicts] == ["- map 1", "- map 3"], "one verdict per map"
    for name in FIGURES:
        assert_png(out / name)
    assert not (out / "ablation.png").exists(), "no ablation figure without --ablation"


@pytest.mark.slow
def test_rerun_skips_finished_runs_and_gives_the_same_table(small):
    out, first = small
    assert first.returncode == 0, first.stderr
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/summary.json")}
    table = (out / "table.csv").read_text()
    proc = run("--seeds", 2, "--maps", 1, 3, "--steps", 800, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "8 already complete, 0 to run" in proc.stderr
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps, "finished runs are not redone"
    assert (out / "table.csv").read_text() == table, "same runs, same table"


@pytest.mark.slow  # the `small` fixture runs a comparison
@pytest.mark.parametrize(
    "change",
    [["--steps", 900], ["--obs", "xy"], ["--start", "fixed"], ["--edge", "stay"], ["--gamma", 0.8]],
    ids=str,
)
def test_a_folder_of_other_runs_is_refused_not_mixed(small, change):
    """Runs of another budget, encoding, start or edge in the same --out would mix in one table."""
    out, first = small
    assert first.returncode == 0, first.stderr
    args = {"--steps": 800, **dict([change])}
    proc = run("--seeds", 2, "--maps", 1, 3, *[x for kv in args.items() for x in kv], "--out", out)
    assert proc.returncode == 2 and "holds runs of another setting" in proc.stderr, proc.stderr
    assert change[0].lstrip("-") in proc.stderr, "the message names what differs"
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.slow
def test_same_seeds_give_the_same_table_apart_from_times(small, tmp_path):
    out, _ = small
    proc = run("--seeds", 2, "--maps", 1, 3, "--steps", 800, "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr

    def without_times(path):
        with open(path) as f:
            return [
                {k: v for k, v in r.items() if k != "mean_episode_ms"} for r in csv.DictReader(f)
            ]

    assert without_times(tmp_path / "table.csv") == without_times(out / "table.csv")


def test_a_run_that_raises_does_not_lose_the_others(tmp_path):
    setting = {"steps": 300, "eval_every": 250, "patience": 8, "env": {"obs": "xy"}, "config": {}}
    tasks = [
        ("dqn", "1", 0, setting, str(tmp_path)),
        ("no-such-variant", "1", 0, setting, str(tmp_path)),
        ("dueling", "1", 0, setting, str(tmp_path)),
    ]
    failures, interrupted, ran = compare.run_all(tasks, jobs=2, quiet=True)
    assert not interrupted and ran == 2
    assert [name for name, _ in failures] == ["no-such-variant_map1_seed0"]
    assert "no-such-variant" in failures[0][1], "the error names what went wrong"
    assert runs.is_complete(tmp_path / "dqn_map1_seed0")
    assert runs.is_complete(tmp_path / "dueling_map1_seed0")
    assert not list(tmp_path.glob(".*tmp*")), "no half-written run is left behind"


@pytest.mark.slow
def test_ablation_adds_the_other_variants_and_its_figure(tmp_path):
    proc = run("--ablation", "--seeds", 1, "--maps", 2, "--steps", 600, "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "table.csv") as f:
        algos = [r["algo"] for r in csv.DictReader(f)]
    assert algos == ["dqn", "dueling", "dqn+per", "dueling+uniform", "dueling+double"]
    assert_png(tmp_path / "ablation.png")


@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_still_writes_the_table(tmp_path):
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "--compare",
        "--seeds",
        4,
        "--maps",
        1,
        "--steps",
        2500,
        "--jobs",
        1,
        "--out",
        tmp_path,
    ]
    proc = subprocess.Popen(
        list(map(str, cmd)), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 120
    for line in proc.stderr:  # wait until one run has finished
        if "runs 1/8 done" in line or time.time() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "rerun the same command to resume" in stderr
    finished = [d for d in (tmp_path / "runs").iterdir() if runs.is_complete(d)]
    assert 1 <= len(finished) < 8
    assert (tmp_path / "table.md").exists() and (tmp_path / "table.csv").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "0"], "--seeds"),
        (["--maps", "1", "7"], "unknown map 7"),
        (["--maps", "no/such/map.txt"], "no such file"),
        (["--steps", "-5"], "--steps"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    proc = run(*args, "--out", tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_unwritable_out_is_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    proc = run("--seeds", 1, "--maps", 1, "--out", blocker / "sub")
    assert proc.returncode == 2, proc.stderr
    assert "cannot create output directory" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_verdicts_follow_the_rank_test():
    def summaries(steps):
        return [
            {
                "converged_at_step": s,
                "mean_episode_steps": 1.0,
                "mean_episode_seconds": 0.1,
                "greedy_path_length": 5,
                "optimal_path_length": 5,
            }
            for s in steps
        ]

    found = {
        ("dueling", "1"): summaries([1000, 2000, 3000, 4000, 5000]),
        ("dqn", "1"): summaries([None] * 5),  # never converged: inf
        ("dueling", "2"): summaries([6000, 7000, None, None, None]),
        ("dqn", "2"): summaries([5000, 6500, 8000, None, None]),
        ("dueling", "3"): summaries([None] * 5),  # all tied: no direction
        ("dqn", "3"): summaries([None] * 5),
        ("dueling", "4"): summaries([None] * 5),
        ("dqn", "4"): summaries([1000, 2000, 3000, 4000, 5000]),
    }
    _, verdicts = tables.build_tables(found, ["dqn", "dueling"], ["1", "2", "3", "4"], 10_500)
    assert "converged faster than DQN" in verdicts["1"] and "5/5 vs 0/5" in verdicts["1"]
    assert "neither clearly faster nor slower" in verdicts["2"]
    assert "neither algorithm converged" in verdicts["3"] and "no claim to test" in verdicts["3"]
    assert "converged slower than DQN" in verdicts["4"]


@pytest.mark.slow  # a comparison run end to end
def test_a_budget_shorter_than_any_episode_still_gives_a_table(tmp_path):
    """With 5 env steps no episode finishes: the runs have no mean episode length, and the table
    says nan for it instead of stopping with a traceback."""
    proc = run("--seeds", 1, "--maps", 1, "--steps", 5, "--jobs", 1, "--out", tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    with open(tmp_path / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["mean_episode_steps"] for r in rows] == ["nan", "nan"]
