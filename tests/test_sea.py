"""The dynamic sea (beyond/sea.py): its text format, the order of a step, and its errors.

Each step case is a tiny sea drawn by hand, so the expected outcome can be checked on paper.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from env import DOWN, LEFT, RIGHT, UP, GridWorld
from beyond.sea import MAX_PERIOD, STAY, Sea, parse_sea

# A 3 x 5 sea: one vessel going back and forth on row 1 between columns 1 and 3 (period 4).
#   phase 0: (1,1)  phase 1: (1,2)  phase 2: (1,3)  phase 3: (1,2)
LANE = """\
S....
.....
....G
lane 1,1 1,3 back
"""


def at(sea, cell, phase):
    """Put the USV at (cell, phase), as if an episode had arrived there."""
    sea.reset(seed=0)
    sea.position, sea.phase = cell, phase
    return sea


def test_lane_back_and_forth_has_period_two_per_cell_less_one():
    """A lane of 3 cells there and back: period 2 * (3 - 1) = 4, cells as drawn above."""
    sea = Sea(LANE)
    assert sea.period == 4
    assert [tuple(c) for c in sea.vessels[0]] == [(1, 1), (1, 2), (1, 3), (1, 2)]


def test_loop_lane_and_offsets():
    """A 2 x 2 ring has period 4; 'at 2' puts a second vessel two steps along it."""
    sea = Sea("S...\n....\n....\n...G\nlane 1,1 1,2 2,2 2,1 loop at 0 2\n")
    assert sea.period == 4
    assert [tuple(c) for c in sea.vessels[0]] == [(1, 1), (1, 2), (2, 2), (2, 1)]
    assert [tuple(c) for c in sea.vessels[1]] == [(2, 2), (2, 1), (1, 1), (1, 2)]


def test_the_sea_part_leaves_the_map_rows_to_env():
    """Map rows come first and are env.parse_layout's; comments may stand on their own line."""
    text, lanes, currents, _ = parse_sea(LANE + "# a comment\ncurrent 0,0 0,4 down 0.5 # east\n")
    assert text == "S....\n.....\n....G"
    assert len(lanes) == 1 and currents == [(6, (0, 0, 0, 4), DOWN, 0.5)]


def test_vessel_moving_into_the_usvs_new_cell_collides():
    """USV (0,2) DOWN to (1,2) in phase 0; the vessel goes (1,1) -> (1,2): -10, the end."""
    sea = at(Sea(LANE), (0, 2), 0)
    _, reward, terminated, _, info = sea.step(DOWN)
    assert (reward, terminated, info["vessel_collision"]) == (-10.0, True, True)


def test_swapping_cells_with_a_vessel_collides():
    """Phase 0: the vessel goes (1,1) -> (1,2) while the USV goes (1,2) -> (1,1); neither ends
    in the other's cell, but they pass through each other."""
    sea = at(Sea(LANE), (1, 2), 0)
    _, reward, terminated, _, info = sea.step(LEFT)
    assert (reward, terminated, info["vessel_collision"]) == (-10.0, True, True)


def test_entering_the_cell_a_vessel_has_just_left_is_no_collision():
    """Phase 1: the vessel goes (1,2) -> (1,3); the USV goes (0,2) -> (1,2), just behind it."""
    sea = at(Sea(LANE), (0, 2), 1)
    _, reward, terminated, _, info = sea.step(DOWN)
    assert (reward, terminated, info["position"], info["phase"]) == (0.0, False, (1, 2), 2)


def test_following_a_vessel_across_its_cell_is_no_swap():
    """Phase 0: the vessel goes (1,1) -> (1,2); the USV goes (1,0) -> (1,1), into its old cell."""
    sea = at(Sea(LANE), (1, 0), 0)
    _, reward, terminated, _, _ = sea.step(RIGHT)
    assert (reward, terminated) == (0.0, False)


def test_stay_waits_one_phase_and_is_refused_without_the_setting():
    """STAY keeps the cell and advances the phase; with four actions it is not an action."""
    sea = at(Sea(LANE, stay="yes"), (0, 0), 0)
    assert sea.n_actions == 5
    _, reward, _, _, info = sea.step(STAY)
    assert (reward, info["position"], info["phase"]) == (0.0, (0, 0), 1)
    four = at(Sea(LANE), (0, 0), 0)
    with pytest.raises(ValueError, match="0-3"):
        four.step(STAY)


