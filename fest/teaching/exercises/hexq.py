"""Exercise checks of the HEXQ notebook (08): variable order, level-1 exits, learning speed."""

from __future__ import annotations

import numpy as np

from fest.checks import is_int
from fest.learning.hexq import change_counts, variable_order
from fest.teaching.exercises.base import Verdict

__all__ = ["check_first_optimal_episode", "check_level1_exits", "check_variable_order"]


def check_variable_order(transitions, variables, answer: object) -> Verdict:
    """Exercise: HEXQ's variable order, most often changing first (Sec. 2.4.2.1).

    The reference is :func:`fest.learning.hexq.variable_order` of the exploration ``transitions``
    (ties keep the environment's order); ``variables`` are ``env.variables``.

    Examples
    --------
    >>> from fest.models.factored import Variable
    >>> from fest.learning.hexq import Transition
    >>> xs = [Variable("a", (0, 1)), Variable("b", (0, 1, 2))]
    >>> steps = [Transition((0, 0), 0, 0.0, (0, 1), False),
    ...          Transition((0, 1), 0, 0.0, (1, 2), False)]
    >>> check_variable_order(steps, xs, ["b", "a"])
    [correct] variable order: ['b', 'a'] (changes: b 2, a 1)
    """
    name = "variable order"
    names = [v.name for v in variables]
    counts = change_counts(transitions, len(names))
    expected = [names[i] for i in variable_order(transitions, len(names))]
    try:
        given = [str(v) for v in answer]  # type: ignore[union-attr]
    except TypeError:
        return Verdict(name, False, f"expected a list of variable names, got {answer!r}")
    if isinstance(answer, str) or given != expected:
        hint = "count, for each variable, the transitions whose next state has another value"
        if given == expected[::-1]:
            hint = "level 1 is the variable that changes most often: sort in decreasing order"
        elif sorted(given) != sorted(names):
            hint = f"list every variable once: {names}"
        return Verdict(name, False, f"{given!r} is not the order of the change counts", hint)
    detail = ", ".join(f"{names[i]} {counts[i]}" for i in variable_order(transitions, len(names)))
    return Verdict(name, True, f"{expected} (changes: {detail})")


def _level1_exits(env, variable: int) -> set[tuple[int, str]]:
    """(value of ``variable``, action name) pairs of the steps, from any non-terminal state
    reachable from a start of ``env``, that change another variable or end the episode."""
    mdp, states = env.to_mdp(), env.valid_states()
    todo = [env.state_index(s) for s, _ in env.initial_distribution()
            if not env.is_terminal(s)]
    seen, pairs = set(todo), set()
    while todo:
        i = todo.pop()
        for a in range(mdp.n_actions):
            for j in np.flatnonzero(mdp.P[a, i]):
                changed = any(x != y for k, (x, y) in enumerate(zip(states[i], states[j],
                                                                    strict=True))
                              if k != variable)
                if mdp.terminal[j] or changed:
                    pairs.add((states[i][variable], env.actions[a]))
                if not mdp.terminal[j] and j not in seen:
                    seen.add(int(j))
                    todo.append(int(j))
    return pairs


def check_level1_exits(env, variable: str, answer: object) -> Verdict:
    """Exercise: the level-1 exits ``<value, action>`` of HEXQ in a fixed instance.

    An exit is a (value of the level-1 ``variable``, action) pair whose step changes another
    variable or ends the episode (Sec. 2.4.2.1). The reference is read off ``env.to_mdp()``
    over the states reachable from the start; the answer is a set of ``(value, action name)``.

    Examples
    --------
    >>> import fest
    >>> check_level1_exits(fest.make("taxi-loc"), "loc", {(23, "pickup"), (20, "putdown")})
    [correct] level-1 exits: [(20, 'putdown'), (23, 'pickup')]
    """
    name = "level-1 exits"
    names = [v.name for v in env.variables]
    if variable not in names:
        return Verdict(name, False, f"{variable!r} is not a variable; expected one of {names}")
    expected = _level1_exits(env, names.index(variable))
    try:
        given = {(value, env.actions[a] if isinstance(a, (int, np.integer)) else str(a))
                 for value, a in answer}  # type: ignore[union-attr]
    except (TypeError, ValueError, IndexError):
        return Verdict(name, False, f"expected a set of (value, action) pairs, got {answer!r}")
    if given == expected:
        return Verdict(name, True, f"{sorted(expected)}")
    hint = "an exit is a step that changes Pass or Dest, or ends the episode"
    kinds = {a for _, a in given - expected}
    if len({v for v, a in given if a == "pickup"}) > 1 >= len({v for v, a in expected
                                                               if a == "pickup"}):
        hint = ("Dest is the current target: in a fixed instance a pickup succeeds only where "
                "this passenger waits; elsewhere it costs -10 and changes nothing")
    elif kinds - {"pickup", "putdown"}:
        hint = "moves change only the location: they are never exits here"
    elif expected - given and all(a == "putdown" for _, a in expected - given):
        hint = "the delivery ends the episode: a terminating step is an exit too"
    return Verdict(name, False, f"{sorted(given)} are not the exits", hint)


def check_first_optimal_episode(steps: object, optimal: int, answer: object) -> Verdict:
    """Exercise: the first episode (1-based) whose step count is at most ``optimal``.

    ``None`` is the answer when no episode gets there.

    Examples
    --------
    >>> check_first_optimal_episode([90, 40, 15, 17, 15], 15, 3)
    [correct] first optimal episode: 3
    """
    name = "first optimal episode"
    counts = np.asarray(steps, dtype=float)
    hits = np.flatnonzero(counts <= optimal)
    expected = int(hits[0]) + 1 if hits.size else None
    if answer is None or expected is None:
        if answer is expected:
            return Verdict(name, True, "no episode reaches the optimal step count")
        return Verdict(name, False, f"got {answer!r}",
                       "look for the first episode with steps <= the optimum; None if none")
    if not is_int(answer):
        return Verdict(name, False, f"expected a whole number or None, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"{expected}")
    hint = "the first episode whose steps are <= the optimal count"
    if answer == expected - 1:
        hint = "episodes are counted from 1, as in the thesis figures"
    elif hits.size > 1 and answer in hits + 1:
        hint = "that episode is optimal, but an earlier one already was"
    return Verdict(name, False, f"{answer} is not the first optimal episode", hint)
