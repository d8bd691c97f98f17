"""The agent's learning step (section II-C): TD targets, terminal masking, double DQN,
checkpoints, and that it really learns a small maze."""

import numpy as np
import pytest

from agent import Config, DQNAgent
from env import DOWN, RIGHT, UP, GridWorld
from loop import train


def agent_with_constant_target(q_value, double=False):
    """An agent whose target network outputs `q_value` everywhere (zero weights, bias = q)."""
    agent = DQNAgent(2, 3, Config(gamma=0.5), double=double, seed=0)
    for k, p in agent.target.params.items():
        p[...] = 0.0
    agent.target.params["b3"][...] = q_value
    return agent


def test_td_target_masks_terminal_transitions():
    """gamma 0.5, max Q' = [1, 5, 2] -> 5: y = r + 0.5 * 5 unless done, then y = r."""
    agent = agent_with_constant_target([1.0, 5.0, 2.0])
    y = agent.td_target(np.array([1.0, 10.0]), np.zeros((2, 2)), np.array([0.0, 1.0]))
    np.testing.assert_allclose(y, [1.0 + 2.5, 10.0])


def test_double_target_picks_the_action_with_the_online_network():
    """Target Q' = [1, 5, 2]; the online net prefers action 2, so y = r + gamma * Q'(s', 2) = 0 + 0.5 * 2."""
    agent = agent_with_constant_target([1.0, 5.0, 2.0], double=True)
    for p in agent.online.params.values():
        p[...] = 0.0
    agent.online.params["b3"][...] = [0.0, 0.0, 9.0]
    y = agent.td_target(np.array([0.0]), np.zeros((1, 2)), np.array([0.0]))
    np.testing.assert_allclose(y, [1.0])
    agent.double = False
    np.testing.assert_allclose(
        agent.td_target(np.array([0.0]), np.zeros((1, 2)), np.array([0.0])), [2.5]
    )


def test_learn_returns_none_before_learn_start_then_a_loss():
    agent = DQNAgent(2, 4, Config(learn_start=10, batch_size=4), seed=0)
    rng = np.random.default_rng(0)
    for i in range(10):
        assert agent.learn() is None
        agent.remember(rng.normal(size=2), i % 4, 0.0, rng.normal(size=2), False)
    loss = agent.learn()
    assert isinstance(loss, float) and loss >= 0


def test_learning_step_reduces_the_loss_on_a_fixed_batch():
    """A terminal transition with r = 1 repeated: Q(s, a) must move toward 1."""
    agent = DQNAgent(2, 4, Config(learn_start=1, batch_size=8, lr=1e-2), seed=0)
    s = np.array([0.3, -0.2])
    agent.remember(s, 2, 1.0, s, True)
    before = agent.q_values(s)[0, 2]
    for _ in range(200):
        agent.learn()
    after = agent.q_values(s)[0, 2]
    assert abs(after - 1.0) < 0.2 * abs(
        before - 1.0
    ), f"Q(s, a) went from {before:.3f} to {after:.3f}, target 1"


def test_prioritized_learning_updates_priorities():
    agent = DQNAgent(2, 4, Config(learn_start=4, batch_size=4), prioritized=True, seed=0)
    for i in range(4):
        agent.remember(np.array([0.1 * i, 0.0]), i, 10.0 * i, np.zeros(2), True)
    agent.learn()
    p = agent.memory.tree.get(np.arange(4))
    assert not np.allclose(p, 1.0), "priorities must change from the initial 1.0 after learning"


def test_epsilon_schedule_and_greedy_act():
    agent = DQNAgent(
        2, 4, Config(epsilon_start=0.5, epsilon_end=0.1, epsilon_decay_steps=100), seed=0
    )
    assert agent.epsilon == 0.5
    agent.env_steps = 50
    assert agent.epsilon == pytest.approx(0.3)
    agent.env_steps = 1000
    assert agent.epsilon == pytest.approx(0.1)
    obs = np.array([0.2, 0.4])
    assert agent.act(obs, greedy=True) == int(np.argmax(agent.q_values(obs)))


