"""The USV grid world: dynamics, the paper's rewards (section III-B), the maps and bad input."""

from pathlib import Path

import numpy as np
import pytest

from env import DOWN, LEFT, MAPS, RIGHT, UP, GridWorld

ROOT = Path(__file__).resolve().parent.parent

TINY = """
S.#
...
#.G
"""


def test_rewards_and_termination_on_a_tiny_map():
    """S(0,0) -> RIGHT (0,1) reward 0 -> RIGHT into '#' reward -10 -> DOWN, DOWN, RIGHT to G: +10."""
    env = GridWorld(TINY, start="fixed")
    obs, info = env.reset()
    assert info["position"] == (0, 0)
    _, r, term, trunc, info = env.step(RIGHT)
    assert (r, term, trunc, info["position"]) == (0.0, False, False, (0, 1))
    _, r, term, _, info = env.step(RIGHT)
    assert (r, term, info["position"]) == (-10.0, False, (0, 1)), "collision='stay' bounces back"
    env.step(DOWN)
    env.step(DOWN)
    _, r, term, trunc, info = env.step(RIGHT)
    assert (r, term, trunc, info["position"]) == (10.0, True, False, (2, 2))


def test_collision_end_mode_terminates():
    env = GridWorld(TINY, collision="end", start="fixed")
    env.reset()
    env.step(RIGHT)
    _, r, term, _, _ = env.step(RIGHT)
    assert (r, term) == (-10.0, True)


def test_edge_stay_keeps_the_usv_in_place_with_reward_zero():
    env = GridWorld(TINY, start="fixed", edge="stay")
    env.reset()
    for action in (UP, LEFT):
        _, r, term, _, info = env.step(action)
        assert (r, term, info["position"]) == (0.0, False, (0, 0))


def test_edge_collide_makes_the_edge_a_shore():
    """edge="collide": leaving the map is a collision (-10, stay), and ends it with collision="end"."""
    env = GridWorld(TINY, start="fixed", edge="collide")
    env.reset()
    for action in (UP, LEFT):
        _, r, term, _, info = env.step(action)
        assert (r, term, info["position"]) == (-10.0, False, (0, 0))
    _, r, term, _, info = env.step(RIGHT)
    assert (r, term, info["position"]) == (0.0, False, (0, 1)), "an open cell is as before"
    ending = GridWorld(TINY, start="fixed", edge="collide", collision="end")
    assert ending.move((0, 0), UP) == ((0, 0), -10.0, True)
    assert GridWorld(TINY, collision="end", edge="stay").move((0, 0), UP) == ((0, 0), 0.0, False)
    assert GridWorld(TINY).edge == "collide", "the default (docs/deviations.md)"


def test_truncation_at_max_steps():
    env = GridWorld(TINY, max_steps=3, start="fixed")
    env.reset()
    flags = [env.step(UP)[3] for _ in range(3)]
    assert flags == [False, False, True]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(UP)


def test_observation_scaling():
    env = GridWorld(1, obs="xy")
    np.testing.assert_allclose(env.encode(0, 0), [-1.0, -1.0])
    np.testing.assert_allclose(env.encode(9, 9), [1.0, 1.0])
    obs, _ = env.reset()
    assert obs.shape == (2,) and obs.dtype == np.float64
    rows, cols = env.free_cells()
    batch = env.encode(rows, cols)
    assert batch.shape == (len(rows), 2) and np.all(np.abs(batch) <= 1)


def test_step_returns_a_fresh_copy_of_the_encoded_cell():
    env = GridWorld(2, start="fixed")
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, env.encode(*env.start))
    obs[:] = 99.0  # changing what step or reset returned must not change later observations
    for action in [3, 3, 1, 1, 0, 2]:
        obs, _, _, _, info = env.step(action)
        np.testing.assert_array_equal(obs, env.encode(*info["position"]))
        obs[:] = 99.0
    assert np.array_equal(env.reset()[0], env.encode(*env.start))


@pytest.mark.parametrize("number", sorted(MAPS))
def test_built_in_maps_need_detours(number):
    """Same size for all, 10x10 to 16x16, BFS route >= 14 moves and longer than the Manhattan distance."""
    env = GridWorld(number)
    assert env.grid.shape == GridWorld(1).grid.shape
    assert 10 <= env.height <= 16 and 10 <= env.width <= 16
    manhattan = abs(env.start[0] - env.goal[0]) + abs(env.start[1] - env.goal[1])
    assert env.shortest_path_length() >= 14
    assert env.shortest_path_length() > manhattan, "heading straight for the target must fail"


def test_bfs_lengths_and_map_3_hardest():
    lengths = {m: GridWorld(m).shortest_path_length() for m in MAPS}
    assert lengths == {1: 19, 2: 18, 3: 23, 4: 18}
    assert max(lengths, key=lengths.get) == 3
    assert len({GridWorld(m).goal for m in MAPS}) == 4, "target points must be distinct"


def test_shortest_path_is_a_valid_route():
    env = GridWorld(3)
    path = env.shortest_path()
    assert path[0] == env.start and path[-1] == env.goal
    for a, b in zip(path, path[1:]):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 and not env.grid[b]


