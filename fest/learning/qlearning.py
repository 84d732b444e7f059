"""Tabular Q-learning (Alg. 3) and Watkins Q(lambda) with eligibility traces.

Table 4.1 lists lambda = 0.9 while Alg. 3 is one-step Q-learning; the learner below is
Watkins Q(lambda) (Watkins 1989; Sutton & Barto 1998, Sec. 7.6) and is exactly Alg. 3 for
``settings.lambda_ == 0`` (docs/ambiguities.md#q-lambda).
"""

from __future__ import annotations

import math

import numpy as np

from fest.checks import check_int, is_int, is_real
from fest.errors import InvalidActionError, InvalidHistoryError
from fest.settings import Settings

__all__ = ["TRACE_FLOOR", "QLearning", "QTable"]

#: Traces below this are dropped (a trace of 1 falls below it after ~109 steps at
#: gamma * lambda = 0.81); it bounds the work per step, the effect on Q is below 1e-10 * alpha.
TRACE_FLOOR = 1e-10

State = tuple[int, ...]


class QTable:
    """Sparse Q(s, a): a dict from state to an array of |A| values, created at 0 on first use.

    Factored spaces are too large to allocate densely; only visited states are stored.

    Examples
    --------
    >>> Q = QTable(3)
    >>> Q[(0, 1)].tolist(), len(Q)
    ([0.0, 0.0, 0.0], 1)
    """

    def __init__(self, n_actions: int) -> None:
        self.n_actions = check_int("n_actions", n_actions, minimum=1, error=InvalidActionError)
        self.table: dict[State, np.ndarray] = {}

    def __getitem__(self, state: State) -> np.ndarray:
        row = self.table.get(state)
        if row is None:
            row = self.table[state] = np.zeros(self.n_actions)
        return row

    def __contains__(self, state: State) -> bool:
        return state in self.table

    def __len__(self) -> int:
        return len(self.table)


class QLearning:
    """Watkins Q(lambda); one-step Q-learning (Alg. 3) when ``settings.lambda_ == 0``.

    Per step (Sutton & Barto 1998, Fig. 7.14, accumulating traces):
    ``delta = r + gamma max_a' Q(s', a') - Q(s, a)`` (no bootstrap from a terminal s'),
    ``e(s, a) += 1``, ``Q += alpha delta e`` for every traced pair, then ``e *= gamma
    lambda``. Watkins cuts all traces when the next action taken is not greedy with respect
    to Q (:meth:`next_action`): an exploratory action ends the greedy trajectory the traces
    credit. With lambda = 0 only Q(s, a) changes, by Alg. 3 line 8:
    ``Q(s,a) = (1 - alpha) Q(s,a) + alpha (r + gamma max_a' Q(s',a'))``.

    Parameters
    ----------
    n_actions : int
    settings : Settings
        Uses ``alpha``, ``gamma`` and ``lambda_``.

    Examples
    --------
    >>> learner = QLearning(2, Settings(alpha=0.5, gamma=0.9, lambda_=0.0))
    >>> learner.update((0,), 1, 1.0, (1,), terminated=True)
    1.0
    >>> learner.Q[(0,)].tolist()
    [0.0, 0.5]
    """

    def __init__(self, n_actions: int, settings: Settings) -> None:
        self.settings = settings
        self.Q = QTable(n_actions)
        self.traces: dict[tuple[State, int], float] = {}

    def values(self, state: State) -> np.ndarray:
        """Q(state, .) (a live row of the table)."""
        return self.Q[state]

    def is_greedy(self, state: State, action: int) -> bool:
        """True if ``action`` has the maximal Q value in ``state`` (ties count as greedy)."""
        values = self.Q[state].tolist()  # Python's max on a short list beats numpy's
        return values[action] == max(values)

    def next_action(self, state: State, action: int) -> None:
        """Tell the learner the action about to be taken in ``state``: cut traces if exploratory.

        Call it for every action, whoever chose it (epsilon-greedy or the tree). With
        ``lambda_ == 0`` there are no traces, and nothing to do.
        """
        if self.settings.lambda_ != 0 and not self.is_greedy(state, action):
            self.traces.clear()

    def update(self, state: State, action: int, reward: float, next_state: State,
               terminated: bool) -> float:
        """One Q(lambda) step for the transition ``state, action -> reward, next_state``.

        Parameters
        ----------
        state, next_state : tuple of int
        action : int
        reward : float
        terminated : bool
            True if ``next_state`` is terminal: its value is taken as 0 and the traces end.

        Returns
        -------
        float
            The TD error delta.

        Raises
        ------
        InvalidActionError
            If ``action`` is not in ``range(n_actions)``.
        InvalidHistoryError
            If ``reward`` is not a finite number (it would make Q non-finite, and the
            action choices of :mod:`fest.learning.agents` rely on finite rows without checking
            them).
        """
        # the exact-class tests spare a learning step the slower abstract-type checks
        if (action.__class__ is not int and not is_int(action)) \
                or not 0 <= action < self.Q.n_actions:
            raise InvalidActionError(
                f"action {action!r} is not in range({self.Q.n_actions})")
        if (reward.__class__ is not float and not is_real(reward)) or not math.isfinite(reward):
            raise InvalidHistoryError(f"reward must be a finite number, got {reward!r}")
        s = self.settings
        # plain floats: the same IEEE arithmetic without numpy's per-scalar overhead
        target = reward if terminated else reward + s.gamma * max(self.Q[next_state].tolist())
        row = self.Q[state]
        q_sa = row.item(action)
        delta = target - q_sa
        if s.lambda_ == 0:  # Alg. 3 line 8, no trace bookkeeping
            row[action] = q_sa + s.alpha * delta
            return delta
        key = (state, action)
        self.traces[key] = self.traces.get(key, 0.0) + 1.0
        decay = s.gamma * s.lambda_
        kept = {}
        for (ts, ta), e in self.traces.items():
            self.Q[ts][ta] += s.alpha * delta * e
            if e * decay >= TRACE_FLOOR:
                kept[(ts, ta)] = e * decay
        self.traces = {} if terminated else kept
        return delta

    def end_episode(self) -> None:
        """Forget the traces (an episode that was truncated ends without a terminal update)."""
        self.traces.clear()
