"""Hypothesis strategies for random tabular MDPs, shared by the dynamic-programming tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from fest.models.mdp import MDP


def random_mdp(rng: np.random.Generator, n_states: int, n_actions: int, gamma: float,
               terminal: bool) -> MDP:
    """A dense random MDP; with ``terminal`` the last state is terminal and every row reaches it
    with probability >= 0.1, so every policy is proper and gamma may be 1."""
    P = rng.dirichlet(np.ones(n_states), size=(n_actions, n_states))
    if terminal:
        P = 0.9 * P
        P[:, :, -1] += 0.1
    R = rng.normal(size=(n_actions, n_states, n_states))
    return MDP(P, R, gamma=gamma, terminal=[n_states - 1] if terminal else None)


@st.composite
def mdps(draw, max_states: int = 6, max_actions: int = 3) -> MDP:
    """Random MDPs: gamma in [0, 0.95] without terminal states, up to 1 with one."""
    seed = draw(st.integers(0, 2**32 - 1))
    n_states = draw(st.integers(1, max_states))
    n_actions = draw(st.integers(1, max_actions))
    terminal = n_states > 1 and draw(st.booleans())
    gamma = draw(st.floats(0.0, 1.0 if terminal else 0.95))
    return random_mdp(np.random.default_rng(seed), n_states, n_actions, gamma, terminal)