def test_render_draws_the_route():
    env = GridWorld(TINY)
    assert env.render() == "S.#\n...\n#.G"
    assert env.render([(0, 0), (1, 0), (1, 1), (2, 1), (2, 2)]) == "S.#\n**.\n#*G"


def test_from_file_ignores_blank_end_lines(tmp_path):
    path = tmp_path / "m.txt"
    path.write_text("\n\nS..\n..G\n\n")
    env = GridWorld.from_file(path)
    assert env.start == (0, 0) and env.goal == (1, 2) and env.shortest_path_length() == 3


@pytest.mark.parametrize("action", [4, -1, 1.5, "up", None, True])
def test_invalid_actions(action):
    env = GridWorld(TINY, start="fixed")
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_numpy_integer_actions_are_fine():
    env = GridWorld(TINY, start="fixed")
    env.reset()
    assert env.step(np.int64(RIGHT))[4]["position"] == (0, 1)


def test_step_before_reset_and_after_the_end():
    env = GridWorld(TINY, start="fixed")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(UP)
    env.reset()
    for a in (DOWN, RIGHT, DOWN, RIGHT):
        env.step(a)
    with pytest.raises(RuntimeError, match="ended"):
        env.step(UP)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("\n\n", "empty"),
        ("S..\n..\n..G", "line 2: row has 2 cells"),
        ("S.x\n..G", "line 1, column 3: unknown character 'x'"),
        ("...\n..G", "exactly one start"),
        ("S.S\n..G", "exactly one start 'S', found 2"),
        ("S..\n...", "exactly one goal"),
        ("S#.\n#.G", "line 2, column 3: the goal is unreachable"),
    ],
)
def test_bad_map_files(tmp_path, text, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        GridWorld.from_file(path)
    assert str(path) in str(info.value), "the error must name the file"


def test_unreadable_map_files(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        GridWorld.from_file(tmp_path / "missing.txt")
    with pytest.raises(ValueError, match="cannot read"):
        GridWorld.from_file(tmp_path)
    binary = tmp_path / "bin.txt"
    binary.write_bytes(b"S.\x00G\xff")
    with pytest.raises(ValueError, match="binary"):
        GridWorld.from_file(binary)


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="unknown map 7"):
        GridWorld(7)
    with pytest.raises(ValueError, match="collision"):
        GridWorld(1, collision="bounce")
    with pytest.raises(ValueError, match="edge=.wrap. .must be one of stay, collide"):
        GridWorld(1, edge="wrap")
    with pytest.raises(ValueError, match="max_steps"):
        GridWorld(1, max_steps=0)


def test_random_start_is_an_open_cell_and_seeded():
    """Exploring starts: every start is open water, never the goal; the same seed repeats them."""
    env = GridWorld(TINY, start="random")
    starts = [env.reset(seed=3)[1]["position"]] + [env.reset()[1]["position"] for _ in range(200)]
    assert all(not env.grid[s] and s != env.goal for s in starts)
    assert len(set(starts)) == 6, "all six open non-goal cells of TINY should occur"
    again = [env.reset(seed=3)[1]["position"]] + [env.reset()[1]["position"] for _ in range(200)]
    assert again == starts


# ------------------------------------------------------------------ location encodings
def test_xy_encoding_scales_the_corners_to_plus_minus_one():
    env = GridWorld(3, obs="xy")
    assert env.obs_dim == 2
    np.testing.assert_array_equal(env.encode([0, 9, 0], [0, 9, 9]), [[-1, -1], [1, 1], [-1, 1]])


def test_onehot_encoding_has_a_single_one_at_row_times_width_plus_col():
    env = GridWorld.from_file(ROOT / "maps" / "heldout_c.txt", obs="onehot")  # 12 x 12
    assert env.obs_dim == 144
    x = env.encode(np.array([0, 2, 11]), np.array([0, 5, 11]))  # (3, 144)
    assert x.shape == (3, 144) and (x.sum(axis=1) == 1).all(), "exactly one 1 per cell"
    assert x[0, 0] == 1 and x[1, 2 * 12 + 5] == 1 and x[2, 143] == 1


def test_rowcol_encoding_is_a_onehot_row_then_a_onehot_column():
    env = GridWorld(2, obs="rowcol")
    assert env.obs_dim == 20
    x = env.encode(3, 7)
    assert x.shape == (20,) and x.sum() == 2 and x[3] == 1 and x[10 + 7] == 1


@pytest.mark.parametrize("obs", ["xy", "onehot", "rowcol"])
def test_every_cell_gets_its_own_observation_and_step_returns_it(obs):
    env = GridWorld(4, obs=obs, start="fixed")
    rows, cols = np.indices(env.grid.shape)
    table = env.encode(rows.ravel(), cols.ravel())  # (H * W, obs_dim)
    assert table.shape == (100, env.obs_dim) and len(np.unique(table, axis=0)) == 100
    obs0, _ = env.reset()
    np.testing.assert_array_equal(obs0, env.encode(*env.start))
    obs1, *_ = env.step(DOWN)
    np.testing.assert_array_equal(obs1, env.encode(*env.position))


def test_unknown_encoding_is_an_error_naming_the_choices():
    with pytest.raises(ValueError, match="obs=.* .must be one of xy, onehot, rowcol"):
        GridWorld(1, obs="polar")