def test_learning_rate_schedule_by_hand_and_in_the_step():
    """lr_end: linear from lr to lr_end over lr_decay_steps env steps, then lr_end;
    RMSprop takes the step with the rate of the moment: at a rate of 0 nothing moves."""
    agent = DQNAgent(2, 4, Config(lr=1e-3, lr_end=1e-4, lr_decay_steps=100), seed=0)
    got = []
    for steps in (0, 50, 100, 1000):
        agent.env_steps = steps
        got.append(agent.learning_rate)
    assert got == pytest.approx([1e-3, 5.5e-4, 1e-4, 1e-4])
    assert DQNAgent(2, 4, Config(lr=2e-3)).learning_rate == 2e-3, "no lr_end: a constant rate"

    agent = DQNAgent(2, 4, Config(lr=1e-2, lr_end=0.0, lr_decay_steps=3, learn_start=1,
                                  batch_size=2), seed=0)  # fmt: skip
    s = np.array([0.3, -0.2])
    for _ in range(2):  # env steps 1 and 2: the rate is 2/3 and 1/3 of lr
        agent.remember(s, 1, 1.0, s, True)
        before = agent.online.flat.copy()
        agent.learn()
        assert agent.optimizer.lr == pytest.approx(1e-2 * (1 - agent.env_steps / 3))
        assert not np.array_equal(agent.online.flat, before), "a rate above 0 moves the weights"
    agent.remember(s, 1, 1.0, s, True)  # env step 3: the decay has ended at 0
    before = agent.online.flat.copy()
    agent.learn()
    assert np.array_equal(agent.online.flat, before), "at a rate of 0 the weights stay"


def test_a_decay_needs_both_its_end_and_its_length():
    """A decay has an end and a length: either one alone is refused by name."""
    with pytest.raises(ValueError, match="lr_decay_steps=500 needs lr_end"):
        Config(lr_decay_steps=500)
    with pytest.raises(ValueError, match="lr_end=0.0 needs lr_decay_steps"):
        Config(lr_end=0.0)


def test_random_action_frequency_is_epsilon():
    agent = DQNAgent(2, 4, Config(epsilon_start=0.5, epsilon_end=0.5), seed=0)
    obs = np.zeros(2)
    greedy = agent.act(obs, greedy=True)
    acts = np.array([agent.act(obs) for _ in range(8000)])
    # greedy with prob 1 - eps + eps/4 = 0.625
    assert abs(np.mean(acts == greedy) - 0.625) < 0.02


def test_works_for_other_obs_dim_and_n_actions():
    agent = DQNAgent(
        5, 7, Config(learn_start=8, batch_size=8), dueling=True, prioritized=True, double=True
    )
    rng = np.random.default_rng(0)
    for _ in range(20):
        agent.remember(rng.normal(size=5), int(rng.integers(7)), 1.0, rng.normal(size=5), False)
        agent.learn()
    assert agent.q_values(rng.normal(size=(3, 5))).shape == (3, 7)
    assert 0 <= agent.act(rng.normal(size=5)) < 7


def test_nan_loss_stops_with_the_step():
    agent = DQNAgent(2, 4, Config(learn_start=2, batch_size=2), seed=0)
    agent.remember(np.zeros(2), 0, np.nan, np.zeros(2), True)
    agent.remember(np.zeros(2), 0, np.nan, np.zeros(2), True)
    with pytest.raises(FloatingPointError, match="learning step 1"):
        agent.learn()


def test_bad_config_values():
    with pytest.raises(ValueError, match="lr"):
        Config(lr=0)
    with pytest.raises(ValueError, match="gamma"):
        Config(gamma=1.5)
    with pytest.raises(ValueError, match="epsilon_decay_steps=0"):
        Config(epsilon_decay_steps=0)  # None means "the map's"; 0 is not that
    with pytest.raises(ValueError, match="learning would never begin"):
        Config(memory_size=100, learn_start=101)
    Config(memory_size=100, learn_start=100)  # full memory at the first learning step: allowed


