"""Histories of events, probable pi*-histories (Alg. 11) and factored histories (Alg. 8).

A history is the sequence ``s1 a1 r2 s2 a2 r3 ... r_t s_t`` that an episode produces
(thesis Sec. 2.3.1). Here it is stored 0-based as three lists: ``states[i]``, the action
``actions[i]`` taken there and the reward ``rewards[i]`` received for it (the thesis's
r_{i+2} for 1-based positions), so ``len(states) == len(actions) + 1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from fest.checks import check_real, is_int
from fest.errors import InvalidHistoryError, InvalidStateError

__all__ = [
    "FactoredHistory",
    "History",
    "ProbableHistories",
    "apply_diff",
    "check_history",
    "check_lookup_path",
    "history_diff",
    "probable_histories",
    "probable_paths",
    "state_diff",
]

State = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]


def _as_index(value: Any, what: str) -> int:
    """``value`` as a non-negative int (numpy integers accepted), else InvalidHistoryError."""
    if value.__class__ is int and value >= 0:  # the common case, without abstract types
        return value
    if not is_int(value) or value < 0:
        raise InvalidHistoryError(f"{what} must be a non-negative integer, got {value!r}")
    return int(value)


def _as_reward(value: Any, what: str) -> float:
    if value.__class__ is float and math.isfinite(value):  # the common case
        return value
    if isinstance(value, (bool, str, bytes)) or not hasattr(value, "__float__"):
        raise InvalidHistoryError(f"{what} must be a finite number, got {value!r}")
    reward = float(value)
    if not math.isfinite(reward):
        raise InvalidHistoryError(f"{what} must be a finite number, got {value!r}")
    return reward


def _as_state(value: Any, what: str, width: int | None) -> State:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise InvalidHistoryError(f"{what} must be a tuple of value indices, got {value!r}")
    state = value if value.__class__ is tuple and all(
        v.__class__ is int and v >= 0 for v in value) else \
        tuple(_as_index(v, f"{what} value") for v in value)
    if not state:
        raise InvalidHistoryError(f"{what} must have at least one variable, got {value!r}")
    if width is not None and len(state) != width:
        raise InvalidHistoryError(
            f"{what} has {len(state)} values, expected {width} like the first state")
    return state


@dataclass(frozen=True)
class History:
    """A history of events ``s1 a1 r2 s2 ... r_t s_t`` (thesis Sec. 2.3.1, Alg. 11).

    Parameters
    ----------
    states : sequence of tuple of int
        The visited states, each a tuple of value indices of the same length; at least one.
    actions : sequence of int
        ``actions[i]`` is the action taken in ``states[i]``; ``len(states) - 1`` of them.
    rewards : sequence of float
        ``rewards[i]`` is the reward received for ``actions[i]`` (thesis r_{i+2}, 1-based).

    Raises
    ------
    InvalidHistoryError
        If there is no state, the lengths disagree, a state is not a non-empty tuple of
        non-negative ints of the common length, an action is not a non-negative int, or a
        reward is not finite.

    Examples
    --------
    >>> h = History([(0, 0), (1, 0), (1, 1)], [2, 0], [-1.0, 10.0])
    >>> len(h), h.returns(0.5)
    (2, [4.0, 10.0, 0.0])
    >>> History([(0,), (1,)], [0, 1], [0.0])
    Traceback (most recent call last):
    ...
    fest.errors.InvalidHistoryError: a history with 2 states needs 1 actions and 1 rewards, got 2 actions and 1 rewards
    """  # noqa: E501

    states: list[State]
    actions: list[int]
    rewards: list[float]

    def __post_init__(self) -> None:
        raw_states, raw_actions, raw_rewards = self.states, self.actions, self.rewards
        for name, seq in (("states", raw_states), ("actions", raw_actions),
                          ("rewards", raw_rewards)):
            if isinstance(seq, (str, bytes)) or not hasattr(seq, "__len__"):
                raise InvalidHistoryError(f"{name} must be a sequence, got {seq!r}")
        if len(raw_states) == 0:
            raise InvalidHistoryError("a history needs at least one state, got none")
        n = len(raw_states) - 1
        if len(raw_actions) != n or len(raw_rewards) != n:
            raise InvalidHistoryError(
                f"a history with {n + 1} states needs {n} actions and {n} rewards, "
                f"got {len(raw_actions)} actions and {len(raw_rewards)} rewards")
        first = _as_state(raw_states[0], "states[0]", None)
        states = [first] + [_as_state(s, f"states[{i}]", len(first))
                            for i, s in enumerate(raw_states[1:], start=1)]
        actions = [_as_index(a, f"actions[{i}]") for i, a in enumerate(raw_actions)]
        rewards = [_as_reward(r, f"rewards[{i}]") for i, r in enumerate(raw_rewards)]
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "rewards", rewards)

    @classmethod
    def _trusted(cls, states: list[State], actions: list[int],
                 rewards: list[float]) -> History:
        """A History from parts of an already validated one, without checking them again.

        For histories cut from a checked one (:func:`probable_histories`); the checks of
        ``__post_init__`` would otherwise be about half of an EST tree update.
        """
        history = object.__new__(cls)
        object.__setattr__(history, "states", states)
        object.__setattr__(history, "actions", actions)
        object.__setattr__(history, "rewards", rewards)
        return history

    def __len__(self) -> int:
        """The number of steps (actions)."""
        return len(self.actions)

    def returns(self, gamma: float) -> list[float]:
        """Discounted return from each position: ``G[i] = rewards[i] + gamma * G[i + 1]``.

        The list has ``len(self) + 1`` entries, the last (at the final state) 0. This is
        the R[i] of Alg. 12 lines 3-5, with r_{i+1} for the step from s_i
        (docs/ambiguities.md#alg12-rewards).

        Examples
        --------
        >>> History([(0,), (1,), (2,)], [0, 0], [1.0, 1.0]).returns(0.9)
        [1.9, 1.0, 0.0]
        """
        check_real("gamma", gamma, low=0.0, high=1.0)
        G = [0.0] * (len(self) + 1)
        for i in range(len(self) - 1, -1, -1):
            G[i] = self.rewards[i] + gamma * G[i + 1]
        return G


def check_history(value: object) -> History:
    """``value`` if it is a :class:`History`, else InvalidHistoryError (the structures' entry).

    Examples
    --------
    >>> check_history([(0,)])
    Traceback (most recent call last):
    ...
    fest.errors.InvalidHistoryError: expected a fest.structures.history.History, got [(0,)]
    """
    if not isinstance(value, History):
        raise InvalidHistoryError(f"expected a fest.structures.history.History, got {value!r}")
    return value


def check_lookup_path(states: Sequence[object], actions: Sequence[object]) -> None:
    """Refuse a path to look up (``lookup(states, actions)``) without one action a state:
    InvalidStateError when the lengths differ or are zero.

    Examples
    --------
    >>> check_lookup_path([(0,)], [])
    Traceback (most recent call last):
    ...
    fest.errors.InvalidStateError: lookup needs as many states as actions (>= 1), got 1 \
states and 0 actions
    """
    if len(states) != len(actions) or not states:
        raise InvalidStateError(
            f"lookup needs as many states as actions (>= 1), got {len(states)} states "
            f"and {len(actions)} actions")


@dataclass(frozen=True)
class FactoredHistory:
    """A history in the factored form of Alg. 8: initial state, then (action, diff, reward).

    Parameters
    ----------
    initial : tuple of int
        The initial state s1.
    steps : list of (int, tuple of (int, int), float)
        ``(action, diff, reward)`` per step; ``diff`` lists ``(variable index, new value
        index)`` of the variables that changed, sorted by variable index (empty when the
        action changed nothing).
    """

    initial: State
    steps: list[tuple[int, Diff, float]]

    def __len__(self) -> int:
        return len(self.steps)


def state_diff(before: tuple[int, ...], after: tuple[int, ...]) -> Diff:
    """The difference set of one step (Alg. 8 lines 5-9): the variables that changed.

    Parameters
    ----------
    before, after : tuple of int
        Two states of the same length (value indices).

    Returns
    -------
    tuple of (int, int)
        ``(b, after[b])`` for every variable index ``b`` with ``after[b] != before[b]``,
        in increasing ``b``; empty when nothing changed.

    Raises
    ------
    InvalidHistoryError
        If the states have different lengths.

    Examples
    --------
    >>> state_diff((1, 1, 2, 3), (2, 4, 2, 3))
    ((0, 2), (1, 4))
    >>> state_diff((0, 1), (0, 1))
    ()
    """
    if len(before) != len(after):
        raise InvalidHistoryError(
            f"states of different lengths {len(before)} and {len(after)}: {before} -> {after}")
    # a list comprehension by index: half the time of a generator over enumerate(zip(...)),
    # and the agent loop computes one per step while a sequence is active
    return tuple([(b, after[b]) for b in range(len(before)) if before[b] != after[b]])


def history_diff(history: History) -> FactoredHistory:
    """HISTORY-DIFF (Alg. 8): replace every state after the first by its difference set.

    Parameters
    ----------
    history : History

    Returns
    -------
    FactoredHistory
        ``steps[i] = (actions[i], diff, rewards[i])`` where ``diff`` holds
        ``(b, states[i + 1][b])`` for every variable ``b`` with
        ``states[i + 1][b] != states[i][b]``, in increasing ``b`` (Alg. 8 lines 5-9;
        :func:`state_diff` of the two states).

    See Also
    --------
    apply_diff : the inverse, back to a History.

    Examples
    --------
    >>> h = History([(1, 1, 2, 3), (1, 1, 3, 3), (2, 4, 3, 3)], [2, 4], [0.0, 0.0])
    >>> history_diff(h).steps
    [(2, ((2, 3),), 0.0), (4, ((0, 2), (1, 4)), 0.0)]
    """
    S = check_history(history).states
    steps = [(a, state_diff(S[i], S[i + 1]), r)
             for i, (a, r) in enumerate(zip(history.actions, history.rewards, strict=True))]
    return FactoredHistory(S[0], steps)


def apply_diff(factored: FactoredHistory) -> History:
    """Rebuild the History that :func:`history_diff` turned into ``factored`` (exact inverse).

    Parameters
    ----------
    factored : FactoredHistory

    Returns
    -------
    History

    Raises
    ------
    InvalidHistoryError
        If a difference names a variable index outside the state.

    See Also
    --------
    history_diff : the factored form it inverts (Alg. 8).

    Examples
    --------
    >>> h = History([(0, 0), (0, 1), (0, 1)], [3, 1], [-1.0, 5.0])
    >>> apply_diff(history_diff(h)) == h
    True
    """
    state = list(factored.initial)
    states = [tuple(state)]
    actions, rewards = [], []
    for i, (a, diff, r) in enumerate(factored.steps):
        for b, v in diff:
            if not 0 <= b < len(state):
                raise InvalidHistoryError(
                    f"step {i} changes variable {b}, expected an index in [0, {len(state)})")
            state[b] = v
        states.append(tuple(state))
        actions.append(a)
        rewards.append(r)
    return History(states, actions, rewards)


@dataclass(frozen=True)
class ProbableHistories:
    """The result of Alg. 11 as positions of one episode, with each position's return.

    Alg. 11 builds every probable history from suffixes it shares with others (line 6
    copies the best path of ``s_{i+1}``), so a position of the episode sits in many of
    them with the same successor, the same difference set and the same discounted
    return. This form keeps each of those once. A structure handed the batch
    (``structure.add_probable(batch, k)``, as :func:`fest.structures.est.update_tree` does)
    reads each position's state check, difference set and return from here, computed once
    per episode, with the numbers of adding ``batch.history(k)``. The histories it makes
    are plain :class:`History` objects: nothing of the batch travels with them.

    Attributes
    ----------
    episode : History
        The episode (checked).
    paths : list of list of int
        Per probable history, in the order of :func:`probable_histories`, the episode
        positions of its steps: step ``j`` takes ``episode.actions[p]`` in
        ``episode.states[p]`` for ``p = paths[k][j]``, and reaches ``episode.states[p + 1]``
        (the state of the next position); the last step reaches the final state.
    returns : list of float
        ``returns[p]``: the discounted return from position ``p`` along its path
        (``rewards[p] + gamma * returns[next position]``, 0.0 after the last step, as
        :meth:`History.returns` computes it); NaN at positions on no path, and
        ``returns[len(episode)] == 0.0`` at the final state.
    gamma : float
        The discount of the returns.
    """

    episode: History
    paths: list[list[int]]
    returns: list[float]
    gamma: float
    #: What the structures compute once per episode (:meth:`diffs`, :meth:`checked`).
    _cache: dict[object, Any] = field(default_factory=dict, compare=False, repr=False)

    def __len__(self) -> int:
        return len(self.paths)

    def history(self, k: int) -> History:
        """The ``k``-th probable history as a :class:`History` of its own."""
        S, A, r = self.episode.states, self.episode.actions, self.episode.rewards
        path = self.paths[k]
        return History._trusted([S[p] for p in path] + [S[-1]], [A[p] for p in path],
                                [r[p] for p in path])  # parts of a checked one

    def histories(self) -> list[History]:
        """Every probable history, in order (what :func:`probable_histories` returns)."""
        return [self.history(k) for k in range(len(self.paths))]

    def diffs(self) -> list[Diff]:
        """The difference set of each step of the episode (Alg. 8), computed once.

        ``diffs()[p]`` is :func:`state_diff` of ``states[p]`` and ``states[p + 1]``, the diff
        of every probable history's step at position ``p``.
        """
        diffs = self._cache.get("diffs")
        if diffs is None:
            S = self.episode.states
            diffs = self._cache["diffs"] = [state_diff(S[p], S[p + 1])
                                            for p in range(len(S) - 1)]
        return diffs

    def checked(self, by: object, check: Callable[[State], object]) -> None:
        """Run ``check`` on each distinct state of the episode, once per checker ``by``."""
        done = self._cache.setdefault("checked", {})
        if id(by) not in done:
            for state in dict.fromkeys(self.episode.states):
                check(state)
            done[id(by)] = by  # kept, so that the id is not reused while this lives


def probable_paths(history: History, gamma: float) -> ProbableHistories:
    """GENERATE-PROBABLE-HISTORIES (Alg. 11) as shared positions: :class:`ProbableHistories`.

    The same histories as :func:`probable_histories` (which is
    ``probable_paths(history, gamma).histories()``), each kept as the list of its episode
    positions, and each position's return computed once.

    Parameters
    ----------
    history : History
        An episode, normally ending in a terminal state.
    gamma : float
        Discount factor for the returns that are compared.

    Returns
    -------
    ProbableHistories

    Raises
    ------
    InvalidHistoryError
        If ``history`` is not a History.

    See Also
    --------
    probable_histories : the histories themselves (Alg. 11).

    Examples
    --------
    >>> h = History([(0,), (1,), (0,), (2,)], [0, 1, 2], [-1.0, -1.0, 0.0])
    >>> p = probable_paths(h, 0.9)
    >>> p.paths, p.returns[1:]
    ([[2], [1, 2]], [-1.0, 0.0, 0.0])
    """
    check_history(history)  # its parts are reused unchecked
    check_real("gamma", gamma, low=0.0, high=1.0)
    # the batch's own copy: editing the episode afterwards cannot make its returns stale
    history = History._trusted(list(history.states), list(history.actions),
                               list(history.rewards))
    n = len(history)
    S, r = history.states, history.rewards
    returns = [math.nan] * n + [0.0]
    if n == 0:
        return ProbableHistories(history, [], returns, gamma)
    # best[s]: the position that starts the best path of s; then[i]: the position after i on
    # the path through i, fixed when i's path is set (Alg. 11 line 6 copies the path of
    # s_{i+1} as it is then), n after the last step; R[s]: the return of best[s].
    then = [n] * n
    best: dict[State, int] = {S[n - 1]: n - 1}  # line 2
    returns[n - 1] = r[n - 1] + gamma * 0.0  # line 3, as History.returns computes it
    R: dict[State, float] = {S[n - 1]: returns[n - 1]}
    for i in range(n - 2, -1, -1):  # line 4
        candidate = r[i] + gamma * R[S[i + 1]]
        if S[i] not in R or candidate > R[S[i]]:  # line 5
            then[i] = best[S[i + 1]]  # line 6
            best[S[i]] = i
            R[S[i]] = returns[i] = candidate  # line 7
    paths = []
    for s in dict.fromkeys(S[:n]):  # by first occurrence
        path, p = [], best[s]
        while p < n:
            path.append(p)
            p = then[p]
        paths.append(path)
    return ProbableHistories(history, paths, returns, gamma)


def probable_histories(history: History, gamma: float) -> list[History]:
    """GENERATE-PROBABLE-HISTORIES (Alg. 11): per state, its best path to the final state.

    Scanning from the end, each position i gets the candidate ``s_i a_i r_{i+1}`` followed
    by the current best of ``s_{i+1}``; it replaces the stored best of ``s_i`` if ``s_i``
    has none yet or the candidate's discounted return is strictly higher (line 5). The
    result is the best path that follows the history forward in time and may jump ahead
    from a state to a later occurrence of the same state.

    Parameters
    ----------
    history : History
        An episode, normally ending in a terminal state.
    gamma : float
        Discount factor for the returns that are compared.

    Returns
    -------
    list of History
        One history per distinct state that has an action in ``history`` (the final state
        does not, unless it also occurs earlier), ordered by the state's **first occurrence
        in the history** (so the history of ``s_1`` comes first). The thesis returns a map
        and leaves the insertion order open (docs/ambiguities.md#alg11-order); with
        per-history decay the order changes the stored numbers. Empty for a history
        without steps. :func:`probable_paths` gives the same histories as positions of
        the episode.

    Raises
    ------
    InvalidHistoryError
        If ``history`` is not a History.

    See Also
    --------
    probable_paths : the same histories as positions in the episode, with the work they share.

    Notes
    -----
    The result is loop-free (no state repeats in a returned history) only when no loop
    pays: with positive rewards inside a loop, or a negative continuation value that a
    discounted detour postpones, line 5 prefers the path through the loop
    (docs/ambiguities.md#alg11-loops). Alg. 11 is followed literally there.

    Examples
    --------
    >>> h = History([(0,), (1,), (0,), (2,)], [0, 1, 2], [-1.0, -1.0, 0.0])
    >>> [(p.states, p.actions) for p in probable_histories(h, 0.9)]
    [([(0,), (2,)], [2]), ([(1,), (0,), (2,)], [1, 2])]
    """
    return probable_paths(history, gamma).histories()
