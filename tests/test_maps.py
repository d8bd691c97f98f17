"""The cluttered suite in maps/ and the seeded generator of random cluttered maps."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from env import DOWN, LEFT, RIGHT, UP, GridWorld
from tables import TableAgent

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "maps"))
import generate

SUITE = sorted(p for p in (ROOT / "maps").glob("*.txt") if not p.stem.startswith("heldout"))


def manhattan(env):
    return abs(env.start[0] - env.goal[0]) + abs(env.start[1] - env.goal[1])


def test_the_suite_covers_each_kind_of_water_and_both_sizes():
    kinds = {p.stem.split("_")[0] for p in SUITE}
    assert {"harbour", "strait", "channels", "archipelago"} <= kinds, kinds
    sizes = [GridWorld.from_file(p).grid.shape for p in SUITE]
    assert len(SUITE) >= 6 and (12, 12) in sizes and (20, 20) in sizes, sizes


@pytest.mark.parametrize("path", SUITE, ids=lambda p: p.stem)
def test_suite_map_needs_a_long_detour(path):
    """12 x 12 to 20 x 20, a BFS route of 20-45 moves, at least 4 moves longer than the straight
    (Manhattan) way: heading for the target point fails."""
    env = GridWorld.from_file(path)
    assert 12 <= env.height <= 20 and env.height == env.width
    n = env.shortest_path_length()
    assert 20 <= n <= 45, f"{path.name}: BFS route {n} moves"
    assert n >= manhattan(env) + 4, f"{path.name}: BFS {n}, Manhattan {manhattan(env)}"


def test_bfs_distances_by_hand():
    grid = np.array([[0, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=bool)  # a wall in the middle column
    d = generate.distances(grid, (0, 0))
    assert d.tolist() == [[0, -1, 6], [1, -1, 5], [2, 3, 4]]


@pytest.mark.parametrize("seed", range(5))
def test_islands_are_seeded_solvable_and_as_dense_as_asked(seed):
    text = generate.islands(16, 0.25, np.random.default_rng(seed))
    assert text == generate.islands(16, 0.25, np.random.default_rng(seed)), "same seed, same map"
    env = GridWorld(text)  # parses and checks that G is reachable from S
    assert 0.25 <= env.grid.mean() <= 0.25 + 12 / 256, "stops at the first rectangle past 25%"
    assert env.shortest_path_length() >= 16, "S and G at least `size` moves apart"


def test_islands_differ_between_seeds():
    maps = {generate.islands(12, 0.2, np.random.default_rng(s)) for s in range(5)}
    assert len(maps) == 5


@pytest.mark.parametrize("size", [7, 12, 15])
def test_a_maze_without_loops_is_a_tree_of_corridors(size):
    """loops=0: the corridors form a spanning tree, so open cells - 1 = adjacent open pairs, and
    every open cell is reachable; loops > 0 adds cycles (several routes)."""
    env = GridWorld(generate.maze(size, 0.0, np.random.default_rng(1)))
    open_ = ~env.grid
    pairs = (open_[1:] & open_[:-1]).sum() + (open_[:, 1:] & open_[:, :-1]).sum()
    assert pairs == open_.sum() - 1
    assert (generate.distances(env.grid, env.start)[open_] >= 0).all()
    looped = ~GridWorld(generate.maze(size, 0.3, np.random.default_rng(1))).grid
    extra = (looped[1:] & looped[:-1]).sum() + (looped[:, 1:] & looped[:, :-1]).sum()
    assert extra > looped.sum() - 1, "loops make more adjacent pairs than a tree has"


def test_generator_command_line(tmp_path):
    cmd = [sys.executable, str(ROOT / "maps" / "generate.py")]
    proc = subprocess.run(cmd + ["--size", "12", "--seed", "3"], capture_output=True, text=True)
    assert proc.returncode == 0 and GridWorld(proc.stdout).height == 12, proc.stderr
    proc = subprocess.run(cmd + ["--density", "0.9"], capture_output=True, text=True)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


# maps/long: the generated long-route maps and the command that draws each (seeds 100+ tune)
LONG_GENERATED = {
    "tuning/maze_24_seed101": "--size 24 --kind maze --route 80 --seed 101",
    "tuning/serpentine_16_seed101": "--size 16 --kind serpentine --seed 101",
    "tuning/serpentine_24_seed102": "--size 24 --kind serpentine --route 100 --seed 102",
    "tuning/serpentine_24_seed103": "--size 24 --kind serpentine --route 125 --seed 103",
    "tuning/serpentine_32_seed100": "--size 32 --kind serpentine --route 80 --seed 100",
    "tuning/hard/maze_28_seed104": "--size 28 --kind maze --loops 0.05 --route 110 --seed 104",
    "tuning/hard/serpentine_28_seed105": "--size 28 --kind serpentine --route 115 --seed 105",
    "tuning/hard/maze_30_seed106": "--size 30 --kind maze --route 118 --seed 106",
    "tuning/hard/serpentine_32_seed107": "--size 32 --kind serpentine --route 125 --seed 107",
    "generated/serpentine_20_seed40": "--size 20 --kind serpentine --route 70 --seed 40",
    "generated/maze_24_seed41": "--size 24 --kind maze --route 85 --seed 41",
    "generated/serpentine_28_seed42": "--size 28 --kind serpentine --route 110 --seed 42",
    "generated/serpentine_32_seed43": "--size 32 --kind serpentine --route 90 --seed 43",
    "generated/maze_32_seed44": "--size 32 --kind maze --loops 0.05 --route 120 --seed 44",
    "generated/maze_32_seed45": "--size 32 --kind maze --loops 0.05 --route 128 --seed 45",
    "maze_28": "--size 28 --kind maze --loops 0.05 --route 100 --seed 6",
}


@pytest.mark.parametrize("name, args", LONG_GENERATED.items())
def test_long_route_maps_are_what_their_command_draws(name, args):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "maps" / "generate.py"), *args.split()],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == (ROOT / "maps" / "long" / f"{name}.txt").read_text(), (
        f"maps/long/{name}.txt is not what generate.py {args} draws"
    )


def test_the_long_route_suite_spans_16_to_32_cells_and_60_to_130_moves():
    suite = sorted((ROOT / "maps" / "long").glob("*.txt"))
    assert len(suite) >= 6, [p.name for p in suite]
    for path in suite:
        env = GridWorld.from_file(path)
        assert 16 <= max(env.height, env.width) <= 32, f"{path.name}: {env.height} x {env.width}"
        assert 60 <= env.shortest_path_length() <= 130, f"{path.name}: {env.shortest_path_length()}"


@pytest.mark.slow  # many subprocess runs: the second tier
def test_the_generator_aims_at_a_route_length():
    """--route N puts S and G N moves apart (within 5%), on a serpentine and on a maze; a map
    with no such pair is drawn again, and a length no map of that size has is refused."""
    cmd = [sys.executable, str(ROOT / "maps" / "generate.py")]
    for kind, size, route in (("serpentine", 20, 90), ("maze", 21, 60), ("islands", 14, 12)):
        for seed in (0, 1):
            args = ["--size", str(size), "--kind", kind, "--route", str(route), "--seed", str(seed)]
            proc = subprocess.run(cmd + args, capture_output=True, text=True)
            assert proc.returncode == 0, proc.stderr
            length = GridWorld(proc.stdout).shortest_path_length()
            assert abs(length - route) <= max(1, round(0.05 * route)), (kind, seed, length)
    proc = subprocess.run(cmd + ["--size", "8", "--route", "60"], capture_output=True, text=True)
    assert proc.returncode == 2 and "60 moves apart" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_serpentine_is_one_long_lane():
    """Breakwaters from alternating sides: the route from S to G is several times the side."""
    for seed in range(3):
        env = GridWorld(generate.serpentine(16, 0.05, np.random.default_rng(seed)))
        assert env.shortest_path_length() >= 3 * 16, (seed, env.shortest_path_length())
    text = generate.serpentine(16, 0.05, np.random.default_rng(0))
    assert text == generate.serpentine(16, 0.05, np.random.default_rng(0)), "same seed, same map"


@pytest.mark.research
def test_random_walk_hitting_time_of_a_two_cell_corridor_is_geometric():
    """experiments/reach.py on 'SG': only RIGHT of the four actions reaches G (the others stay),
    so the moves to G are geometric with p = 1/4: mean 4, standard deviation sqrt(12)."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import reach

    times = reach.hitting_times(GridWorld("SG"), 4000, np.random.default_rng(0), limit=1000)
    assert abs(times.mean() - 4.0) < 5 * np.sqrt(12 / 4000), times.mean()
    assert np.mean(times == 1) == pytest.approx(0.25, abs=5 * np.sqrt(0.25 * 0.75 / 4000))