SMALL_MAZE = """
S.#..
..#..
..#.#
.....
#.#.G
"""


@pytest.mark.slow  # two training runs
@pytest.mark.parametrize("dueling", [False, True], ids=["dqn", "dueling+per"])
def test_learns_the_optimal_route_on_a_small_maze(dueling):
    """5x5 maze with a wall to go around (BFS 8 moves): seeded, the greedy route becomes optimal."""
    env = GridWorld(SMALL_MAZE)
    agent = DQNAgent(env.obs_dim, 4, Config(), dueling=dueling, prioritized=dueling, seed=0)
    train(env, agent, 15_000, early_stop=True)
    verdict = env.judge(agent)
    route = verdict["route"]
    assert verdict["optimal"] and len(route) - 1 == env.shortest_path_length() == 8, env.render(route)


class TablePolicy:
    """A stand-in agent whose greedy action in each cell is given by a table {cell: action}
    (it reads the cell back from the rowcol encoding)."""

    def __init__(self, env, table):
        self.env, self.table = env, table

    def q_values(self, obs):
        rows = np.argmax(obs[:, : self.env.height], axis=1)
        cols = np.argmax(obs[:, self.env.height :], axis=1)
        q = np.zeros((len(obs), 4))
        q[np.arange(len(obs)), [self.table.get((r, c), UP) for r, c in zip(rows, cols)]] = 1.0
        return q


def test_judge_counts_moves_not_cells_and_a_detour_or_a_loop_is_not_optimal():
    """GridWorld.judge on 2 x 3 water, S top-left, G top-right (optimum 2 moves): straight on is
    optimal (3 cells, 2 moves); the detour below reaches G in 4 moves, not optimal; a policy that
    bumps into the top edge never reaches G."""
    env = GridWorld("S.G\n...")
    straight = env.judge(TablePolicy(env, {(0, 0): RIGHT, (0, 1): RIGHT}))
    assert straight == {"optimal": True, "route": [(0, 0), (0, 1), (0, 2)], "reached": True}
    detour = {(0, 0): DOWN, (1, 0): RIGHT, (1, 1): RIGHT, (1, 2): UP}
    verdict = env.judge(TablePolicy(env, detour))
    assert verdict["reached"] and len(verdict["route"]) - 1 == 4 and not verdict["optimal"]
    stuck = env.judge(TablePolicy(env, {}))  # UP everywhere: a bump, back to S, a revisit
    assert (stuck["reached"], stuck["optimal"], stuck["route"]) == (False, False, [(0, 0)])


# ------------------------------------------------------------------------- n-step returns
def stored(agent):
    """The transitions in the (uniform) memory, oldest first: (obs[0], action, reward, next[0], done)."""
    m = agent.memory
    return [
        (m.obs[i, 0], m.action[i], m.reward[i], m.next_obs[i, 0], m.done[i]) for i in range(len(m))
    ]


def feed(agent, rewards, terminated_at=None, truncated_at=None):
    """Remember steps t = 0, 1, ... with obs [t, 0], action t % 4 and the given rewards."""
    for t, r in enumerate(rewards):
        agent.remember(
            np.array([t, 0.0]),
            t % 4,
            r,
            np.array([t + 1, 0.0]),
            t == terminated_at,
            t == truncated_at,
        )


def test_n_step_returns_by_hand():
    agent = DQNAgent(2, 4, Config(gamma=0.5, n_step=3, learn_start=1), seed=0)
    feed(agent, [1.0, 2.0, 4.0, 8.0])
    # step 0: 1 + 0.5*2 + 0.25*4 = 3, bootstraps from s_3; step 1: 2 + 0.5*4 + 0.25*8 = 6, from s_4
    assert stored(agent) == [(0, 0, 3.0, 3, 0.0), (1, 1, 6.0, 4, 0.0)]
    assert agent.env_steps == 4  # every step counts, stored or still waiting


