"""Checkpoints: an agent and the env it was trained in, to an .npz file and back.

A checkpoint holds the online and target parameters, the RMSprop state, the Config, the
algorithm's flags, the counters, the random generator's state, the kind of env (a static map
or a sea) and every env setting (env.EnvConfig, sea.SeaConfig) with the map's size. The replay memory is not saved: a loaded agent refills it
before learning again. Nothing is unpickled on load.

    save(agent, "run.npz", env)
    agent, env_record = load("run.npz"); check_fits(env_record, agent, env, "run.npz")
"""

import dataclasses
import json
import os

import numpy as np

from agent import Config, DQNAgent
from study.cli import flag

FORMAT = "usv-dqn-checkpoint-4"  # 4: the env's kind; 3: every env setting; 2: encoding and size
OLD_FORMATS = ("usv-dqn-checkpoint-3", "usv-dqn-checkpoint-2")


def _param_groups(agent):
    return (
        ("online", agent.online.params),
        ("target", agent.target.params),
        ("rms_v", agent.optimizer.v),
    )


def env_record(env):
    """What a checkpoint records of its env: its kind, every setting, and the map's size."""
    return {"kind": env.kind, **env.settings.as_dict(), "height": env.height, "width": env.width}


def save(agent, path, env):
    """Write the agent and env_record(env) to `path` (under a temporary name, then renamed)."""
    arrays = {"format": np.array(FORMAT)}
    for prefix, params in _param_groups(agent):
        for k, p in params.items():
            arrays[f"{prefix}/{k}"] = p
    meta = {
        "config": dataclasses.asdict(agent.config),
        "obs_dim": agent.obs_dim,
        "n_actions": agent.n_actions,
        "dueling": agent.dueling,
        "prioritized": agent.prioritized,
        "double": agent.double,
        "seed": agent.seed,
        "env_steps": agent.env_steps,
        "learn_steps": agent.learn_steps,
        "beta": getattr(agent.memory, "beta", None),
        "rng_state": agent.rng.bit_generator.state,
        "env": env_record(env),
    }
    arrays["meta"] = np.array(json.dumps(meta))
    tmp = f"{path}.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load(path):
    """(agent, env record) from a file written by `save`; ValueError (one line) on a bad file.

    The env record of a format-2 checkpoint holds only the encoding and the map size.
    """
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such checkpoint file")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        if str(arrays.get("format")) not in (FORMAT, *OLD_FORMATS):
            raise ValueError("missing format marker")
        meta = json.loads(str(arrays["meta"]))
        config = Config(**meta["config"])
    except Exception as e:  # a zip that is not ours, a text file, a truncated file, ...
        raise ValueError(f"{path}: not a checkpoint written by checkpoint.save ({e})") from None
    agent = DQNAgent(
        meta["obs_dim"],
        meta["n_actions"],
        config,
        dueling=meta["dueling"],
        prioritized=meta["prioritized"],
        double=meta["double"],
        seed=meta["seed"],
    )
    for prefix, params in _param_groups(agent):
        for k, p in params.items():
            saved = arrays.get(f"{prefix}/{k}")
            if saved is None or saved.shape != p.shape:
                got = "missing" if saved is None else f"shape {saved.shape}"
                raise ValueError(f"{path}: {prefix}/{k} is {got}, expected shape {p.shape}")
            p[...] = saved
    agent.env_steps, agent.learn_steps = meta["env_steps"], meta["learn_steps"]
    if meta["beta"] is not None and agent.prioritized:
        agent.memory.beta = meta["beta"]
    agent.rng.bit_generator.state = meta["rng_state"]
    record = meta.get("env") or {"obs": "xy"}  # format 2 without a record: all were xy
    if record.get("kind") == "charts":
        record.setdefault("memory", "none")  # an agent of many charts saved before it remembered
    return agent, record


def check_writable(path):
    """ValueError (one line) if a checkpoint cannot be written at `path`: checked before training."""
    if not os.access(os.path.dirname(os.path.abspath(path)), os.W_OK):
        raise ValueError(f"--save {path}: its directory does not exist or is not writable")


def describe(path, agent, record, env):
    """One line on a loaded checkpoint: its steps, and the env settings the run goes on in."""
    shown = ", ".join(f"{k} {str(v).lower()}" for k, v in env.settings.as_dict().items())
    unrecorded = [k for k in env.settings.as_dict() if k not in record]  # an older checkpoint
    shown += f" ({', '.join(unrecorded)} not recorded: the flags')" if unrecorded else ""
    return f"loaded {path}: {agent.env_steps} env steps; env settings {shown}"


def recorded_kind(record):
    """The kind of env a record was trained on ("static" or "sea"); a checkpoint from before
    the kind was recorded tells a sea by its sea settings."""
    return record.get("kind") or ("sea" if "phase" in record else "static")


def check_kind(record, kind, path, spec):
    """ValueError (one line) if the map `spec`, of `kind`, is not the kind the checkpoint was
    trained on: checked before the env is built with the checkpoint's settings."""
    kinds = {"static": "a static map", "sea": "a dynamic sea", "charts": "many static charts"}
    world = {"charts": "static"}  # an agent of many charts plans on any one of them
    if world.get(recorded_kind(record), recorded_kind(record)) != world.get(kind, kind):
        raise ValueError(f"{path}: the checkpoint was trained on {kinds[recorded_kind(record)]}; "
                         f"{spec} is {kinds[kind]}")  # fmt: skip


def check_fits(record, agent, env, path, obs_dim=None):
    """ValueError (one line) if a loaded agent does not fit this env: its settings, its size.
    obs_dim: the input the agent is given on env, if not env's own (an agent with a memory)."""
    check_kind(record, env.kind, path, "this map")
    for name, value in env.settings.as_dict().items():
        if name in record and record[name] != value:
            shown = "none" if record[name] is None else record[name]
            raise ValueError(
                f"{path}: the checkpoint was trained with {flag(name)} {shown}, "
                f"not {'none' if value is None else value}"
            )
    shape = (record.get("height"), record.get("width"))
    if env.obs in ("onehot", "rowcol") and shape != (env.height, env.width):
        raise ValueError(
            f"{path}: checkpoint is for a {shape[0]}x{shape[1]} map, this map is "
            f"{env.height}x{env.width} (the {env.obs} encoding has one input per row/cell)"
        )
    obs_dim = env.obs_dim if obs_dim is None else obs_dim
    if (agent.obs_dim, agent.n_actions) != (obs_dim, env.n_actions):
        raise ValueError(
            f"{path}: checkpoint is for obs_dim={agent.obs_dim}, n_actions={agent.n_actions}; "
            f"this map needs {obs_dim} and {env.n_actions}"
        )