# A 3 x 4 sea with a current over row 1 that sets the USV east with probability 1.
CURRENT = """\
S...
....
#..G
current 1,0 1,3 right
"""


def test_drift_after_the_own_move():
    """(0,0) DOWN to (1,0), then the current sets it to (1,1)."""
    sea = at(Sea(CURRENT), (0, 0), 0)
    _, _, _, _, info = sea.step(DOWN)
    assert info["position"] == (1, 1)


def test_drift_never_off_the_map_or_off_the_goal():
    """At (1,3) the current would set the USV off the map: it stays; reaching G ends the step."""
    sea = Sea(CURRENT)
    assert (1, 3) not in sea.currents and sea.currents[(1, 2)] == ((1, 3), 1.0)
    at(sea, (1, 3), 0)
    _, reward, terminated, _, info = sea.step(DOWN)
    assert (reward, terminated, info["position"]) == (10.0, True, (2, 3))


def test_a_current_over_g_sets_nothing_on_from_g():
    """A current over the whole bottom row, G included: G has no current, and the step onto G
    ends there with +10 (the current does not carry the USV off G)."""
    sea = Sea("S...\n....\n...G\ncurrent 2,0 2,3 left\n")
    assert (2, 3) not in sea.currents and sea.currents[(2, 2)] == ((2, 1), 1.0)
    _, reward, terminated, _, info = at(sea, (1, 3), 0).step(DOWN)
    assert (reward, terminated, info["position"]) == (10.0, True, (2, 3))


def test_drift_never_onto_land():
    """A current setting south from row 1 over column 0 would go onto the '#' at (2,0)."""
    sea = Sea("S...\n....\n#..G\ncurrent 1,0 1,2 down\n")
    assert (1, 0) not in sea.currents and sea.currents[(1, 1)] == ((2, 1), 1.0)


def test_drift_into_a_vessel_collides():
    """The USV moves (0,1) DOWN to (1,1); the current sets it to (1,2), where the vessel arrives."""
    sea = at(Sea("S....\n.....\n....G\nlane 1,3 1,2 back\ncurrent 1,0 1,4 right\n"), (0, 1), 0)
    _, reward, terminated, _, info = sea.step(DOWN)
    assert (reward, terminated, info["position"], info["vessel_collision"]) == (
        -10.0,
        True,
        (1, 2),
        True,
    )


def test_stochastic_current_drifts_at_its_rate():
    """p = 0.3: over 4000 seeded steps from (0,0) DOWN, the drift share is 0.3 within 4 sigma."""
    sea = Sea("S...\n....\n...G\ncurrent 1,0 1,2 right 0.3\n")
    sea.reset(seed=1)
    drifted = 0
    for _ in range(4000):
        sea.position, sea.phase, sea.steps, sea._done = (0, 0), 0, 0, False
        drifted += sea.step(DOWN)[4]["position"] == (1, 1)
    sigma = np.sqrt(0.3 * 0.7 / 4000)
    assert abs(drifted / 4000 - 0.3) < 4 * sigma, f"drift share {drifted / 4000}"


def test_collision_counts_before_the_goal():
    """A vessel shuttles (1,3) <-> (1,4) above G; a current at (1,4) sets south onto G. In
    phase 1 the USV goes (1,3) -> (1,4) as the vessel goes (1,4) -> (1,3), and the current then
    sets it onto G: the step reaches G, but the collision counts."""
    sea = at(Sea("S....\n.....\n....G\nlane 1,3 1,4 back\ncurrent 1,4 1,4 down\n"), (1, 3), 1)
    _, reward, terminated, _, info = sea.step(RIGHT)
    assert (reward, terminated, info["position"], info["vessel_collision"]) == (
        -10.0, True, (2, 4), True)  # fmt: skip


def test_a_swap_on_the_drifts_leg_collides():
    """The USV moves (0,0) -> (0,1), and the current sets it on to (1,1), while the vessel goes
    (1,1) -> (0,1): they pass through each other on the drift's leg (phase 3 -> 0 of the lane
    (0,1) (1,1) (2,1) (1,1))."""
    sea = at(Sea("S..\n...\n..G\nlane 0,1 2,1 back\ncurrent 0,1 0,1 down\n"), (0, 0), 3)
    _, reward, terminated, _, info = sea.step(RIGHT)
    assert (reward, terminated, info["position"], info["vessel_collision"]) == (
        -10.0, True, (1, 1), True)  # fmt: skip


