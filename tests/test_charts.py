"""Local sensing (env.GridWorld.sense), many charts (beyond/charts.py) and the navigation judge
(beyond/navigate.py), each on cases small enough to check by hand."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from beyond.charts import Charts, parse_spec
from env import GOAL_SCALE, GridWorld
from beyond import navigate

ROOT = Path(__file__).resolve().parent.parent
# S at (0,0), G at (1,3); land at (0,1) and (2,3)
SMALL = "S#..\n...G\n...#"


# ------------------------------------------------------------------ what the USV senses
def test_local_sensing_is_the_window_the_goals_offset_and_g_in_sight():
    """obs=local, R = 1, at S (0,0): the 3 x 3 window row by row, then (G - USV) / GOAL_SCALE
    = (1, 3) / 32, then 0 (G is 3 columns away, outside a window of radius 1)."""
    env = GridWorld(SMALL, obs="local", window=1)
    obs = env.encode(0, 0)
    assert env.obs_dim == 9 + 3 and obs.shape == (12,)
    np.testing.assert_array_equal(obs[:9], [1, 1, 1, 1, 0, 1, 1, 0, 0])
    np.testing.assert_allclose(obs[9:11], [1 / GOAL_SCALE, 3 / GOAL_SCALE])
    assert obs[11] == 0.0
    near = env.encode(1, 2)  # G one column to the right: in sight
    np.testing.assert_allclose(near[9:], [0, 1 / GOAL_SCALE, 1.0])


def test_the_goals_offset_is_clipped_and_the_input_size_is_the_same_on_every_map():
    """On a 40-column map G is 39 columns away: the offset reads 1 (clipped), and the input is
    as wide as on a 3 x 4 map: one network fits both."""
    wide = GridWorld("S" + "." * 38 + "G", obs="local", window=2)
    assert wide.obs_dim == GridWorld(SMALL, obs="local", window=2).obs_dim == 25 + 3
    np.testing.assert_allclose(wide.encode(0, 0)[25:27], [0.0, 1.0])  # 39 / 32, clipped


def test_the_observation_of_every_cell_is_looked_up_from_sense():
    env = GridWorld(SMALL, obs="local", window=2, start="fixed")
    env.reset()
    obs, *_ = env.step(1)  # DOWN from S to (1,0)
    np.testing.assert_array_equal(obs, env.sense(1, 0))


# ------------------------------------------------------------------ many charts
def test_a_spec_is_a_glob_or_a_generator(tmp_path):
    (tmp_path / "a.txt").write_text(SMALL)
    assert parse_spec(str(tmp_path / "*.txt")) == ("files", [str(tmp_path / "a.txt")])
    assert parse_spec("islands:12-24:density=0.10-0.25") == (
        "generate", "islands", (12, 24), (0.10, 0.25))  # fmt: skip
    assert parse_spec("harbour:16") == ("generate", "harbour", (16, 16), (0.1, 0.1))
    for bad, named in [("islandz:12", "expected KIND:SIDES"), (str(tmp_path / "*.map"), "no map"),
                       ("islands:30-12", "sides must be"), ("islands:12:density=0.7", "densities")]:  # fmt: skip
        with pytest.raises(ValueError, match=named):
            parse_spec(bad)


def test_every_episode_is_a_new_task_with_g_reachable_and_seeded(tmp_path):
    """reset() draws a chart, S and G reachable from S; the same seed, the same tasks."""
    env = Charts("islands:12-16:density=0.1-0.25")
    tasks = []
    for seed in (3, 3):
        env.reset(seed=seed)
        seen = [(env.world.height, env.world.start, env.world.goal)]
        for _ in range(4):
            env.reset()
            world = env.world
            assert world.distance[world.start] > 0, "G must be reachable from S, and not S"
            assert world.max_steps == 4 * world.distance[world.start]
            seen.append((world.height, world.start, world.goal))
        tasks.append(seen)
    assert tasks[0] == tasks[1]
    assert len({t[0] for t in tasks[0]}) > 1 or len(set(tasks[0])) > 1


def test_the_shaping_adds_gamma_phi_after_minus_phi_before():
    """On SMALL, with S (0,0) and G (1,3): BFS distances 4 at S, 3 at (1,0). DOWN: reward
    0 + 0.95 * (-3) - (-4) = 1.15; a bump into (0,1): -10 + 0.95 * (-4) + 4 = -9.8. With the
    straight line: DOWN from (0,0) to (1,0), 0 + 0.95 * (-3) + sqrt(10)."""
    straight = Charts(str(ROOT / "maps" / "heldout_a.txt"))
    straight.world = navigate.world(GridWorld(SMALL).grid, (0, 0), (1, 3), {"obs": "local"})
    straight.world.reset()
    assert straight.step(1)[1] == pytest.approx(0.95 * -3 + np.sqrt(10))
    env = Charts(str(ROOT / "maps" / "heldout_a.txt"), shaping="distance")
    env.world = navigate.world(GridWorld(SMALL).grid, (0, 0), (1, 3), {"obs": "local"})
    env.world.distance = np.array([[4, -1, 2, 1], [3, 2, 1, 0], [4, 3, 2, -1]])
    env.world.reset()
    assert env.step(1)[1] == pytest.approx(0.95 * -3 + 4)
    env.world.reset()
    assert env.step(3)[1] == pytest.approx(-10 + 0.95 * -4 + 4)
    plain = Charts(str(ROOT / "maps" / "heldout_a.txt"), shaping="none")
    plain.world = env.world
    env.world.reset()
    assert plain.step(1)[1] == 0.0


def test_charts_need_local_sensing_and_draw_their_own_starts():
    with pytest.raises(ValueError, match="needs --obs local"):
        Charts("islands:12", obs="rowcol")
    with pytest.raises(ValueError, match="--start"):
        Charts("islands:12", start="fixed")


# ------------------------------------------------------------------ the navigation judge
class Table:
    """An agent whose greedy action is one fixed action everywhere (and, given, one second
    best)."""

    def __init__(self, action, second=None):
        self.action, self.second = action, second

    def q_values(self, obs):
        q = np.zeros((len(obs), 4))
        q[:, self.action] = 1.0
        if self.second is not None:
            q[:, self.second] = 0.5
        return q


def test_the_judge_tells_reaching_bumping_and_looping_apart():
    """S (1,0), G (1,3) on an open 3 x 4 map: always RIGHT reaches G in 3 moves (SPL 1);
    always UP bumps the edge; the rule reaches G on the straight route."""
    task = navigate.world(np.zeros((3, 4), dtype=bool), (1, 0), (1, 3), {})
    assert navigate.greedy(Table(3))(task) == ([(1, 0), (1, 1), (1, 2), (1, 3)], "reached")
    assert navigate.greedy(Table(0))(task)[1] == "collision"
    assert navigate.rule(task) == ([(1, 0), (1, 1), (1, 2), (1, 3)], "reached")
    assert navigate.bfs(task)[1] == "reached"


def test_the_rule_goes_round_an_island_without_coming_back():
    """A wall between S and G: the rule steps round it, never back to a cell it has left
    while another neighbour is free, and reaches G."""
    grid = GridWorld("S.#..\n..#..\n....G").grid
    task = navigate.world(grid, (0, 0), (2, 4), {})
    route, outcome = navigate.rule(task)
    assert outcome == "reached" and len(route) == len(set(route))


def test_evaluate_scores_every_policy_on_the_same_pairs(tmp_path):
    path = tmp_path / "c.txt"
    path.write_text("S....\n.##..\n....G\n")
    rows = navigate.evaluate([str(path)], {"rule": navigate.rule, "bfs": navigate.bfs}, k=8)
    by = {r["policy"]: r for r in rows}
    assert by["bfs"]["success"] == 1.0 and by["bfs"]["spl"] == 1.0
    assert 0 < by["rule"]["spl"] <= by["rule"]["success"] <= 1.0
    assert abs(sum(by["rule"][k] for k in navigate.OUTCOMES[1:]) + by["rule"]["success"] - 1) < 1e-12
    again = navigate.evaluate([str(path)], {"bfs": navigate.bfs}, k=8)
    assert again[0] == by["bfs"], "the same chart and seed: the same pairs"


def test_the_free_space_planner_plans_through_unseen_water_and_replans_at_the_wall():
    """G inside a cup of land open to the south; S (2,0) to its west; window R = 1. The planner
    takes the unseen cup for water and heads straight at G until the window shows the wall at
    (2,2); it replans north (with the cup's top unseen, as short as south), is turned by the
    cup's top, and goes round into the opening: 15 moves where BFS on the whole chart takes 7.
    It never enters land. With the whole chart seen from the start (R = 6) it follows a BFS
    route from the first step."""
    grid = GridWorld(".......\n..###..\nS.#G#..\n..#.#..\n.......").grid
    near = navigate.world(grid, (2, 0), (2, 3), {"obs": "local", "window": 1})
    route, outcome = navigate.free_space(near)
    assert outcome == "reached" and not any(grid[c] for c in route), route
    assert route[1] == (2, 1), "unseen cells are water: straight at G first"
    assert route[-3:] == [(4, 3), (3, 3), (2, 3)], "into the cup through its opening"
    assert (len(route) - 1, near.shortest_path_length()) == (15, 7), route
    far = navigate.world(grid, (2, 0), (2, 3), {"obs": "local", "window": 6})
    route, outcome = navigate.free_space(far)
    assert outcome == "reached" and len(route) - 1 == far.shortest_path_length() == 7


def test_the_free_space_planner_reaches_g_on_every_pair_of_random_charts():
    """On 30 seeded random charts (islands of land, some cells cut off), every (S, G) pair the
    judge draws (G reachable from S) is reached, the route never enters land and never
    revisits more than the replanning needs (no loops: it always ends)."""
    rng = np.random.default_rng(7)
    for i in range(30):
        grid = rng.random((int(rng.integers(5, 14)), int(rng.integers(5, 14)))) < 0.3
        for start, goal in navigate.pairs(grid, 3, rng):
            task = navigate.world(grid, start, goal, {"obs": "local", "window": int(1 + i % 4)})
            route, outcome = navigate.free_space(task)
            assert outcome == "reached" and route[-1] == goal, (i, start, goal)
            assert not any(grid[c] for c in route), f"chart {i}: the planner entered land"
            assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(route, route[1:]))


def test_the_mask_lets_the_q_values_choose_only_fresh_water():
    """An agent whose Q-values always prefer UP, on an open 3 x 4 chart from S (1,0) to G (1,3):
    greedy, it bumps the edge; masked, UP is taken once (into water), then the visited cells
    are closed to it and it goes on by the best fresh move until it reaches G."""
    task = navigate.world(np.zeros((3, 4), dtype=bool), (1, 0), (1, 3), {})
    prefers_up = Table(0, second=3)
    assert navigate.greedy(prefers_up)(task)[1] == "collision"
    route, outcome = navigate.masked(prefers_up)(task)
    assert outcome == "reached" and route[1] == (0, 0), route
    assert len(route) == len(set(route)), "never back onto a visited cell while one is fresh"
    assert not any(task.grid[c] for c in route)


def test_the_track_is_a_second_window_of_the_cells_visited():
    """memory="track", R = 1, on SMALL from S (0,0) to (1,0) then (1,1): the observation is the
    view of sense, then a 3 x 3 window with 1 on the cells visited this episode: at (1,1) the
    cells (0,0), (1,0) and (1,1) are up-left, left and the middle."""
    from beyond.charts import Memory

    task = GridWorld(SMALL, obs="local", window=1)
    mem = Memory(task, "track")
    for cell in [(0, 0), (1, 0), (1, 1)]:
        mem.visit(cell)
    obs = mem.observe((1, 1))
    assert obs.shape == (Memory.obs_dim(1, "track"),) == (9 + 3 + 9,)
    np.testing.assert_array_equal(obs[:12], task.sense(1, 1))
    np.testing.assert_array_equal(obs[12:].reshape(3, 3), [[1, 0, 0], [1, 1, 0], [0, 0, 0]])


def test_the_remembered_chart_keeps_what_the_window_showed_and_marks_the_rest_unseen():
    """memory="chart", R = 1: after (0,0) and (1,0) on SMALL the remembered chart is known in
    columns 0-1 (land at (0,1)); at (1,0) its window of radius 2 reads land beyond the edge,
    the land and water seen, and UNSEEN in columns 2 and beyond, where the USV has not looked."""
    from beyond.charts import UNSEEN, Memory

    task = GridWorld(SMALL, obs="local", window=1)
    mem = Memory(task, "chart")
    mem.visit((0, 0))
    mem.visit((1, 0))
    obs = mem.observe((1, 0))
    assert obs.shape == (25 + 3,)
    u = UNSEEN
    np.testing.assert_array_equal(obs[:25].reshape(5, 5), [
        [1, 1, 1, 1, 1], [1, 1, 0, 1, u], [1, 1, 0, 0, u], [1, 1, 0, 0, u], [1, 1, 1, 1, 1]])  # fmt: skip
    np.testing.assert_array_equal(obs[25:], task.sense(1, 0)[-3:])


def test_rollout_with_memory_tells_a_loop_from_a_revisit():
    """An agent that goes LEFT when its track window shows the cell to its left visited, else
    RIGHT, on an open 1 x 4 chart from (0,0) to G (0,3): (0,0) -> (0,1) -> back to (0,0) is a
    revisit with a new memory (the track has grown), not yet a loop; coming back to (0,1)
    with nothing new remembered is one."""
    from beyond.charts import rollout

    class Shuttle:
        def q_values(self, obs):
            left_visited = obs[0, 12 + 3]  # the track window's cell left of the middle
            return np.array([[0, 0, 1, 0]]) if left_visited else np.array([[0, 0, 0, 1]])

    task = navigate.world(np.zeros((1, 4), dtype=bool), (0, 0), (0, 3),
                          {"obs": "local", "window": 1})  # fmt: skip
    route, outcome = rollout(Shuttle(), task, "track")
    assert (route, outcome) == ([(0, 0), (0, 1), (0, 0), (0, 1)], "loop"), (route, outcome)


def test_a_charts_env_with_memory_observes_through_it():
    """Charts(memory="track"): its input is the memory's size; reset and step give what the
    episode's Memory observes."""
    from beyond.charts import Memory

    env = Charts("islands:10", obs="local", window=2, memory="track")
    assert env.obs_dim == Memory.obs_dim(2, "track")
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs, env.memory.observe(env.world.position))
    obs, *_ = env.step(1)
    assert obs.shape == (env.obs_dim,) and env.memory.track[env.world.position] == 1


