"""Hypothesis strategies for random episodes over small factored state spaces (structure tests)."""

from __future__ import annotations

from collections.abc import Sequence

from hypothesis import strategies as st

from fest.structures.history import History


@st.composite
def random_walks(draw, n_vars: int = 3, n_values: int = 3, n_actions: int = 3,
                 steps: tuple[int, int] = (1, 6),
                 rewards: Sequence[float] = (0.0, 1.0, -1.0, 5.0)) -> History:
    """A random walk: each step changes a random subset of the variables (or none), so that
    states repeat and probable histories share suffixes."""
    n = draw(st.integers(*steps))
    states = [tuple(draw(st.integers(0, n_values - 1)) for _ in range(n_vars))]
    for _ in range(n):
        changed = draw(st.sets(st.integers(0, n_vars - 1), max_size=n_vars))
        states.append(tuple((v + draw(st.integers(1, n_values - 1))) % n_values
                            if i in changed else v for i, v in enumerate(states[-1])))
    actions = [draw(st.integers(0, n_actions - 1)) for _ in range(n)]
    rewards_drawn = [draw(st.sampled_from(list(rewards))) for _ in range(n)]
    return History(states, actions, rewards_drawn)