def test_drifting_into_the_cell_a_vessel_has_just_left_is_no_collision():
    """The USV enters (0,1) and the current sets it on to (1,1). Phase 0 -> 1 the vessel goes
    (0,1) -> (1,1): the USV ends in the vessel's cell, a collision. Phase 1 -> 2 the vessel goes
    (1,1) -> (2,1): the USV ends in the cell the vessel has just left, no collision."""
    sea = Sea("S..\n...\n..G\nlane 0,1 2,1 back\ncurrent 0,1 0,1 down\n")
    assert at(sea, (0, 0), 0).step(RIGHT)[1] == -10.0
    _, reward, terminated, _, info = at(sea, (0, 0), 1).step(RIGHT)
    assert (reward, terminated, info["position"]) == (0.0, False, (1, 1))


def test_phase_in_the_observation_or_the_location_alone():
    """phase=onehot: GridWorld's rowcol encoding then a one-hot phase; phase=none: rowcol only."""
    sea = at(Sea(LANE, phase="onehot"), (0, 2), 1)
    obs = sea.step(DOWN)[0]
    static = GridWorld("S....\n.....\n....G")
    assert obs.shape == (static.obs_dim + 4,)
    np.testing.assert_array_equal(obs[: static.obs_dim], static.encode(1, 2))
    np.testing.assert_array_equal(obs[static.obs_dim :], [0, 0, 1, 0])
    blind = Sea(LANE, phase="none")
    assert blind.obs_dim == static.obs_dim


def test_radar_shows_the_vessels_around_the_usv_now_and_one_step_ahead():
    """phase=radar: after the one-hot phase, two 5 x 5 windows centred on the USV. At (0,2) in
    phase 0 the vessel is at (1,1), one row down and one column left: window cell (3, 1); one
    step ahead it is at (1,2): window cell (3, 2). Cells off the map read 0."""
    sea = Sea(LANE, phase="radar")
    static = GridWorld("S....\n.....\n....G")
    assert sea.obs_dim == static.obs_dim + 4 + 2 * 25
    obs = sea.encode(0, 2, 0)
    now, ahead = obs[static.obs_dim + 4 :].reshape(2, 5, 5)
    expected_now, expected_ahead = np.zeros((5, 5)), np.zeros((5, 5))
    expected_now[3, 1], expected_ahead[3, 2] = 1, 1
    np.testing.assert_array_equal(now, expected_now)
    np.testing.assert_array_equal(ahead, expected_ahead)


def test_route_collides_follows_the_routes_moves_through_the_phases():
    """S (0,0) -> (1,0) -> (2,0) with a vessel cycling (1,0) (1,1) (1,2) (1,1): from phase 3 the
    USV enters (1,0) as the vessel does (a collision); from phase 0 it enters just behind it."""
    sea = Sea("S....\n.....\n....G\nlane 1,0 1,2 back\n")
    route = [(0, 0), (1, 0), (2, 0)]
    assert [sea.route_collides(route, phase) for phase in range(4)] == [False, False, False, True]


def test_reset_never_starts_in_a_vessel_or_a_doomed_state():
    """Random starts: 500 resets never put the USV on a vessel's cell of its phase."""
    sea = Sea(LANE)
    sea.reset(seed=3)
    for _ in range(500):
        sea.reset()
        assert sea.position not in sea.occupied[sea.phase]
        assert sea.reference().viable[sea.reference().index(*sea.position, sea.phase)]


def test_static_rules_still_apply():
    """An obstacle bump under the defaults is -10 and the USV stays (GridWorld.move)."""
    sea = at(Sea("S#..\n....\n...G\nlane 1,1 1,2 back\n"), (0, 0), 0)
    _, reward, terminated, _, info = sea.step(RIGHT)
    assert (reward, terminated, info["position"]) == (-10.0, False, (0, 0))
    assert sea.step(UP)[1] == -10.0  # the edge is a shore by default


