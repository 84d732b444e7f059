"""Checks for the notebook exercises: a clear verdict and a hint, never a bare assert.

Every notebook ends with exercises; the cell after a student's answer calls one of the
``check_*`` functions below. A check computes the reference answer with the library (so it
never goes stale), compares, and returns a :class:`Verdict` that prints as one line (plus a
hint when wrong). Checks accept wrong answers of the wrong type gracefully: they say what was
expected instead of raising from deep inside.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fest.models.mdp import MDP

__all__ = [
    "Verdict",
    "check_bellman_backup",
    "check_boltzmann_probabilities",
    "check_bootstrap_ci",
    "check_conflation_share",
    "check_continuation_units",
    "check_decays_until_pruned",
    "check_est_stored_return",
    "check_expected_reward",
    "check_factored_count",
    "check_fest_size",
    "check_first_optimal_episode",
    "check_greedy_policy",
    "check_level1_exits",
    "check_loglog_slope",
    "check_mean_curve",
    "check_optimal_start_value",
    "check_parents",
    "check_policy_value",
    "check_probable_histories",
    "check_q_update",
    "check_replayed_state",
    "check_state_count",
    "check_state_diff",
    "check_tree_edges",
    "check_variable_order",
    "check_window_means",
]


@dataclass(frozen=True)
class Verdict:
    """Outcome of one exercise check.

    Attributes
    ----------
    exercise : str
        Short name of the exercise.
    passed : bool
    message : str
        What was found.
    hint : str
        A pointer for a wrong answer ("" when passed).

    Examples
    --------
    >>> Verdict("demo", True, "3 is right")
    [correct] demo: 3 is right
    >>> bool(Verdict("demo", False, "got 2, expected 3", "count again"))
    False
    """

    exercise: str
    passed: bool
    message: str
    hint: str = ""

    def __bool__(self) -> bool:
        return self.passed

    def __repr__(self) -> str:
        head = f"[{'correct' if self.passed else 'not yet'}] {self.exercise}: {self.message}"
        return head if self.passed or not self.hint else f"{head}\n  hint: {self.hint}"


def _random_mdps(n: int, seed: int) -> list[MDP]:
    """Small random MDPs (with one terminal state) on which functions are checked."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        S, A = int(rng.integers(2, 6)), int(rng.integers(1, 4))
        P = rng.dirichlet(np.ones(S), size=(A, S))
        R = rng.normal(size=(A, S, S)).round(2)
        out.append(MDP(P, R, gamma=float(rng.uniform(0.5, 0.95)), terminal=[S - 1]))
    return out


def _as_float(answer: object) -> float | None:
    try:
        value = float(answer)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def check_expected_reward(mdp: MDP, s: int, a: int, answer: object) -> Verdict:
    """Exercise: the expected immediate reward ``r(s, a) = sum_s' T(s, a, s') R^a_{ss'}``.

    Examples
    --------
    >>> m = MDP(P=[[[0.5, 0.5], [0.0, 1.0]]], R=[[[2.0, 4.0], [0.0, 0.0]]], gamma=0.9)
    >>> check_expected_reward(m, 0, 0, 3.0)
    [correct] expected reward: r(s0, a0) = 3
    """
    name = "expected reward"
    expected = float(mdp.r[a, s])
    value = _as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"r({mdp.states[s]}, {mdp.actions[a]}) = {expected:g}")
    hint = "weight each next state's reward by its transition probability and add them up"
    if mdp.R.ndim == 3 and abs(value - float(mdp.R[a, s].sum())) <= 1e-6:
        hint = "you added the rewards without weighting them by T(s, a, s')"
    return Verdict(name, False, f"got {value:g}, which is not r(s, a)", hint)


