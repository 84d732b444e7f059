"""Exercise checks of the EST and history notebooks (04 and 05).

Probable histories and the returns an EST stores (04); difference sets, replayed states and
the size of a history in factored form (05).
"""

from __future__ import annotations

import numpy as np

from fest.checks import is_int
from fest.structures.est import ExtendedSequenceTree
from fest.structures.history import apply_diff, history_diff, probable_histories, state_diff
from fest.teaching.exercises.base import Verdict, as_float, not_whole

__all__ = ["check_est_stored_return", "check_factored_count", "check_probable_histories",
           "check_replayed_state", "check_state_diff"]


def check_probable_histories(history, gamma: float, answer: object) -> Verdict:
    """Exercise: the probable histories of a history (Alg. 11), as ``{state: [actions]}``.

    The answer maps each state that has an action in ``history`` to the action sequence of
    its best path to the final state. The reference is
    :func:`fest.structures.history.probable_histories`.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> h = History([(0,), (1,), (0,), (2,)], [0, 1, 2], [-1.0, -1.0, 0.0])
    >>> check_probable_histories(h, 0.9, {(0,): [2], (1,): [1, 2]})
    [correct] probable histories: 2 states, each with its best path (Alg. 11)
    """
    name = "probable histories"
    expected = {p.states[0]: list(p.actions) for p in probable_histories(history, gamma)}
    if not isinstance(answer, dict):
        return Verdict(name, False, f"expected a dict state -> list of actions, got "
                       f"{type(answer).__name__}")
    try:
        given = {tuple(int(v) for v in s): [int(a) for a in acts] for s, acts in answer.items()}
    except (TypeError, ValueError):
        return Verdict(name, False, "keys must be states (tuples of ints) and values lists of "
                       "action indices")
    missing = [s for s in expected if s not in given]
    extra = [s for s in given if s not in expected]
    if missing or extra:
        return Verdict(name, False, f"states missing {missing}, not expected {extra}",
                       "one entry per distinct state that has an action in the history "
                       "(not the final state)")
    for s, acts in expected.items():
        if given[s] != acts:
            hint = "compare returns: a later visit of the same state may have a better path"
            first = history.states.index(s)
            if given[s] == list(history.actions[first:]):
                hint = "that is the history from the first visit; Alg. 11 jumps to the later " \
                       "visit of a state when its path returns more"
            return Verdict(name, False, f"state {s}: got actions {given[s]}, expected {acts}",
                           hint)
    return Verdict(name, True, f"{len(expected)} states, each with its best path (Alg. 11)")


def check_est_stored_return(histories, settings, sequence: object, state: object,
                            answer: object) -> Verdict:
    """Exercise: the R an EST stores for ``state`` under an action sequence after some adds.

    The reference adds ``histories`` in order to a fresh
    :class:`fest.structures.est.ExtendedSequenceTree` (Alg. 5 ADD-HISTORY) and reads
    :meth:`~fest.structures.est.ExtendedSequenceTree.paths`.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> from fest.settings import Settings
    >>> hs = [History([(0,), (1,)], [1], [2.0]), History([(0,), (1,)], [1], [4.0])]
    >>> check_est_stored_return(hs, Settings(alpha=0.5), (1,), (0,), 3.0)
    [correct] stored return: R of (0,) after the sequence (1,) is 3
    """
    name = "stored return"
    est = ExtendedSequenceTree(settings)
    for h in histories:
        est.add_history(h)
    sequence, state = tuple(sequence), tuple(state)  # type: ignore[arg-type]
    stored = est.paths().get(sequence, (0.0, {}))[1].get(state)
    if stored is None:
        return Verdict(name, False, f"the EST stores nothing for {state} after {sequence}",
                       "pick a sequence and state that the histories contain")
    expected = stored[1]
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"R of {state} after the sequence {sequence} is {expected:g}")
    k = len(sequence)  # the tuple of s_{k-1} sits in the node reached by actions[:k]
    returns = [h.returns(settings.gamma)[k - 1] for h in histories
               if tuple(h.actions[:k]) == sequence and h.states[k - 1] == state]
    hint = "the first add stores R_i; each later one moves R by alpha (R_i - R)"
    if returns and abs(value - float(np.mean(returns))) <= 1e-6:
        hint = "R is not the mean of the returns: it moves by alpha (R_i - R) per add"
    elif returns and abs(value - returns[-1]) <= 1e-6:
        hint = "the last add does not replace R: it moves it by alpha (R_i - R)"
    return Verdict(name, False, f"got {value:g}, not the stored R", hint)