@pytest.mark.parametrize(
    "text, named",
    [
        ("S....\n.#...\n....G\nlane 1,0 1,3 back\n", "is land"),
        ("S....\n.....\n....G\nlane 1,0 1,7 back\n", "off the 3x5 map"),
        ("S....\n.....\n....G\nlane 0,0 0,3 back\n", "crosses the start S"),
        ("S....\n.....\n....G\nlane 2,1 2,4 back\n", "crosses the goal G"),
        ("S....\n.....\n....G\nlane 1,0 1,3 1,1 back\n", "must not cross itself"),
        ("S....\n.....\n....G\ncurrent 1,0 1,4 sideways\n", "a current is"),
        ("S....\n.....\n....G\ncurrent 1,0 1,4 up 1.5\n", "probability"),
        ("S....\n.....\n....G\ncurrent 1,0 1,9 up\n", "reaches off"),
        ("S....\n.....\n....G\nferry 1,0 1,4\n", "neither a map row"),
        ("S....\n.....\n....G\nlane 1,0 1,4 back at x\n", "at K"),
        ("S.\n..\n.G\nlane 0,1 1,1 back\nlane 1,0 1,1 back\n", "meet"),
        # a one-cell-wide channel with a vessel shuttling between S and G: no way past it
        ("S...G\nlane 0,1 0,3 back\n", "in no start phase"),
        # two vessels of one two-cell lane swap cells at every step
        ("S...\n....\n....\n...G\nlane 1,2 2,2 back at 0 1\n", "line 5: two vessels pass through"),
        ("S...\n....\n....\n...G\nlane 1,0 1,2 back\nlane 1,1 1,3 back at 2\n",
         "lines 5 and 6: two vessels pass through each other between"),
        # off the map, although its period (2 * 29 = 58) is also too long
        ("S....\n.....\n....G\nlane 1,0 1,30 back\n", "off the 3x5 map"),
        ("S....\n.....\n....G\nlane 1,0 1,3 back at 6\n", "'at 6' is at or beyond the lane's period"),
        ("S....\n.....\n....G\nlane 1,0 1,3 oneway\n", "a one-way lane is"),
        ("S....\n.....\n....G\nlane 1,0 1,3 oneway every 0\n", "K must be 1-24"),
        ("S....\n.....\n....G\nlane 1,0 1,3 oneway every 25\n", "K must be 1-24"),
        ("S....\n.....\n....G\nlane 1,0 1,3 oneway every 3 at 3\n", "'at 3' is at or beyond"),
        ("S....\n.....\n....G\nlane 1,0 1,3 oneway every 3 at 1 1\n", "'at 1' is given twice"),
        ("S....\n.....\n....G\nlane 0,0 2,0 oneway every 3\n", "crosses the start S"),
        ("S....\n.....\n....G\nlane 2,4 2,1 oneway every 3\n", "crosses the goal G"),
    ],
)
def test_bad_sea_is_one_clear_error(text, named):
    """Each malformed or impossible sea raises ValueError with words that name the problem."""
    with pytest.raises(ValueError, match=named):
        Sea(text)


def test_a_one_way_stream_enters_moves_and_leaves():
    """lane 1,0 1,3 oneway every 3 at 1: a vessel enters (1,0) at phases 1 (mod 3), moves one
    cell east a step and leaves after (1,3); at phase t a vessel is i cells along if it entered
    at t - i. Entering and leaving, it swaps with no one."""
    sea = Sea("S...\n....\n...G\nlane 1,0 1,3 oneway every 3 at 1\n")
    assert sea.period == 3
    assert [sorted(cells) for cells in sea.occupied] == [[(1, 2)], [(1, 0), (1, 3)], [(1, 1)]]
    assert sea.came_from[1] == {(1, 0): None, (1, 3): (1, 2)}
    # at the entry cell as a vessel enters: it arrives in the USV's cell, a collision
    _, reward, terminated, _, info = at(sea, (0, 0), 0).step(DOWN)
    assert (reward, terminated, info["vessel_collision"]) == (-10.0, True, True)
    # into the last cell as its vessel leaves the lane: no collision, and no swap from nowhere
    _, reward, terminated, _, info = at(sea, (0, 3), 1).step(DOWN)
    assert (reward, terminated, info["position"]) == (0.0, False, (1, 3))


def test_a_one_way_stream_may_be_longer_than_its_period():
    """every 2 on a 5-cell track: three vessels at once, two cells apart, none meeting."""
    sea = Sea("S....\n.....\n....G\nlane 1,0 1,4 oneway every 2\n")
    assert sea.period == 2
    assert [sorted(c) for c in sea.occupied] == [[(1, 0), (1, 2), (1, 4)], [(1, 1), (1, 3)]]
    marks = sea.marks(0)
    assert sorted(map(tuple, marks["vessels"])) == [(1, 0), (1, 2), (1, 4)]
    assert sea.render(phase=1).splitlines()[1] == ".V.V."