def check_bellman_backup(backup: Callable[[MDP, np.ndarray, int], float],
                         n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: write ``backup(mdp, V, s)``, one Bellman optimality backup of state ``s``.

    The reference is ``max_a sum_s' P[a, s, s'] (R[a, s, s'] + gamma V[s'])`` (Alg. 2, line 8
    with the max over actions), with 0 at terminal states. Common mistakes get their own hint.

    Examples
    --------
    >>> def backup(mdp, V, s):
    ...     if mdp.terminal[s]:
    ...         return 0.0
    ...     return max((mdp.P[a, s] * (mdp.R[a, s] + mdp.gamma * V)).sum()
    ...                for a in range(mdp.n_actions))
    >>> check_bellman_backup(backup)
    [correct] Bellman backup: matches max_a Q(s, a) on 20 random MDPs
    """
    name = "Bellman backup"
    rng = np.random.default_rng(seed + 1)
    for mdp in _random_mdps(n_cases, seed):
        V = rng.normal(size=mdp.n_states).round(2)
        V[mdp.terminal] = 0.0
        Q = mdp.q_values(V)
        for s in range(mdp.n_states):
            try:
                value = _as_float(backup(mdp, V.copy(), s))
            except NotImplementedError:
                raise
            except Exception as err:  # a student's bug: report it, don't crash the check
                return Verdict(name, False, f"your function raised {type(err).__name__}: {err}",
                               "call it as backup(mdp, V, s) and return one number")
            expected = float(Q[:, s].max())
            if value is None:
                return Verdict(name, False, "your function must return a number",
                               "return max over actions of the expected one-step value")
            if abs(value - expected) > 1e-6:
                return Verdict(name, False, f"state {s}: got {value:.4f}, expected "
                               f"{expected:.4f}", _backup_hint(mdp, V, s, value))
    return Verdict(name, True, f"matches max_a Q(s, a) on {n_cases} random MDPs")


def _backup_hint(mdp: MDP, V: np.ndarray, s: int, value: float) -> str:
    if mdp.terminal[s]:
        return "a terminal state has value 0: nothing more is collected there"
    mistakes = {
        "you took the min over actions, not the max": (mdp.r + mdp.gamma * mdp.P @ V).min(0)[s],
        "gamma is missing: discount the next state's value":
            (mdp.r + mdp.P @ V).max(0)[s],
        "the immediate reward is missing": (mdp.gamma * mdp.P @ V).max(0)[s],
        "you averaged over actions instead of taking the max":
            (mdp.r + mdp.gamma * mdp.P @ V).mean(0)[s],
    }
    for hint, wrong in mistakes.items():
        if abs(value - float(wrong)) <= 1e-6:
            return hint
    return "Q(s, a) = sum over s' of T(s, a, s') * (R + gamma * V(s')); take the max over a"


def check_greedy_policy(mdp: MDP, V: np.ndarray, policy: object) -> Verdict:
    """Exercise: the greedy policy of values ``V`` (Alg. 2 lines 12-14); any maximiser is right.

    Examples
    --------
    >>> m = MDP(P=[[[1.0, 0.0], [0.0, 1.0]], [[0.0, 1.0], [0.0, 1.0]]],
    ...         R=[[0.0, 0.0], [1.0, 0.0]], gamma=0.9, terminal=[1])
    >>> check_greedy_policy(m, np.zeros(2), [1, 0])
    [correct] greedy policy: every action attains the max of Q(s, .)
    """
    name = "greedy policy"
    try:
        pi = np.asarray(policy, dtype=int).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one action index per state, got {policy!r}")
    if pi.shape != (mdp.n_states,) or np.any((pi < 0) | (pi >= mdp.n_actions)):
        return Verdict(name, False, f"expected {mdp.n_states} action indices in "
                       f"0..{mdp.n_actions - 1}, got {pi.tolist()}")
    Q = mdp.q_values(np.asarray(V, dtype=float))
    states = np.arange(mdp.n_states)
    wrong = np.flatnonzero((Q[pi, states] < Q.max(axis=0) - 1e-9) & ~mdp.terminal)
    if wrong.size:
        s = int(wrong[0])
        return Verdict(name, False, f"in state {mdp.states[s]} action {mdp.actions[pi[s]]} "
                       f"is worth {Q[pi[s], s]:.4f} < best {Q[:, s].max():.4f}",
                       "pick argmax_a of Q(s, a), computed from V with one backup")
    return Verdict(name, True, "every action attains the max of Q(s, .)")


def check_policy_value(mdp: MDP, policy: np.ndarray, values: object) -> Verdict:
    """Exercise: the value of a fixed policy (Bellman equation 2.1), e.g. by a linear solve.

    Examples
    --------
    >>> m = MDP(P=[[[0.5, 0.5], [0.0, 1.0]]], R=[[1.0, 0.0]], gamma=1.0, terminal=[1])
    >>> check_policy_value(m, np.array([0, 0]), [2.0, 0.0])
    [correct] policy value: V^pi solves the Bellman equation (2.1)
    """
    from fest.models.dp import policy_evaluation

    name = "policy value"
    expected = policy_evaluation(mdp, np.asarray(policy))
    try:
        v = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one number per state, got {values!r}")
    if v.shape != expected.shape:
        return Verdict(name, False, f"expected {expected.size} values, got {v.size}")
    if np.allclose(v, expected, atol=1e-4):
        return Verdict(name, True, "V^pi solves the Bellman equation (2.1)")
    s = int(np.argmax(np.abs(v - expected)))
    return Verdict(name, False, f"state {mdp.states[s]}: got {v[s]:.4f}, expected "
                   f"{expected[s]:.4f}", "V = r_pi + gamma P_pi V: solve it, or iterate it "
                   "until it stops changing; terminal states are 0")


def check_state_count(env, answer: object) -> Verdict:
    """Exercise: how many valid states a domain has (what ``env.to_mdp()`` enumerates).

    Examples
    --------
    >>> import fest
    >>> check_state_count(fest.make("room"), 73)
    [correct] state count: room has 73 valid states
    """
    name = "state count"
    expected = len(env.valid_states())
    product = 1
    for var in env.variables:
        product *= len(var)
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"{env.name} has {expected} valid states")
    hint = "count env.valid_states(), or reason which value combinations cannot happen"
    if answer == product:
        hint = (f"{product} is the product of the variables' sizes; some combinations are "
                "invalid (read the domain's docstring)")
    return Verdict(name, False, f"{answer} is not the number of valid states", hint)


# -- Factored-EST notebooks (05-07) -----------------------------------------------------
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
    from fest.structures.history import state_diff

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
    from fest.structures.history import apply_diff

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
    from fest.structures.history import history_diff

    name = "factored count"
    k = len(history.states[0])
    changes = sum(len(diff) for _, diff, _ in history_diff(history).steps)
    expected = k + 2 * changes
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"{k} + 2 * {changes} changes = {expected}")
    hint = "the initial state's values, then (variable, value) for every change"
    if answer == k * len(history.states):
        hint = "that is the flat count: every state stores all its values"
    elif answer == k + changes:
        hint = "a change stores two things: which variable, and its new value"
    return Verdict(name, False, f"{answer} is not the factored count", hint)


def check_tree_edges(states, answer: object) -> Verdict:
    """Exercise: edges of the decision tree of initial states holding ``states`` (Sec. 3.1).

    Examples
    --------
    >>> check_tree_edges([(0, 1), (0, 2)], 3)
    [correct] tree edges: 3 edges for 2 states
    """
    from fest.structures.initial_tree import InitialStateTree

    name = "tree edges"
    states = [tuple(s) for s in states]
    tree = InitialStateTree(len(states[0]))
    for s in states:
        tree.insert(s, R=0.0, alpha=1.0)
    expected = tree.n_edges
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"{expected} edges for {len(tree)} states")
    hint = "walk each state from the root: only the first value where it leaves the tree " \
        "and the values after it need new edges"
    if answer == len(set(states)) * len(states[0]):
        hint = "a shared prefix is stored once: states with the same first values share edges"
    return Verdict(name, False, f"{answer} is not the number of edges", hint)


def check_decays_until_pruned(xi_decay: float, threshold: float, answer: object) -> Verdict:
    """Exercise: after how many updates a leaf inserted once (xi = 1) is pruned (Alg. 15).

    Raises
    ------
    InvalidSettingsError
        If ``xi_decay`` is not in (0, 1) or ``threshold`` not > 0 (it would never be pruned).

    Examples
    --------
    >>> check_decays_until_pruned(0.5, 0.2, 3)
    [correct] decays until pruned: a value of 1 falls below 0.2 at update 3
    """
    from fest.errors import InvalidSettingsError
    from fest.structures.initial_tree import InitialStateTree

    name = "decays until pruned"
    if not 0.0 < xi_decay < 1.0 or not threshold > 0.0:
        raise InvalidSettingsError(f"need xi_decay in (0, 1) and threshold > 0, got "
                                   f"{xi_decay!r} and {threshold!r}")
    tree = InitialStateTree(1)
    tree.insert((0,), R=0.0, alpha=1.0)
    expected = 0
    while len(tree):
        expected += 1
        tree.decay(xi_decay, threshold)
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"a value of 1 falls below {threshold:g} at update {expected}")
    hint = "the smallest n with xi_decay ** n < threshold"
    if abs(answer - expected) == 1:
        hint = "off by one: a leaf is pruned when xi < threshold right after a decay"
    return Verdict(name, False, f"{answer} is not the number of updates", hint)


def check_fest_size(history, answer: object, mode: str = "thesis") -> Verdict:
    """Exercise: the size (DESIGN.md units) of a Factored-EST holding one history.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> check_fest_size(History([(0, 0), (1, 0), (1, 1)], [0, 1], [0.0, 0.0]), 17)
    [correct] F-EST size: 17 units (edges 6, tree_edges 4, leaves 2, graph_nodes 2, entries 3)
    """
    from fest.settings import Settings
    from fest.structures.est import ExtendedSequenceTree
    from fest.structures.factored_est import FactoredEST

    name = "F-EST size"
    f = FactoredEST(Settings(), mode=mode)
    f.add_history(history)
    parts = f.size(detail=True)
    expected = sum(parts.values())
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == expected:
        shown = ", ".join(f"{k} {v}" for k, v in parts.items() if v)
        return Verdict(name, True, f"{expected} units ({shown})")
    est = ExtendedSequenceTree(Settings())
    est.add_history(history)
    hint = "edge 3, decision-tree edge 2, leaf 2, graph node 2, graph link 1, entry 3"
    if answer == est.size():
        hint = "that is the EST size; F-EST stores differences, not whole states"
    return Verdict(name, False, f"{answer} units is not the size", hint)


def check_conflation_share(structure, answer: object) -> Verdict:
    """Exercise: the share of graph entries that stand for two or more concrete state paths.

    Examples
    --------
    >>> from fest.structures.factored_est import FactoredEST
    >>> from fest.structures.history import History
    >>> from fest.settings import Settings
    >>> f = FactoredEST(Settings())
    >>> f.add_history(History([(0, 0), (1, 0), (1, 1), (0, 0)], [0, 0, 0], [0.0] * 3))
    >>> check_conflation_share(f, 0)
    [correct] conflation share: 0 of the graph entries
    """
    from fest.structures.factored_est import conflation_share

    name = "conflation share"
    expected = conflation_share(structure)
    value = _as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number in [0, 1], got {answer!r}")
    if abs(value - expected) <= 1e-9:
        return Verdict(name, True, f"{expected:.3g} of the graph entries")
    hint = "count graph entries (not leaves) that answer for two or more state paths, " \
        "divide by all graph entries"
    if 1.0 < value <= 100.0 and abs(value / 100.0 - expected) <= 1e-9:
        hint = "give a share in [0, 1], not a percentage"
    return Verdict(name, False, f"got {value:g}, not the share", hint)


# --- Q-learning, action selection, probable histories, EST (notebooks 03 and 04) ----------

def check_q_update(q_sa: float, reward: float, next_values: object, alpha: float,
                   gamma: float, answer: object, terminated: bool = False) -> Verdict:
    """Exercise: one Q-learning update by hand (Alg. 3 line 8).

    ``Q(s,a) <- (1 - alpha) Q(s,a) + alpha (r + gamma max_a' Q(s',a'))``, with no bootstrap
    when ``s'`` is terminal. The reference is :class:`fest.learning.qlearning.QLearning` with
    lambda 0, run on a table holding these values.

    Examples
    --------
    >>> check_q_update(0.0, 1.0, [0.5, 2.0], alpha=0.5, gamma=0.5, answer=1.0)
    [correct] Q-learning update: Q(s, a) becomes 1
    """
    from fest.learning.qlearning import QLearning
    from fest.settings import Settings

    name = "Q-learning update"
    nxt = np.asarray(next_values, dtype=float).ravel()
    learner = QLearning(max(nxt.size, 1), Settings(alpha=alpha, gamma=gamma, lambda_=0.0))
    s, s_next = (0,), (1,)
    learner.Q[s][0] = q_sa
    learner.Q[s_next][:] = nxt
    learner.update(s, 0, reward, s_next, terminated)
    expected = float(learner.Q[s][0])
    value = _as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"Q(s, a) becomes {expected:g}")
    target = reward + (0.0 if terminated else gamma * float(nxt.max()))
    mistakes = {
        "that is the target r + gamma max Q(s', .); move Q(s, a) only a step alpha towards it":
            target,
        "gamma is missing: discount the value of the next state":
            q_sa + alpha * (reward + (0.0 if terminated else float(nxt.max())) - q_sa),
        "use the max over the next state's actions, not their mean":
            q_sa + alpha * (reward + (0.0 if terminated else gamma * float(nxt.mean())) - q_sa),
        "s' is terminal: there is nothing to bootstrap from, the target is r alone":
            q_sa + alpha * (reward + gamma * float(nxt.max()) - q_sa),
    }
    hint = "Q(s,a) + alpha * (r + gamma * max Q(s', .) - Q(s,a))"
    for text, wrong in mistakes.items():
        if abs(value - wrong) <= 1e-6:
            hint = text
            break
    return Verdict(name, False, f"got {value:g}, not the updated Q(s, a)", hint)


def check_boltzmann_probabilities(q_values: object, temperature: float,
                                  answer: object) -> Verdict:
    """Exercise: the Boltzmann (softmax) probabilities of one Q row (Eq. 2.6).

    The reference is :func:`fest.learning.policies.boltzmann_probabilities`.

    Examples
    --------
    >>> check_boltzmann_probabilities([0.0, np.log(3.0)], 1.0, [0.25, 0.75])
    [correct] Boltzmann probabilities: p(a) = exp(Q/tau) / sum exp(Q/tau) (tau = 1)
    """
    from fest.learning.policies import boltzmann_probabilities

    name = "Boltzmann probabilities"
    q = np.asarray(q_values, dtype=float).ravel()
    expected = boltzmann_probabilities(q, temperature)
    try:
        p = np.asarray(answer, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one probability per action, got {answer!r}")
    if p.shape != expected.shape:
        return Verdict(name, False, f"expected {expected.size} probabilities, got {p.size}")
    if np.allclose(p, expected, atol=1e-6):
        return Verdict(name, True,
                       f"p(a) = exp(Q/tau) / sum exp(Q/tau) (tau = {temperature:g})")
    hint = "p(a) = exp(Q(s,a)/tau) / sum_b exp(Q(s,b)/tau)"
    if not np.isclose(p.sum(), 1.0, atol=1e-6):
        hint = "probabilities must add up to 1: divide by the sum over all actions"
    elif np.allclose(p, boltzmann_probabilities(q, 1.0), atol=1e-6):
        hint = "divide the values by the temperature tau before exponentiating"
    elif np.allclose(p, boltzmann_probabilities(q, 1.0 / temperature), atol=1e-6):
        hint = "divide by tau, do not multiply"
    return Verdict(name, False, f"got {np.round(p, 4).tolist()}, expected other values", hint)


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
    from fest.structures.history import probable_histories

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
    from fest.structures.est import ExtendedSequenceTree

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
    value = _as_float(answer)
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


def check_optimal_start_value(env, answer: object) -> Verdict:
    """Exercise: the optimal expected return from the start of a (small) domain.

    The reference is value iteration (Alg. 2) on ``env.to_mdp()``, averaged over
    ``env.initial_distribution()``.

    Examples
    --------
    >>> import fest
    >>> from fest.models.dp import value_iteration
    >>> env = fest.make("example")
    >>> V = value_iteration(env.to_mdp()).values
    >>> check_optimal_start_value(env, V[env.state_index(env.reset(seed=0)[0])])
    [correct] optimal start value: 0.9536
    """
    from fest.models.dp import value_iteration

    name = "optimal start value"
    V = value_iteration(env.to_mdp(), theta=1e-10).values
    expected = float(sum(p * V[env.state_index(obs)] for obs, p in env.initial_distribution()))
    value = _as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-4:
        return Verdict(name, True, f"{expected:.4f}")
    return Verdict(name, False, f"got {value:.4f}, not V* of the start",
                   "solve env.to_mdp() with fest.models.dp.value_iteration and read V at the start "
                   "state (weight by env.initial_distribution() if the start is random)")


def check_parents(fmdp, action: str, variable: str, answer: object) -> Verdict:
    """Exercise: the parents of ``variable`` in the DBN of ``action`` (the variables its CPT tests).

    Examples
    --------
    >>> import fest
    >>> coffee = fest.make("coffee").fmdp
    >>> check_parents(coffee, "DeliverCoffee", "HOC", {"HOC", "HRC", "L"})
    [correct] DBN parents: HOC' depends on ['HOC', 'HRC', 'L'] under DeliverCoffee
    """
    name = "DBN parents"
    expected = set(fmdp.dbns[fmdp.actions.index(action)].parents(variable))
    try:
        given = {str(v) for v in answer}  # type: ignore[union-attr]
    except TypeError:
        return Verdict(name, False, f"expected a set of variable names, got {answer!r}")
    if given == expected:
        return Verdict(name, True, f"{variable}' depends on {sorted(expected)} under {action}")
    hint = ("a variable without a CPT persists: its only parent is itself"
            if variable not in fmdp.dbns[fmdp.actions.index(action)].cpts
            else "list every variable tested anywhere in the CPT tree of this variable")
    return Verdict(name, False, f"{sorted(given)} is not the parent set", hint)


# -- Chapter 4 reproduction notebook (09) ------------------------------------------------------
def _curve_rows(results, reading: str, domain: str, method: str):
    return results[(results["reading"] == reading) & (results["domain"] == domain)
                   & (results["method"] == method)]


def check_mean_curve(results, reading: str, domain: str, method: str, metric: str,
                     answer: object) -> Verdict:
    """Exercise: the mean of ``metric`` over runs, per episode, of one curve of the results.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"reading": "w", "domain": "taxi", "method": "q", "run": [0, 0, 1, 1],
    ...                   "episode": [1, 2, 1, 2], "steps": [90, 20, 70, 30]})
    >>> check_mean_curve(t, "w", "taxi", "q", "steps", [80, 25])
    [correct] mean curve: Q-learning's steps on taxi, averaged over 2 runs for each of 2 episodes
    """
    name = "mean curve"
    rows = _curve_rows(results, reading, domain, method)
    expected = rows.groupby("episode")[metric].mean().to_numpy(dtype=float)
    try:
        got = np.asarray(answer, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one number per episode, got {answer!r}")
    if got.shape != expected.shape:
        hint = ("average over runs for each episode (groupby episode), not over episodes"
                if got.size in (1, rows["run"].nunique()) else "one value per episode")
        return Verdict(name, False, f"expected {expected.size} values, got {got.size}", hint)
    if np.allclose(got, expected, rtol=1e-9, atol=1e-9):
        from fest.teaching.figures import METHOD_LABELS

        return Verdict(name, True, f"{METHOD_LABELS.get(method, method)}'s {metric} "
                       f"on {domain}, averaged over {rows['run'].nunique()} runs for each of "
                       f"{expected.size} episodes")
    mixed = results[(results["domain"] == domain) & (results["method"] == method)]
    hint = "select the rows of this reading, domain and method, then average per episode"
    if np.allclose(got, mixed.groupby("episode")[metric].mean().to_numpy(dtype=float)):
        hint = "these are averaged over both readings: select one reading first"
    e = int(np.argmax(np.abs(got - expected)))
    return Verdict(name, False, f"episode {e + 1}: got {got[e]:.4g}, expected "
                   f"{expected[e]:.4g}", hint)


def check_bootstrap_ci(values: object, answer: object) -> Verdict:
    """Exercise: a 95% percentile bootstrap interval of the mean of ``values`` (one per run).

    The reference resamples 20,000 times; an answer within a fifth of a standard error of
    it (at either end) is right, whatever its random draws were.

    Examples
    --------
    >>> check_bootstrap_ci([1.0, 1.0, 1.0], (1.0, 1.0))
    [correct] bootstrap CI: [1, 1] matches the 95% percentile bootstrap of the mean
    """
    from fest.teaching.figures import bootstrap_band

    name = "bootstrap CI"
    x = np.asarray(values, dtype=float).ravel()
    try:
        low, high = (float(v) for v in answer)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected a pair (low, high), got {answer!r}")
    _, ref_low, ref_high = bootstrap_band(x[:, None], np.random.default_rng(0), n_boot=20_000)
    se = x.std() / np.sqrt(len(x))
    tolerance = 0.2 * se + 1e-9 * (1 + np.abs(x).max())
    if abs(low - ref_low[0]) <= tolerance and abs(high - ref_high[0]) <= tolerance:
        return Verdict(name, True, f"[{low:.4g}, {high:.4g}] matches the 95% percentile "
                       "bootstrap of the mean")
    hint = ("resample the runs with replacement (as many as there are), take each resample's "
            "mean, then the 2.5 and 97.5 percentiles of those means")
    if high - low > 2 * (ref_high[0] - ref_low[0]):
        hint = ("this is about as wide as the spread of the runs themselves: the band is of "
                "their *mean*, so take the percentiles of resampled means")
    elif high - low < 0.9 * (ref_high[0] - ref_low[0]):
        hint = "too narrow: a 95% interval uses the 2.5 and 97.5 percentiles"
    return Verdict(name, False, f"got [{low:.4g}, {high:.4g}], expected about "
                   f"[{ref_low[0]:.4g}, {ref_high[0]:.4g}]", hint)


def check_window_means(results, reading: str, domain: str, method: str, metric: str,
                       first: int, last: int, answer: object) -> Verdict:
    """Exercise: each run's mean of ``metric`` over episodes ``first..last`` (inclusive).

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"reading": "w", "domain": "taxi", "method": "q", "run": [0, 0, 1, 1],
    ...                   "episode": [1, 2, 1, 2], "steps": [90, 20, 70, 30]})
    >>> check_window_means(t, "w", "taxi", "q", "steps", 2, 2, [20, 30])
    [correct] window means: one mean per run (2 runs) over episodes 2-2
    """
    from fest.commands.reproduce import per_run_mean

    name = "window means"
    expected = per_run_mean(results, reading, domain, method, metric, first, last)
    if expected is None:
        return Verdict(name, False, f"no episodes {first}-{last} for {reading}/{domain}/{method}")
    try:
        got = np.asarray(answer, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one number per run, got {answer!r}")
    if got.shape == expected.shape and np.allclose(got, expected, rtol=1e-9, atol=1e-9):
        return Verdict(name, True, f"one mean per run ({got.size} runs) over episodes "
                       f"{first}-{last}")
    hint = "group by run and average the episodes first..last (both included)"
    if got.shape == expected.shape:
        rows = _curve_rows(results, reading, domain, method)
        off = rows[(rows["episode"] >= first) & (rows["episode"] < last)]
        if len(off) and np.allclose(got, off.groupby("run")[metric].mean().to_numpy(float)):
            hint = f"episode {last} is part of the window: include it"
    return Verdict(name, False, f"got {got.size} values that differ from the per-run means",
                   hint)


def check_loglog_slope(x: object, y: object, answer: object) -> Verdict:
    """Exercise: the slope of the least-squares line through ``(log x, log y)`` (notebook 10).

    A power law ``y = c x**b`` is a straight line of slope ``b`` on log-log axes; the
    reference is ``numpy.polyfit(log x, log y, 1)`` (any base of logarithm gives the same
    slope).

    Examples
    --------
    >>> check_loglog_slope([1, 10, 100], [3, 30, 300], 1.0)
    [correct] log-log slope: 1 (y grows like x^1.00)
    >>> check_loglog_slope([1, 10, 100], [3, 30, 300], 3.0).hint
    'that is the slope on linear axes: fit the logarithms of x and y'
    """
    name = "log-log slope"
    try:
        xs = np.asarray(x, dtype=float).ravel()
        ys = np.asarray(y, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, "x and y must be sequences of numbers")
    if xs.size != ys.size or xs.size < 2 or np.unique(xs).size < 2:
        return Verdict(name, False, f"need x and y of equal length with at least two different "
                       f"x, got {xs.size} x and {ys.size} y values")
    if min(xs.min(), ys.min()) <= 0:
        return Verdict(name, False, "logarithms need positive x and y: leave out k = 0 (and "
                       "any zero)")
    if isinstance(answer, bool) or not isinstance(answer, (int, float, np.integer, np.floating)):
        return Verdict(name, False, f"expected a number, got {answer!r}")
    got = float(answer)
    slope = float(np.polyfit(np.log(xs), np.log(ys), 1)[0])
    if np.isclose(got, slope, rtol=1e-6, atol=1e-9):
        return Verdict(name, True, f"{got:.3g} (y grows like x^{slope:.2f})")
    hint = "fit a line to (log x, log y) with numpy.polyfit(..., 1); the slope is its first " \
        "coefficient"
    ends = float(np.log(ys[-1] / ys[0]) / np.log(xs[-1] / xs[0]))
    if np.isclose(got, float(np.polyfit(xs, ys, 1)[0]), rtol=1e-6):
        hint = "that is the slope on linear axes: fit the logarithms of x and y"
    elif slope != 0 and np.isclose(got, 1 / slope, rtol=1e-6):
        hint = "x and y are swapped: y is the fitted function of x"
    elif np.isclose(got, ends, rtol=1e-6):
        hint = "that is the slope between the two end points: fit all the points by least " \
            "squares"
    return Verdict(name, False, f"{got:.4g} is not the fitted slope", hint)


def check_continuation_units(env, answer: object) -> Verdict:
    """Exercise: the units of one continuation tuple ``<s, xi, R>`` of the flat EST in ``env``.

    DESIGN.md: a tuple costs k + 2 units, k the number of state variables (the whole state,
    distractors included, then xi and R).

    Examples
    --------
    >>> import fest
    >>> check_continuation_units(fest.make("distractors", base="taxi", k=3), 9)
    [correct] continuation units: 9 = 7 state values + xi + R
    """
    name = "continuation units"
    n = len(env.variables)
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number, got {answer!r}")
    if answer == n + 2:
        return Verdict(name, True, f"{answer} = {n} state values + xi + R")
    hint = "a tuple stores the whole state, one unit per variable, then xi and R"
    base = getattr(env, "base_env", None)
    if answer == n:
        hint = "a tuple also stores its eligibility xi and its return R"
    elif base is not None and answer == len(base.variables) + 2:
        hint = "the distractors are part of the state: the flat EST stores every one of them"
    elif base is not None and answer == n - len(base.variables) + 2:
        hint = "the base variables (taxi's Dest, Pass, x, y) are stored too"
    return Verdict(name, False, f"{answer} is not the size of one tuple", hint)


# -- HEXQ notebook (08) ------------------------------------------------------------------------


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
    from fest.learning.hexq import change_counts, variable_order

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
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        return Verdict(name, False, f"expected a whole number or None, got {answer!r}")
    if answer == expected:
        return Verdict(name, True, f"{expected}")
    hint = "the first episode whose steps are <= the optimal count"
    if answer == expected - 1:
        hint = "episodes are counted from 1, as in the thesis figures"
    elif hits.size > 1 and answer in hits + 1:
        hint = "that episode is optimal, but an earlier one already was"
    return Verdict(name, False, f"{answer} is not the first optimal episode", hint)