# ------------------------------------------------------------------ the held-out charts
# maps/charts/heldout: never used for a choice; each is what its command draws (seeds 700+)
HELD_OUT = {
    "islands_12_d10_seed701": "--size 12 --density 0.10 --seed 701",
    "islands_16_d15_seed702": "--size 16 --density 0.15 --seed 702",
    "islands_20_d20_seed703": "--size 20 --density 0.20 --seed 703",
    "islands_24_d25_seed704": "--size 24 --density 0.25 --seed 704",
    "islands_28_d20_seed705": "--size 28 --density 0.20 --seed 705",
    "islands_32_d15_seed706": "--size 32 --density 0.15 --seed 706",
    "archipelago_14_seed711": "--size 14 --kind archipelago --seed 711",
    "archipelago_20_seed712": "--size 20 --kind archipelago --seed 712",
    "archipelago_26_seed713": "--size 26 --kind archipelago --seed 713",
    "archipelago_32_seed714": "--size 32 --kind archipelago --seed 714",
    "harbour_16_seed721": "--size 16 --kind harbour --seed 721",
    "harbour_20_seed722": "--size 20 --kind harbour --seed 722",
    "harbour_26_seed723": "--size 26 --kind harbour --seed 723",
    "harbour_32_seed724": "--size 32 --kind harbour --seed 724",
}