@pytest.mark.research
def test_summarize_counts_the_runs_stable_within_each_budget(tmp_path):
    """Patience 8 every 250 steps: a stable optimum first seen at 10,000 is complete at 11,750,
    so it counts within 11,750 and not within 11,500; a run that never converged never counts,
    and without --budget it counts as ending optimal but not as stable."""
    sweep_csv = tmp_path / "runs.csv"
    sweep_csv.write_text(
        "setting,map,algo,seed,optimal,converged_at,wall_s\n"
        "defaults,2,dueling,0,True,10000,1.0\n"
        "defaults,2,dueling,1,True,3000,1.0\n"
        "defaults,2,dueling,2,True,,1.0\n"  # ended optimal, never stable: flickering
    )
    cmd = [sys.executable, str(ROOT / "experiments" / "summarize.py"), str(sweep_csv)]
    proc = subprocess.run(cmd + ["--budget", "4750,11500,11750"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    row = proc.stdout.strip().splitlines()[-1]
    assert row == "| 2 | 10x10 | 18 | 1/3 | 1/3 | 2/3 |", row
    proc = subprocess.run(cmd, capture_output=True, text=True)
    row = proc.stdout.strip().splitlines()[-1]
    assert row == "| 2 | 10x10 | 18 | 3/3 | 2/3 | 6,500 | 1.0 s |", "optimal at end, stable, median"


@pytest.mark.research
@pytest.mark.parametrize(
    "args, named",
    [
        (["--set", "epsilon_decay_steps=0"], "epsilon_decay_steps=0"),
        (["--set", "nosuch=3"], "nosuch"),
        (["--maps", "no_such_map.txt"], "no_such_map.txt"),
    ],
)
def test_sweep_names_bad_input_in_one_line_before_any_run(args, named):
    cmd = [sys.executable, str(ROOT / "experiments" / "sweep.py"), "--seeds", "1", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stdout == ""  # no run started, no table printed


class _FixedAgent:
    """An agent whose greedy action is `action` in every cell (the q_values of a checkpoint)."""

    def __init__(self, action, n_actions=4):
        self.action, self.n_actions = action, n_actions

    def q_values(self, obs):
        return np.eye(self.n_actions)[np.full(len(obs), self.action)]


@pytest.mark.research
def test_horizon_counts_greedy_moves_that_step_closer_to_g():
    """experiments/horizon.py on a bent corridor, S at the top left, G at the bottom right:
    the BFS distances by hand, and a fixed greedy action counted optimal exactly on the cells
    where that move lowers the distance by one (a bump into land or the edge does not); its
    value, max_a Q = 1, against V* = 10 gamma^(d - 1) by hand."""
    sys.path.insert(0, str(ROOT / "experiments"))
    import horizon

    env = GridWorld("S..\n##.\n##G")  # S (0,0) -> (0,2) -> (2,2): 4 moves
    dist = generate.distances(env.grid, env.goal)  # the distances horizon.py counts by
    assert dist[0].tolist() == [4, 3, 2] and dist[1, 2] == 1 and dist[2, 2] == 0
    assert dist[1, 0] == -1  # land: never reached
    # RIGHT is the optimal move at (0,0) and (0,1) (distances 4, 3), not at (0,2) or (1,2).
    # At gamma 0.5, V* = 10, 5, 2.5, 1.25 at distances 1-4, so V - V* = -9, -4, -1.5, -0.25.
    # The residual |r + gamma V(s') - V(s)| with V = 1: a free move 0.5, a bump off the edge
    # |-10 + 0.5 - 1| = 10.5 (it stays), the move into G |10 - 1| = 9 (nothing follows).
    bands = horizon.by_distance(env, _FixedAgent(RIGHT), band=2, gamma=0.5)
    assert bands == [(1, 2, 2, 0.0, -6.5, 10.5), (3, 4, 2, 1.0, -0.875, 0.5)]
    bands = horizon.by_distance(env, _FixedAgent(DOWN), band=4, gamma=0.5)
    assert bands == [(1, 4, 4, 0.5, -3.6875, 7.625)]  # DOWN is optimal at (0,2), (1,2) only:
    # a bump into land at (0,0) and (0,1), 10.5 each; 0.5 at (0,2); 9 into G from (1,2)


@pytest.mark.slow  # a training run
@pytest.mark.research
def test_horizon_cli_traces_a_run_and_refuses_bad_input():
    """horizon.py --train prints one line per --every env steps with a band per distance; a
    missing checkpoint, or both a checkpoint and --train, is one line and exit 2."""
    script = str(ROOT / "experiments" / "horizon.py")
    run = subprocess.run([sys.executable, script, "2", "--train", "--steps", "1000",
                          "--every", "500", "--band", "5"],
                         capture_output=True, text=True, cwd=ROOT)  # fmt: skip
    assert run.returncode == 0, run.stderr
    lines = [line for line in run.stdout.splitlines() if line.split()[:1] in (["500"], ["1,000"])]
    assert len(lines) == 2  # map 2's route is 18 moves: bands from 1, 6, 11, 16 at least
    assert all(line.count("%") >= 4 for line in lines)
    for argv in (["2"], ["2", "run.npz", "--train"], ["2", "--train", "--set", "lr"],
                 ["2", "--train", "--steps", "0"]):
        bad = subprocess.run([sys.executable, script, *argv], capture_output=True, text=True,
                             cwd=ROOT)  # fmt: skip
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


@pytest.mark.research
@pytest.mark.parametrize("edge, edge_reward", [("stay", 0.0), ("collide", -10.0)])
def test_q_star_of_a_corridor_in_closed_form(edge, edge_reward):
    """experiments/fit_qstar.q_star on 'S...G' (one row): d moves from G the best move is worth
    10 gamma^(d-1); a move off the map stays, so it is worth r_edge + gamma V(s). With edge="stay"
    that is (1 - gamma) V(s) below the best move: the smallest gap of all (docs/deviations.md)."""
    sys.path.insert(0, str(ROOT / "experiments"))
    from fit_qstar import q_star

    gamma = 0.95
    env = GridWorld("S...G", edge=edge)
    cells, q = q_star(env, gamma, sweeps=50)
    for (row, col), q_cell in zip(cells, q):
        d = 4 - col  # moves to G
        if d == 0:
            continue
        value = 10 * gamma ** (d - 1)
        assert q_cell[RIGHT] == pytest.approx(value)
        assert q_cell[UP] == pytest.approx(edge_reward + gamma * value), "off the map: stay"
        assert q_cell[DOWN] == pytest.approx(edge_reward + gamma * value)
        left = edge_reward + gamma * value if col == 0 else gamma * 10 * gamma**d
        assert q_cell[LEFT] == pytest.approx(left)
    if edge == "stay":
        gap = q[0, RIGHT] - q[0, UP]
        assert gap == pytest.approx((1 - gamma) * q[0, RIGHT]), "the free edge move's gap"


FERRY_SEA = "S....\n.....\n....G\nlane 1,1 1,3 back\n"  # a ferry across a 3 x 5 sea


@pytest.mark.research
def test_q_star_check_of_a_sea_calls_the_exact_q_solved_and_its_negative_not():
    """experiments/fit_qstar.sea_targets: one target per viable (cell, phase) state, equal to
    plan's Q*; its check calls a network that outputs Q* solved, and one that outputs -Q* not
    (it runs into the ferry or away from G)."""
    sys.path.insert(0, str(ROOT / "experiments"))
    from fit_qstar import sea_targets

    from beyond.sea import Sea

    sea = Sea(FERRY_SEA)
    ref = sea.reference()
    _, q_exact = ref.value_iteration(0.95)
    X, Q, not_goal, solved = sea_targets(sea, 0.95)
    assert len(X) == len(Q) == int(ref.viable.sum()) and not_goal.all()
    assert np.array_equal(Q, q_exact[ref.viable])

    class Net:  # answers for the states judge asks of, by their observations (tests/tables.py)
        def __init__(self, q):
            self.table = TableAgent(sea, q)

        def forward(self, obs):
            return self.table.q_values(obs)

    assert solved(Net(q_exact))
    assert not solved(Net(-q_exact))


@pytest.mark.research
def test_sea_trace_measures_no_error_for_q_star_and_finds_a_wrong_action():
    """experiments/sea_trace.q_error: a network that outputs Q* has |V - V*| = 0 and the optimal
    action everywhere; swapping the first state's best and worst action values loses exactly
    that state (one of n), while |V - V*| stays 0: the maximum is unchanged, only the action is
    wrong."""
    sys.path.insert(0, str(ROOT / "experiments"))
    from sea_trace import q_error

    from beyond.sea import Sea

    sea = Sea(FERRY_SEA)
    ref = sea.reference()
    _, q_exact = ref.value_iteration(0.95)
    states = np.flatnonzero(ref.viable)

    class Agent:
        config = type("Config", (), {"gamma": 0.95})

        def __init__(self, q):
            self.q = q

        def q_values(self, obs):
            assert len(obs) == len(states)
            return self.q

    assert q_error(sea, Agent(q_exact[states])) == (0.0, 1.0)
    q = q_exact[states].copy()
    best, worst = q[0].argmax(), q[0].argmin()
    q[0, best], q[0, worst] = q[0, worst], q[0, best]
    v_error, share = q_error(sea, Agent(q))
    assert share == pytest.approx(1 - 1 / len(states))
    assert v_error == pytest.approx(0.0)


def test_traffic_generator_crosses_the_static_route_and_is_seeded():
    """--traffic K: K ferry lanes that sea.Sea accepts, the same sea for the same seed, and the
    static shortest route meets a vessel in at least one start phase (the point of the sea)."""
    from beyond.sea import Sea

    text = generate.islands(12, 0.2, np.random.default_rng(7))
    sea_text = generate.traffic(text, 2, np.random.default_rng(7))
    assert sea_text == generate.traffic(text, 2, np.random.default_rng(7)), "same seed, same sea"
    assert sea_text.count("\nlane ") == 2
    sea = Sea(sea_text)
    route = generate.route_of(sea.grid, sea.start, sea.goal)
    assert any(sea.route_collides(route, int(p)) for p in sea.reference().s_phases)


def test_stream_generator_draws_one_way_streams_across_the_route():
    """--streams K: K one-way lanes ('oneway every K at J', K in 3, 4, 6) that sea.Sea accepts,
    seeded, the static route meeting a vessel in some start phase; --traffic 0 keeps the
    ferries' draws as they were (the held-out seas' commands are unchanged)."""
    from beyond.sea import Sea

    text = generate.islands(14, 0.2, np.random.default_rng(3))
    sea_text = generate.traffic(text, 0, np.random.default_rng(3), n_streams=2)
    assert sea_text == generate.traffic(text, 0, np.random.default_rng(3), n_streams=2)
    streams = [line for line in sea_text.splitlines() if line.startswith("lane ")]
    assert len(streams) == 2 and all(" oneway every " in line for line in streams), streams
    assert all(int(line.split("every ")[1].split()[0]) in (3, 4, 6) for line in streams)
    sea = Sea(sea_text)
    route = generate.route_of(sea.grid, sea.start, sea.goal)
    assert any(sea.route_collides(route, int(p)) for p in sea.reference().s_phases)
    ferries = generate.traffic(text, 2, np.random.default_rng(3))
    assert ferries == generate.traffic(text, 2, np.random.default_rng(3), n_streams=0)