def test_n_step_terminal_stores_the_waiting_steps_with_shorter_returns():
    agent = DQNAgent(2, 4, Config(gamma=0.5, n_step=3, learn_start=1), seed=0)
    feed(agent, [0.0, 0.0, 0.0, 10.0], terminated_at=3)
    assert stored(agent) == [
        (0, 0, 0.0, 3, 0.0),
        (1, 1, 2.5, 4, 1.0),  # 0 + 0.5*0 + 0.25*10, then the terminal state: no bootstrap
        (2, 2, 5.0, 4, 1.0),
        (3, 3, 10.0, 4, 1.0),
    ]
    feed(agent, [1.0, 1.0, 1.0])  # a new episode starts with nothing waiting from the last one
    assert stored(agent)[-1] == (0, 0, 1.75, 3, 0.0)


def test_n_step_truncation_drops_the_steps_without_an_nth_successor():
    agent = DQNAgent(2, 4, Config(gamma=0.5, n_step=3, learn_start=1), seed=0)
    feed(agent, [1.0, 0.0, 0.0, 0.0, 0.0], truncated_at=3)
    # step 0 (successor s_3) and step 1 (s_4, the state at the cut) are stored; steps 2 and 3 are
    # dropped; step 4 belongs to the next episode and waits
    assert [(o, r, nx) for o, _, r, nx, _ in stored(agent)] == [(0, 1.0, 3), (1, 0.0, 4)]


def test_one_step_is_the_plain_transition_and_the_target_discounts_by_gamma_to_the_n():
    agent = DQNAgent(2, 4, Config(gamma=0.5, learn_start=1), seed=0)
    feed(agent, [1.0, -10.0, 10.0], terminated_at=2)
    assert stored(agent) == [(0, 0, 1.0, 1, 0.0), (1, 1, -10.0, 2, 0.0), (2, 2, 10.0, 3, 1.0)]
    for n, expected in ((1, 1.0 + 0.5 * 4.0), (3, 1.0 + 0.125 * 4.0)):
        agent = DQNAgent(2, 3, Config(gamma=0.5, n_step=n), seed=0)
        for p in agent.target.params.values():
            p[...] = 0.0
        agent.target.params["b3"][...] = 4.0  # Q(s', .; theta^-) = 4 everywhere
        y = agent.td_target(np.array([1.0]), np.zeros((1, 2)), np.array([0.0]))
        np.testing.assert_allclose(y, [expected])


def test_huber_loss_by_hand():
    """Huber, threshold 1: delta^2 / 2 inside [-1, 1], |delta| - 1/2 outside; slope = clip(delta)."""
    from agent import huber_loss, squared_loss

    delta = np.array([-3.0, -0.5, 0.0, 0.5, 2.0])
    loss, slope = huber_loss(delta)
    np.testing.assert_allclose(loss, [2.5, 0.125, 0.0, 0.125, 1.5])
    np.testing.assert_allclose(slope, [-1.0, -0.5, 0.0, 0.5, 1.0])
    loss, slope = squared_loss(delta)
    np.testing.assert_allclose(loss, [9.0, 0.25, 0.0, 0.25, 4.0])
    np.testing.assert_allclose(slope, [-6.0, -1.0, 0.0, 1.0, 4.0])


def test_clip_by_norm_rescales_only_long_gradients():
    """[3, 4] has norm 5: clipped to norm 1 it is [0.6, 0.8]; a limit of 10 leaves it alone."""
    from agent import clip_by_norm

    np.testing.assert_allclose(clip_by_norm(np.array([3.0, 4.0]), 1.0), [0.6, 0.8])
    np.testing.assert_allclose(clip_by_norm(np.array([3.0, 4.0]), 10.0), [3.0, 4.0])