# the one chart the paper's per-map agent of experiments/navigate.py learns by heart
CHARTS = {**{f"heldout/{name}": args for name, args in HELD_OUT.items()},
          "one_16_seed750": "--size 16 --density 0.15 --seed 750"}  # fmt: skip


@pytest.mark.parametrize("name, args", CHARTS.items(), ids=list(CHARTS))
def test_held_out_charts_are_what_their_command_draws(name, args):
    from maps import generate

    path = ROOT / "maps" / "charts" / f"{name}.txt"
    proc = subprocess.run([sys.executable, str(ROOT / "maps" / "generate.py"), *args.split()],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == path.read_text(), f"{name}: python maps/generate.py {args} differs"
    grid, _ = generate.grid_of(proc.stdout)
    assert 12 <= grid.shape[0] <= 32


def test_the_held_out_set_has_every_family():
    assert {n.split("_")[0] for n in HELD_OUT} == {"islands", "archipelago", "harbour"}
    assert sorted(p.stem for p in (ROOT / "maps" / "charts" / "heldout").glob("*.txt")) == sorted(HELD_OUT)


# ------------------------------------------------------------------ the command line
def train_py(*args):
    return subprocess.run([sys.executable, "train.py", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=240)  # fmt: skip


def evaluate_py(*args):
    return subprocess.run([sys.executable, "-m", "study.evaluate", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=240)  # fmt: skip


@pytest.mark.parametrize(
    "script, args, named",
    [
        (train_py, ["--train-maps", "islandz:12"], "expected KIND:SIDES"),
        (train_py, ["--train-maps", "maps/nothing_*.txt"], "no map file matches"),
        (train_py, ["--train-maps", "islands:12", "--obs", "rowcol"], "needs --obs local"),
        (train_py, ["--train-maps", "islands:12", "--map", "3"], "--map: with --train-maps"),
        (train_py, ["--map", "2", "--shaping", "none"], "--shaping: applies only with --train-maps"),
        (train_py, ["--map", "2", "--window", "3"], "--window: applies only with --obs local"),
        (train_py, ["--map", "2", "--pairs", "3"], "unrecognized arguments: --pairs 3"),
        (train_py, ["--map", "2", "--maps", "3"], "unrecognized arguments: --maps 3"),
        (evaluate_py, ["--map", "maps/heldout_a.txt"], "the following arguments are required: --load"),
        (evaluate_py, ["--load", "missing.npz"], "missing.npz: no such checkpoint file"),
        (evaluate_py, ["--load", "a.npz", "--steps", "3"], "unrecognized arguments: --steps 3"),
        (evaluate_py, ["--load", "a.npz", "--window", "3"], "--window: applies only with --obs local"),
    ],
    ids=lambda v: v.__name__ if callable(v) else None,
)
def test_bad_chart_input_is_one_line_and_status_2(script, args, named):
    """train.py's flags of many charts, and python -m study.evaluate's own: one line naming
    what is wrong, exit status 2."""
    proc = script(*args)
    assert proc.returncode == 2 and named in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.slow
def test_train_over_charts_then_evaluate_on_held_out_ones(tmp_path):
    """A short run over generated charts with --save, then study.evaluate on two charts: the
    table, summary.json and evaluation.csv; a location-encoded checkpoint on a chart of
    another size is refused in one line."""
    agent = tmp_path / "a.npz"
    proc = train_py("--train-maps", "islands:10-12:density=0.1-0.2", "--steps", 1500,
                    "--learn-start", 200, "--quiet", "--save", agent, "--out", tmp_path / "t")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("these charts (islands:10-12:density=0.1-0.2): "), proc.stdout
    record = json.loads(np.load(agent)["meta"].item())["env"]
    assert (record["kind"], record["obs"], record["window"]) == ("charts", "local", 4)
    run = json.loads((tmp_path / "t" / "summary.json").read_text())
    assert (run["map"], run["env_kind"], run["obs"], run["window"], run["shaping"]) == (
        "islands:10-12:density=0.1-0.2", "charts", "local", 4, "straight"), run  # fmt: skip
    proc = evaluate_py("--load", agent, "--maps", "maps/heldout_a.txt",
                    "maps/heldout_b.txt", "--pairs", 5, "--out", tmp_path / "e")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "e" / "summary.json").read_text())
    charts = list(dict.fromkeys(r["chart"] for r in summary["charts"]))
    assert charts == ["maps/heldout_a.txt", "maps/heldout_b.txt"], charts
    assert all(r["pairs"] == 5 for r in summary["charts"])
    assert list(summary["mean"]) == ["agent", "rule", "free-space", "BFS"], summary["mean"]
    assert summary["mean"]["free-space"]["success"] == 1.0 == summary["mean"]["BFS"]["spl"]
    proc = evaluate_py("--load", agent, "--maps", "maps/heldout_a.txt", "--pairs", 5,
                    "--mask", "fresh-water", "--out", tmp_path / "masked")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    masked = json.loads((tmp_path / "masked" / "summary.json").read_text())
    assert masked["mask"] == "fresh-water" and "agent, mask fresh-water" in masked["mean"]
    assert (tmp_path / "e" / "evaluation.csv").read_text().startswith("chart,size,policy,pairs")
    one = tmp_path / "m.npz"
    assert train_py("--map", 2, "--steps", 300, "--quiet", "--save", one, "--out",
                    tmp_path / "m").returncode == 0  # fmt: skip
    proc = evaluate_py("--load", one, "--map", "maps/harbour_12.txt", "--out",
                    tmp_path / "refused")  # fmt: skip
    assert proc.returncode == 2 and "checkpoint is for a 10x10 map" in proc.stderr, proc.stderr


@pytest.mark.slow
@pytest.mark.research
def test_the_side_by_side_table_and_figure(tmp_path):
    """experiments/navigate.py: a row per chart with the agent (greedy and masked), the per-map
    agent where its chart's size fits (elsewhere "-"), the rule, the free-space planner and
    BFS, the families' means, the figure."""
    agent, one = tmp_path / "a.npz", tmp_path / "one.npz"
    assert train_py("--train-maps", "islands:12:density=0.1", "--steps", 600, "--quiet",
                    "--save", agent, "--out", tmp_path / "t").returncode == 0  # fmt: skip
    assert train_py("--map", "maps/charts/one_16_seed750.txt", "--steps", 300, "--quiet",
                    "--save", one, "--out", tmp_path / "o").returncode == 0  # fmt: skip
    proc = subprocess.run([sys.executable, "experiments/navigate.py", "--agent", str(agent),
                           "--per-map", str(one), "--pairs", "3", "--figure",
                           str(tmp_path / "f.png")],
                          cwd=ROOT, capture_output=True, text=True, timeout=240)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    row = next(line for line in lines if line.startswith("| islands_16_d15_seed702 | 16x16 |"))
    assert row.count("|") == 9 and " - " not in row, row  # the per-map agent fits 16 x 16
    other = next(line for line in lines if line.startswith("| islands_12_d10_seed701 |"))
    assert "| - |" in other, other
    assert any(line.startswith("| harbour | 4 |") for line in lines), proc.stdout
    assert (tmp_path / "f.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.research
def test_the_memory_table_gives_each_setting_its_seeds_and_the_references(tmp_path):
    """experiments/charts_memory.py on two tiny agents (memory none and track): a row per
    (memory, mask) with its seed, then the rule, the free-space planner and BFS; a CSV row per
    chart, policy and checkpoint."""
    for memory in ("none", "track"):
        assert train_py("--train-maps", "islands:10:density=0.1", "--memory", memory, "--steps",
                        400, "--quiet", "--save", tmp_path / f"{memory}.npz", "--out",
                        tmp_path / memory).returncode == 0  # fmt: skip
    proc = subprocess.run([sys.executable, "experiments/charts_memory.py", str(tmp_path / "none.npz"),
                           str(tmp_path / "track.npz"), "--pairs", "2", "--maps",
                           "maps/charts/heldout/islands_12*.txt", "--csv", str(tmp_path / "m.csv")],
                          cwd=ROOT, capture_output=True, text=True, timeout=240)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = [line.split(" | ")[:3] for line in proc.stdout.splitlines()[2:]]
    assert rows[:4] == [["| none", "none", "0"], ["| none", "fresh-water", "0"],
                        ["| track", "none", "0"], ["| track", "fresh-water", "0"]], rows  # fmt: skip
    assert [r[0] for r in rows[4:]] == ["| rule", "| free-space", "| BFS"], rows
    lines = (tmp_path / "m.csv").read_text().splitlines()
    assert lines[0].startswith("chart,size,policy,pairs") and len(lines) == 1 + 4 + 3


@pytest.mark.slow
def test_a_charts_checkpoint_saved_before_memory_existed_loads_without_memory(tmp_path):
    """A checkpoint of many charts whose record has no "memory" (saved before the setting
    existed) was trained without one: it loads, evaluates and trains on as --memory none, not
    as today's default."""
    agent = tmp_path / "old.npz"
    assert train_py("--train-maps", "islands:10:density=0.1", "--memory", "none", "--steps", 300,
                    "--quiet", "--save", agent, "--out", tmp_path / "t").returncode == 0  # fmt: skip
    arrays = dict(np.load(agent))
    meta = json.loads(arrays["meta"].item())
    del meta["env"]["memory"]
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(agent, **arrays)
    proc = train_py("--load", agent, "--train-maps", "islands:10:density=0.1", "--steps", 200,
                    "--quiet", "--out", tmp_path / "more")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "more" / "summary.json").read_text())["memory"] == "none"
