"""Exercise checks of the HEXQ notebook (08): one SMDP Q-learning update, variable order,
level-1 exits, learning speed."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fest.checks import check_int, check_real, is_int
from fest.domains.example import ExampleEnv
from fest.errors import InvalidSettingsError
from fest.learning.hexq import Transition, change_counts, variable_order
from fest.learning.options import Option, SMDPQLearning
from fest.settings import Settings
from fest.teaching.exercises.base import Case, Verdict, as_float, check_function

__all__ = [
    "check_first_optimal_episode_fn",
    "check_level1_exits",
    "check_smdp_update",
    "check_variable_order_fn",
]


def check_smdp_update(q_so: float, rewards: Sequence[float], next_values: Sequence[float],
                      alpha: float, gamma: float, answer: object) -> Verdict:
    """Exercise: one SMDP Q-learning update by hand (the rule of
    :mod:`fest.learning.options`, Alg. 6 line 11).

    An option started in ``s`` with value ``q_so`` ran ``k = len(rewards)`` primitive steps
    with those rewards and stopped in a non-terminal ``s'``, where the options that may start
    have the values ``next_values``. The answer is ``Q(s, o)`` after the update. The
    reference is :meth:`fest.learning.options.SMDPQLearning.update` on a table holding these
    values.

    Raises
    ------
    InvalidSettingsError
        If ``rewards`` or ``next_values`` is empty, or ``alpha`` or ``gamma`` is not in [0, 1].
    """
    name = "SMDP update"
    rewards = [float(r) for r in rewards]
    nxt = [float(v) for v in next_values]
    if not rewards or not nxt:
        raise InvalidSettingsError("rewards and next_values must not be empty")
    alpha, gamma = check_real("alpha", alpha, 0.0, 1.0), check_real("gamma", gamma, 0.0, 1.0)
    k = len(rewards)
    # a two-state table: option 0 leads from (0,) to (1,), where the others may start
    options = [Option("o", {(0,)}, {(0,): 0}, {(1,)})] + [
        Option(f"next {j}", {(1,)}, {(1,): 0}, set()) for j in range(len(nxt))]
    learner = SMDPQLearning(ExampleEnv(), options, Settings(alpha=alpha, gamma=gamma))
    learner.Q[(0,)][0] = q_so
    learner.Q[(1,)][1:] = nxt
    r_total = sum(gamma**j * r for j, r in enumerate(rewards))
    learner.update((0,), 0, r_total, k, (1,), terminated=False)
    expected = float(learner.Q[(0,)][0])
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"Q(s, o) becomes {expected:g}")
    best = max(nxt)

    def moved(target: float) -> float:
        return q_so + alpha * (target - q_so)

    mistakes = {
        "that is the target; move Q(s, o) only a step alpha towards it":
            r_total + gamma**k * best,
        "discount the rewards inside the option too: r_1 + gamma r_2 + ... + "
        "gamma^(k-1) r_k": moved(sum(rewards) + gamma**k * best),
        "the next state's value is k steps away: discount it by gamma^k, not gamma":
            moved(r_total + gamma * best),
        "the next state is reached after all k steps: gamma^k, not gamma^(k-1) or "
        "gamma^(k+1)": None,
        "use the max over the options that may start in s', not their mean":
            moved(r_total + gamma**k * float(np.mean(nxt))),
    }
    off_by_one = [moved(r_total + gamma**(k + d) * best) for d in (-1, 1)]
    hint = "Q(s, o) + alpha * (r_1 + gamma r_2 + ... + gamma^(k-1) r_k + gamma^k max Q(s', .) " \
           "- Q(s, o))"
    for text, wrong in mistakes.items():
        candidates = off_by_one if wrong is None else [wrong]
        if any(abs(value - w) <= 1e-6 for w in candidates):
            hint = text
            break
    return Verdict(name, False, f"got {value:g}, not the updated Q(s, o)", hint)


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


def _random_transitions(rng: np.random.Generator) -> tuple[list[Transition], int]:
    """A seeded random exploration: each variable changes with its own probability."""
    k = int(rng.integers(2, 6))
    rates = rng.uniform(0.0, 0.9, size=k).round(1)
    state, steps = tuple(int(v) for v in rng.integers(0, 3, size=k)), []
    for _ in range(int(rng.integers(5, 40))):
        nxt = tuple(int((v + 1) % 3) if rng.random() < p else v
                    for v, p in zip(state, rates, strict=True))
        steps.append(Transition(state, int(rng.integers(4)), 0.0, nxt, False))
        state = nxt
    return steps, k


def _order_by(counts: Sequence[float], *, reverse_ties: bool = False) -> list[int]:
    return sorted(range(len(counts)), key=lambda i: (-counts[i], -i if reverse_ties else i))


def check_variable_order_fn(order: Callable[[list, int], object], n_cases: int = 20,
                            seed: int = 0) -> Verdict:
    """Exercise: write ``order(transitions, n_variables)``, HEXQ's variable order.

    ``transitions`` are :class:`~fest.learning.hexq.Transition` (``state``, ``action``,
    ``reward``, ``next_state``, ``terminated``) of an exploration; the function returns
    the variable indices sorted by how many transitions change each one, most first, ties
    in index order. The reference is :func:`fest.learning.hexq.variable_order`, on
    ``n_cases`` seeded random explorations plus one where two variables tie and one without
    any change.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    runs = [_random_transitions(rng) for _ in range(n)]
    tie = [Transition((0, 0, 0), 0, 0.0, (1, 0, 1), False),
           Transition((1, 0, 1), 0, 0.0, (1, 1, 1), False)]
    runs += [(tie, 3), ([Transition((0, 1), 0, 0.0, (0, 1), True)], 2)]
    labels = [f"random exploration {i + 1}" for i in range(n)] + \
        ["two variables tie", "nothing changes"]
    cases = []
    for label, (steps, k) in zip(labels, runs, strict=True):
        counts = change_counts(steps, k)
        values = [len({t.state[i] for t in steps} | {t.next_state[i] for t in steps})
                  for i in range(k)]
        from_start = [sum(t.next_state[i] != steps[0].state[i] for t in steps) for i in range(k)]
        cases.append(Case(label, (list(steps), k), variable_order(steps, k), {
            "level 1 is the variable that changes most often: sort in decreasing order":
                sorted(range(k), key=lambda i: (counts[i], i)),
            "ties keep the variables' order: the lower index first":
                _order_by(counts, reverse_ties=True),
            "count the transitions that change a variable, not the values it takes":
                _order_by(values),
            "compare each next state with its own state, not with the first state":
                _order_by(from_start),
            "return variable indices, most often changing first: not the change counts":
                counts,
        }))
    return check_function(
        "variable order", order, cases,
        usage="call it as order(transitions, n_variables) and return a list of indices",
        read=_indices,
        what="HEXQ's order",
        otherwise="none of the usual slips explains it: count the changes of each variable "
                  "in three transitions by hand",
        passed=f"most often changing first, ties in index order, on {n + 2} explorations")