def _pairs(answer: object, variables) -> tuple[tuple[int, int], ...] | None:
    """A difference set answer as sorted (variable, value) index pairs, or None if unreadable.

    Accepted: index pairs, or (with ``variables``) a dict of variable name -> value label.
    """
    try:
        if isinstance(answer, dict):
            names = [v.name for v in variables]
            pairs = [(names.index(k), variables[names.index(k)].values.index(v))
                     for k, v in answer.items()]
        else:
            pairs = [(int(b), int(v)) for b, v in answer]  # type: ignore[union-attr]
    except (TypeError, ValueError, AttributeError):
        return None
    return tuple(sorted(pairs))


def check_state_diff(before: tuple, after: tuple, answer: object,
                     variables=None) -> Verdict:
    """Exercise: the difference set of one step (Alg. 8 lines 5-9).

    ``answer`` lists the changed variables with their *new* values: ``(variable index,
    value index)`` pairs, or with ``variables`` a dict ``{name: label}``.

    Examples
    --------
    >>> check_state_diff((2, 2, 3, 0), (1, 4, 3, 0), [(0, 1), (1, 4)])
    [correct] state diff: {(0, 1), (1, 4)} changed
    """
    name = "state diff"
    expected = state_diff(tuple(before), tuple(after))
    pairs = _pairs(answer, variables)
    if pairs is None:
        return Verdict(name, False, f"expected (variable, value) pairs or a dict of names, "
                       f"got {answer!r}")
    shown = "{" + ", ".join(map(str, expected)) + "}" if expected else "nothing"
    if pairs == expected:
        return Verdict(name, True, f"{shown} changed")
    old = tuple((b, before[b]) for b, _ in expected)
    if pairs == old:
        hint = "you gave the old values: a difference set holds the values after the step"
    elif set(expected) < set(pairs):
        hint = "list only the variables whose value changed"
    else:
        hint = "compare the two states variable by variable; keep (variable, new value)"
    return Verdict(name, False, f"got {pairs}, which is not the change", hint)


def check_replayed_state(factored, k: int, answer: object) -> Verdict:
    """Exercise: the state after ``k`` steps, rebuilt from a factored history.

    Examples
    --------
    >>> from fest.structures.history import History, history_diff
    >>> fh = history_diff(History([(0, 0), (1, 0), (1, 1)], [0, 1], [0.0, 0.0]))
    >>> check_replayed_state(fh, 2, (1, 1))
    [correct] replayed state: after 2 steps the state is (1, 1)
    """
    name = "replayed state"
    states = apply_diff(factored).states
    try:
        state = tuple(int(v) for v in answer)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected a state (a tuple of value indices), got {answer!r}")
    if state == states[k]:
        return Verdict(name, True, f"after {k} steps the state is {states[k]}")
    hint = "start from the initial state and apply the first k difference sets in order"
    if state in (states[k - 1] if k else None, states[k + 1] if k + 1 < len(states) else None):
        hint = "off by one step: states[0] is the initial state, before any difference"
    return Verdict(name, False, f"got {state}, not the state after {k} steps", hint)


def check_factored_count(history, answer: object) -> Verdict:
    """Exercise: stored values of a history in factored form (Alg. 8), actions and rewards aside.

    The rule of notebook 05: the initial state stores its ``k`` values, every changed
    variable stores 2 (which variable, its new value).

    Examples
    --------
    >>> from fest.structures.history import History
    >>> check_factored_count(History([(0, 0), (1, 0), (1, 1)], [0, 1], [0.0, 0.0]), 6)
    [correct] factored count: 2 + 2 * 2 changes = 6
    """
    name = "factored count"
    k = len(history.states[0])
    changes = sum(len(diff) for _, diff, _ in history_diff(history).steps)
    expected = k + 2 * changes
    if not is_int(answer):
        return not_whole(name, answer)
    if answer == expected:
        return Verdict(name, True, f"{k} + 2 * {changes} changes = {expected}")
    hint = "the initial state's values, then (variable, value) for every change"
    if answer == k * len(history.states):
        hint = "that is the flat count: every state stores all its values"
    elif answer == k + changes:
        hint = "a change stores two things: which variable, and its new value"
    return Verdict(name, False, f"{answer} is not the factored count", hint)