def agent_on_a_fixed_batch(**config):
    """A float64 dueling agent whose memory always returns one batch with |delta| well above 1,
    and whose optimizer records the gradient it is given instead of stepping."""
    cfg = Config(learn_start=1, batch_size=8, dtype="float64", **config)
    agent = DQNAgent(3, 4, cfg, dueling=True, seed=1)
    rng = np.random.default_rng(0)
    batch = {
        "obs": rng.normal(size=(8, 3)),
        "action": rng.integers(4, size=8),
        "reward": rng.normal(scale=3.0, size=8),  # some TD errors beyond Huber's threshold
        "next_obs": rng.normal(size=(8, 3)),
        "done": (rng.random(8) < 0.3).astype(float),
    }
    w = rng.uniform(0.2, 1.0, size=8)  # importance-sampling weights
    agent.memory.add(np.zeros(3), 0, 0.0, np.zeros(3), False)  # so that learning begins
    agent.memory.sample = lambda n: (np.arange(8), batch, w)
    recorded = {}
    agent.optimizer.step = lambda grads: recorded.update(grads)

    def loss_at(theta):
        """The loss learn() minimises, as a function of the online parameters alone."""
        from agent import LOSSES

        saved = agent.online.flat.copy()
        agent.online.flat[...] = theta
        y = agent.td_target(batch["reward"], batch["next_obs"], batch["done"])
        q = agent.online.forward(batch["obs"])
        agent.online.flat[...] = saved
        delta = y - q[np.arange(8), batch["action"]]
        return float(w @ LOSSES[cfg.loss](delta)[0]) / 8, np.abs(delta).max()

    return agent, recorded, loss_at


@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_learning_step_gradient_matches_finite_differences(loss):
    """The gradient learn() hands to RMSprop is dL/dtheta of mean_j w_j l(delta_j): a centred
    finite difference on 60 parameters (all layers) agrees to a relative error below 1e-6."""
    agent, recorded, loss_at = agent_on_a_fixed_batch(loss=loss)
    theta = agent.online.flat.copy()
    assert loss_at(theta)[1] > 2.0, "the batch should reach Huber's linear part"
    agent.learn()
    g = recorded["theta"]
    idx = np.random.default_rng(2).choice(theta.size, 60, replace=False)
    h = 1e-6
    numeric = []
    for i in idx:
        plus, minus = theta.copy(), theta.copy()
        plus[i] += h
        minus[i] -= h
        numeric.append((loss_at(plus)[0] - loss_at(minus)[0]) / (2 * h))
    numeric = np.array(numeric)
    rel = np.abs(g[idx] - numeric) / np.maximum(np.abs(g[idx]) + np.abs(numeric), 1e-8)
    assert (
        rel.max() < 1e-6
    ), f"mine {g[idx][rel.argmax()]} vs finite difference {numeric[rel.argmax()]}"


def test_gradient_clipping_keeps_the_direction_and_caps_the_norm():
    """With clip_grad = 0.01 the step's gradient is the unclipped one scaled to norm 0.01."""
    agent, recorded, _ = agent_on_a_fixed_batch()
    agent.learn()
    g = recorded["theta"].copy()
    assert np.linalg.norm(g) > 0.01
    clipped_agent, clipped, _ = agent_on_a_fixed_batch(clip_grad=0.01)
    clipped_agent.learn()
    np.testing.assert_allclose(np.linalg.norm(clipped["theta"]), 0.01)
    np.testing.assert_allclose(clipped["theta"], g * (0.01 / np.linalg.norm(g)))


def test_bad_loss_and_clip_values_are_named():
    """An unknown loss or initialisation, or a clip norm <= 0, is a ValueError naming the field."""
    with pytest.raises(ValueError, match="loss='l1'"):
        Config(loss="l1")
    with pytest.raises(ValueError, match="clip_grad=0"):
        Config(clip_grad=0)
    with pytest.raises(ValueError, match="init='xavier'"):
        Config(init="xavier")
    with pytest.raises(ValueError, match="rms_rho=1"):
        Config(rms_rho=1.0)  # v would never forget its first gradient