def _indices(out: object, case: Case) -> list[int]:
    if isinstance(out, (str, bytes)) or not hasattr(out, "__iter__") \
            or not all(is_int(i) for i in out):  # type: ignore[union-attr]
        raise ValueError(f"expected a list of variable indices, got {out!r}")
    return [int(i) for i in out]  # type: ignore[union-attr]


def _first_at_most(steps: Sequence[int], optimal: int) -> int | str:
    """The reference: 1-based index of the first count <= ``optimal``, else "None" (a
    string: a None mistake would mean "does not apply")."""
    hits = np.flatnonzero(np.asarray(steps) <= optimal)
    return int(hits[0]) + 1 if hits.size else "None"


def _episode(out: object, case: Case) -> int | str:
    if out is None:
        return "None"
    if not is_int(out):
        raise ValueError(f"expected a whole number or None, got {out!r}")
    return int(out)  # type: ignore[call-overload]


def check_first_optimal_episode_fn(first_optimal: Callable[[list, int], object],
                                   n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: write ``first_optimal(steps, optimal)``: the first episode (counted from 1)
    whose step count is at most ``optimal``, or None if none is.

    The check runs it on ``n_cases`` seeded random learning curves plus a curve that never
    gets there and one that is optimal from the first episode.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    curves = []
    for _ in range(n):
        optimal = int(rng.integers(5, 20))
        decay = rng.uniform(0.5, 0.9)
        noise = rng.integers(0, 4, size=int(rng.integers(5, 30)))
        curves.append(([int(optimal + 60 * decay ** e + d) for e, d in enumerate(noise)],
                       optimal))
    curves += [([40, 30, 20], 15), ([15, 40, 15], 15)]
    labels = [f"random curve {i + 1}" for i in range(n)] + ["a curve that never gets there",
                                                           "optimal from the start"]
    cases = []
    for label, (steps, optimal) in zip(labels, curves, strict=True):
        ref = _first_at_most(steps, optimal)
        hits = [e for e, s in enumerate(steps, start=1) if s <= optimal]
        cases.append(Case(label, (list(steps), optimal), ref, {
            "episodes are counted from 1, as in the thesis figures":
                ref - 1 if isinstance(ref, int) else None,
            "that episode is optimal, but an earlier one already was":
                hits[-1] if len(hits) > 1 else None,
            "at most the optimum: an episode with exactly the optimal count counts":
                _first_at_most(steps, optimal - 1),
            "return None when no episode gets there": -1 if ref == "None" else None,
        }))
    return check_function(
        "first optimal episode", first_optimal, cases,
        usage="call it as first_optimal(steps, optimal) and return an episode number or None",
        read=_episode, what="the first optimal episode",
        otherwise="none of the usual slips explains it: read the answer off a curve of four "
                  "episodes by hand",
        passed=f"the first episode with steps <= the optimum on {n + 2} curves")
