"""An agent made of a table over a sea's states, for the tests of what judges a sea's greedy
policy (beyond/plan.py asks an agent for q_values of the observations of the states its
rollouts reach, and nothing else)."""

import numpy as np


class TableAgent:
    """Q-values from a table over the sea's states, (S, A): the row of the state each observation
    belongs to, found by the observation itself. Where states share an observation (no network
    could tell them apart) they must share a greedy action, or the table is refused."""

    def __init__(self, sea, q, gamma=0.95):
        self.q = np.asarray(q)
        self.config = type("Config", (), {"gamma": gamma})
        self.state = {}
        for s, row in enumerate(sea._state_obs.reshape(-1, sea.obs_dim)):
            first = self.state.setdefault(row.tobytes(), s)
            assert np.argmax(self.q[first]) == np.argmax(self.q[s]), (
                f"states {first} and {s} look the same and the table acts differently in them")

    def q_values(self, obs):
        return self.q[[self.state[row.tobytes()] for row in np.asarray(obs)]]


def policy(sea, actions, gamma=0.95):
    """A TableAgent whose greedy action in each state is `actions` (S,)."""
    return TableAgent(sea, np.eye(sea.n_actions)[actions], gamma)
