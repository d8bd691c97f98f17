"""Checkpoints (study/checkpoint.py): the agent and its env settings round-trip, bad files and an
env that does not fit are refused in one line."""

import numpy as np
import pytest

from agent import Config, DQNAgent
from env import GridWorld
from study import checkpoint


def test_save_load_round_trip(tmp_path):
    """Every array, the config, the flags, the counters and the random stream come back."""
    cfg = Config(learn_start=4, batch_size=4, target_update=3)
    agent = DQNAgent(2, 4, cfg, dueling=True, prioritized=True, double=True, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        agent.remember(rng.normal(size=2), 1, 0.0, rng.normal(size=2), False)
        agent.learn()
    path = tmp_path / "agent.npz"
    checkpoint.save(agent, path, GridWorld(1, obs="xy"))
    loaded, record = checkpoint.load(path)
    assert (loaded.dueling, loaded.prioritized, loaded.double) == (True, True, True)
    assert loaded.config == agent.config
    assert (loaded.env_steps, loaded.learn_steps) == (10, 7)
    for name in ("online", "target"):
        for k, p in getattr(agent, name).params.items():
            np.testing.assert_array_equal(getattr(loaded, name).params[k], p)
    for k, v in agent.optimizer.v.items():
        np.testing.assert_array_equal(loaded.optimizer.v[k], v)
    assert loaded.memory.beta == agent.memory.beta
    assert loaded.act(np.zeros(2)) == agent.act(
        np.zeros(2)
    ), "the random stream continues where it was"


def test_load_rejects_bad_files(tmp_path):
    """A missing file, a text file, a foreign .npz and a wrong shape are each named."""
    with pytest.raises(ValueError, match="no such checkpoint"):
        checkpoint.load(tmp_path / "missing.npz")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a checkpoint"):
        checkpoint.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="not a checkpoint"):
        checkpoint.load(other)
    # right format, wrong shapes
    agent = DQNAgent(2, 4, seed=0)
    checkpoint.save(agent, tmp_path / "good.npz", GridWorld(1, obs="xy"))
    with np.load(tmp_path / "good.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["online/W1"] = np.zeros((3, 3))
    np.savez(tmp_path / "bad_shape.npz", **arrays)
    with pytest.raises(ValueError, match="online/W1"):
        checkpoint.load(tmp_path / "bad_shape.npz")


def test_the_record_holds_every_env_setting(tmp_path):
    """A checkpoint records the kind of env, every EnvConfig field and the map size, as trained."""
    env = GridWorld(2, obs="onehot", start="fixed", edge="stay", collision="end", max_steps=77)
    agent = DQNAgent(env.obs_dim, env.n_actions, seed=0)
    checkpoint.save(agent, tmp_path / "a.npz", env)
    _, record = checkpoint.load(tmp_path / "a.npz")
    assert record == {
        "kind": "static",
        "obs": "onehot",
        "start": "fixed",
        "edge": "stay",
        "collision": "end",
        "max_steps": 77,
        "window": 4,
        "height": 10,
        "width": 10,
    }


@pytest.mark.parametrize(
    "other, named",
    [
        ({"edge": "stay"}, "--edge collide"),
        ({"collision": "end"}, "--collision stay"),
        ({"start": "fixed"}, "--start random"),
        ({"max_steps": 50}, "--max-steps none"),
    ],
)
def test_check_fits_refuses_other_env_settings(tmp_path, other, named):
    """An env whose rules differ from the checkpoint's is refused, naming the trained setting."""
    env = GridWorld(2)
    agent = DQNAgent(env.obs_dim, env.n_actions, seed=0)
    checkpoint.save(agent, tmp_path / "a.npz", env)
    loaded, record = checkpoint.load(tmp_path / "a.npz")
    checkpoint.check_fits(record, loaded, GridWorld(3), "a.npz")  # same rules, other map: fits
    with pytest.raises(ValueError, match=named):
        checkpoint.check_fits(record, loaded, GridWorld(2, **other), "a.npz")


def test_a_format_2_checkpoint_still_loads(tmp_path):
    """A checkpoint of the previous format (encoding and map size only) loads; the settings it
    does not record are absent from its record, so check_fits cannot refuse them."""
    import json

    env = GridWorld(2)
    agent = DQNAgent(env.obs_dim, env.n_actions, seed=0)
    checkpoint.save(agent, tmp_path / "new.npz", env)
    with np.load(tmp_path / "new.npz") as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["env"] = {"obs": "rowcol", "height": 10, "width": 10}
    arrays["meta"], arrays["format"] = np.array(json.dumps(meta)), np.array("usv-dqn-checkpoint-2")
    np.savez(tmp_path / "old.npz", **arrays)
    loaded, record = checkpoint.load(tmp_path / "old.npz")
    assert record == {"obs": "rowcol", "height": 10, "width": 10}
    checkpoint.check_fits(record, loaded, GridWorld(2, edge="stay"), "old.npz")
    with pytest.raises(ValueError, match="--obs rowcol, not xy"):
        checkpoint.check_fits(record, loaded, GridWorld(2, obs="xy"), "old.npz")