def test_period_over_the_bound_is_refused():
    """Lanes of periods 4 and 10 (lcm 20) are fine; 4 and 14 (lcm 28) exceed MAX_PERIOD."""
    ok = "S.......\n........\n........\n.......G\nlane 1,0 1,2 back\nlane 2,0 2,5 back\n"
    assert Sea(ok).period == 20
    bad = ok.replace("2,5", "2,7")
    assert MAX_PERIOD < 28
    with pytest.raises(ValueError, match="period of 28"):
        Sea(bad)


# ------------------------------------------------------------------ train.py on a sea
ROOT = Path(__file__).resolve().parent.parent


def train_py(*args):
    return subprocess.run([sys.executable, "train.py", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=240)  # fmt: skip


@pytest.mark.slow
def test_train_py_on_a_sea_reports_the_metrics_and_draws_the_gif(tmp_path):
    """A short run on a sea file: the metrics against T* in the output and in summary.json
    (every start phase judged), the sea's settings recorded, sea.gif drawn with --animate."""
    sea_file = tmp_path / "tiny.txt"
    sea_file.write_text(LANE)
    out = tmp_path / "run"
    proc = train_py("--map", sea_file, "--steps", 600, "--learn-start", 100, "--stay", "yes",
                    "--quiet", "--animate", "--out", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "from S at 4 start phases: success" in proc.stdout, proc.stdout
    assert "greedy route from S in start phase 0: " in proc.stdout, proc.stdout
    assert "(T* 6 from this phase)" in proc.stdout, proc.stdout
    lines = proc.stdout.splitlines()
    verdict = [line for line in lines if line.startswith(("solved (", "not solved ("))]
    bar = "the bar: success from every start phase, time-SPL >= 0.95"
    assert len(verdict) == 1 and bar in verdict[0], proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["phase"], summary["stay"]) == ("radar", "yes")
    sea = summary["sea"]
    assert sea["phases"] == 4 and sea["period"] == 4 and sea["t_star"] == [6, 6, 6, 6]
    assert sea["start_phases"] == [0, 1, 2, 3]
    assert set(sea) >= {"success", "vessel_collision", "land_collision", "timeout", "optimal_share",
                        "time_spl", "return", "v_star", "solved", "bar"}  # fmt: skip
    assert verdict[0].startswith("solved") == sea["solved"]
    assert summary["env_kind"] == "sea"
    assert (out / "sea.gif").stat().st_size > 0 and (out / "route.gif").stat().st_size > 0


@pytest.mark.parametrize(
    "args, named",
    [
        (["--map", "2", "--phase", "none"], "--phase: applies only to a dynamic sea"),
        (["--map", "2", "--stay", "yes"], "--stay: applies only to a dynamic sea"),
    ],
)
def test_sea_flags_on_a_static_map_are_refused_in_one_line(args, named, tmp_path):
    proc = train_py(*args, "--out", tmp_path / "x")
    assert proc.returncode == 2 and named in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_bad_sea_file_is_one_line_and_exit_2(tmp_path):
    """A lane over land in a sea file: one line naming the file and the line, exit status 2."""
    bad = tmp_path / "bad.txt"
    bad.write_text("S....\n.#...\n....G\nlane 1,0 1,3 back\n")
    proc = train_py("--map", bad, "--out", tmp_path / "x")
    assert proc.returncode == 2, proc.stderr
    assert f"{bad}, line 4: lane cell 1,1 is land" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.slow
def test_a_sea_checkpoint_loads_on_its_sea_only(tmp_path):
    """--save on a sea records phase and stay; --load goes on in them, refuses another input
    (--phase none) and a static map, each in one line."""
    sea_file, ckpt = tmp_path / "tiny.txt", tmp_path / "a.npz"
    sea_file.write_text(LANE)
    proc = train_py("--map", sea_file, "--steps", 300, "--learn-start", 100, "--quiet", "--out",
                    tmp_path / "a", "--save", ckpt)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = train_py("--map", sea_file, "--load", ckpt, "--steps", 100, "--quiet", "--out",
                    tmp_path / "b")  # fmt: skip
    assert proc.returncode == 0 and "phase radar, stay no" in proc.stdout, proc.stdout + proc.stderr
    for args, message in (
        (["--map", sea_file, "--phase", "none"], "trained with --phase radar, not none"),
        (["--map", "2"], "the checkpoint was trained on a dynamic sea; 2 is a static map"),
    ):
        proc = train_py(*args, "--load", ckpt, "--out", tmp_path / "c")
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
