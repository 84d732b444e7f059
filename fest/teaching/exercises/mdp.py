"""Exercise checks of the MDP notebooks (01 and 02): rewards, Bellman backups, policies."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fest.checks import check_int
from fest.domains.taxi import LANDMARKS, TaxiEnv
from fest.models.dp import policy_evaluation
from fest.models.mdp import MDP
from fest.teaching.exercises.base import Case, Verdict, as_float, call, check_function

__all__ = ["check_bellman_backup", "check_expected_reward", "check_greedy_policy",
           "check_policy_value", "check_policy_value_fn", "check_taxi_valid_fn"]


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
    value = as_float(answer)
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
    for mdp in _random_mdps(check_int("n_cases", n_cases, minimum=1), seed):
        V = rng.normal(size=mdp.n_states).round(2)
        V[mdp.terminal] = 0.0
        Q = mdp.q_values(V)
        for s in range(mdp.n_states):
            out, failed = call(name, backup, (mdp, V.copy(), s),
                               "call it as backup(mdp, V, s) and return one number")
            if failed is not None:
                return failed
            value = as_float(out)
            if value is None:
                return Verdict(name, False, "your function must return a number",
                               "return max over actions of the expected one-step value")
            if abs(value - float(Q[:, s].max())) > 1e-6:
                return Verdict(name, False, f"state {s}: {value:.4f} is not max_a Q(s, a)",
                               _backup_hint(mdp, V, s, value))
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
                       "is worth less than another action",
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
    return Verdict(name, False, f"state {mdp.states[s]}: {v[s]:.4f} is not V^pi",
                   "V = r_pi + gamma P_pi V: solve it, or iterate it until it stops changing; "
                   "terminal states are 0")


def _solve_variant(mdp: MDP, policy: np.ndarray, mistake: str) -> np.ndarray | None:
    """V of ``policy`` computed with a usual ``mistake`` (None if the system is singular)."""
    states = np.arange(mdp.n_states)
    P, r = mdp.P[policy, states].copy(), mdp.r[policy, states].copy()
    gamma = 1.0 if mistake == "no gamma" else mdp.gamma
    if mistake == "unweighted":
        r = mdp.R[policy, states].sum(axis=1) if mdp.R.ndim == 3 else r
    if mistake == "transposed":
        P = P.T
    if mistake != "terminal":
        P[mdp.terminal], r[mdp.terminal] = 0.0, 0.0
    try:
        return np.linalg.solve(np.eye(mdp.n_states) - gamma * P, r)
    except np.linalg.LinAlgError:
        return None


_POLICY_HINTS = {
    "terminal": "terminal states have value 0: zero their rows of P_pi and r_pi before "
                "solving",
    "no gamma": "gamma is missing: V = r_pi + gamma P_pi V",
    "transposed": "P_pi is transposed: row s of P_pi holds the probabilities of the next "
                  "states of s",
    "unweighted": "r_pi(s) weights the rewards R[a, s, s'] by P[a, s, s']: use mdp.r",
}


def _vector(out: object, case: Case) -> np.ndarray:
    try:
        v = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"expected one number per state, got {type(out).__name__}") from None
    if v.shape != case.expected.shape:
        raise ValueError(f"expected {case.expected.size} values (one per state), got shape "
                         f"{v.shape}")
    return v


def check_policy_value_fn(evaluate: Callable[[MDP, np.ndarray], object], n_cases: int = 20,
                          seed: int = 0) -> Verdict:
    """Exercise: write ``evaluate(mdp, policy)``, the value ``V^pi`` of a fixed policy (2.1).

    ``policy[s]`` is the action index taken in state ``s``; terminal states have value 0.
    The reference is :func:`fest.models.dp.policy_evaluation`, on ``n_cases`` seeded random
    MDPs and policies (rewards that are not zero) plus the single-state MDP.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.

    Examples
    --------
    >>> def evaluate(mdp, policy):
    ...     states = np.arange(mdp.n_states)
    ...     P, r = mdp.P[policy, states].copy(), mdp.r[policy, states].copy()
    ...     P[mdp.terminal], r[mdp.terminal] = 0.0, 0.0
    ...     return np.linalg.solve(np.eye(mdp.n_states) - mdp.gamma * P, r)
    >>> check_policy_value_fn(evaluate)
    [correct] policy value: V^pi solves the Bellman equation (2.1) on 21 MDPs
    >>> check_policy_value_fn(lambda mdp, policy: np.zeros(mdp.n_states)).hint[:24]
    'V = r_pi + gamma P_pi V:'
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed + 2)
    mdps = [*_random_mdps(n, seed), MDP(P=[[[1.0]]], R=[[[2.0]]], gamma=0.5)]
    cases = []
    for i, mdp in enumerate(mdps):
        policy = rng.integers(mdp.n_actions, size=mdp.n_states)
        cases.append(Case(f"random MDP {i + 1}" if i < n else "a one-state MDP",
                          (mdp, policy.copy()), policy_evaluation(mdp, policy),
                          {hint: _solve_variant(mdp, policy, key)
                           for key, hint in _POLICY_HINTS.items()}))
    return check_function(
        "policy value", evaluate, cases,
        usage="call it as evaluate(mdp, policy) and return one value per state",
        read=_vector, same=lambda got, want: np.allclose(got, want, atol=1e-6),
        what="V^pi", otherwise="V = r_pi + gamma P_pi V: solve it, or iterate it until it "
                               "stops changing; terminal states are 0",
        passed=f"V^pi solves the Bellman equation (2.1) on {n + 1} MDPs",
        errors={np.linalg.LinAlgError: "the linear system is singular: is gamma missing "
                                       "(V = r_pi + gamma P_pi V)?"})


def check_taxi_valid_fn(is_valid: Callable[[tuple, str], object]) -> Verdict:
    """Exercise: write ``is_valid(state, destination)``: can the taxi state happen?

    ``state`` is ``(Dest, Pass, x, y)`` as value indices of ``make("taxi").variables``;
    ``destination`` is the instance's real destination (a landmark name). The reference is
    ``TaxiEnv(destination=...).valid_states()``, on all 500 combinations of each of the four
    destinations.

    Examples
    --------
    >>> from fest.domains.taxi import LANDMARKS
    >>> def is_valid(state, destination):
    ...     dest, passenger, x, y = state
    ...     d = "RGBY".index(destination)
    ...     if passenger == 4:  # T: riding
    ...         return dest == d
    ...     if passenger != dest:
    ...         return False
    ...     return passenger != d or LANDMARKS[destination] == (x + 1, y + 1)
    >>> check_taxi_valid_fn(is_valid)
    [correct] taxi valid states: the right 500 combinations for each of 4 destinations
    """
    names = list(LANDMARKS)
    cases = []
    for d in names:
        env = TaxiEnv(passenger=names[names.index(d) - 1], destination=d)
        combos = [tuple(int(i) for i in c) for c in np.ndindex(*(len(v) for v in env.variables))]
        valid = set(env.valid_states())
        dest = names.index(d)
        T = len(env.variables[1]) - 1
        delivered = {s for s in valid if s[1] != T and s[0] == s[1] == dest}
        cases.append(Case(f"destination {d}", (d, combos), [s in valid for s in combos], {
            "every combination is accepted: Dest is the current target, and most "
            "combinations cannot happen": [True] * len(combos),
            "the delivered state is missing: Pass = Dest = the destination, the taxi at it":
                [s in valid - delivered for s in combos],
            "the passenger waits only where Dest says, Pass = Dest; and while riding, Dest "
            "is the destination": [s in valid or s[1] == T for s in combos],
            "a passenger waiting at the destination is delivered already: only the taxi "
            "at it is valid": [s in valid or (s[0] == s[1] == dest) for s in combos],
        }))
    return check_function(
        "taxi valid states", lambda d, combos: [bool(is_valid(s, d)) for s in combos], cases,
        usage="call it as is_valid(state, destination) with state = (Dest, Pass, x, y) "
              "indices; return True or False",
        read=lambda out, case: out,         what="the set of valid states",
        otherwise="waiting: Pass = Dest = a landmark other than the destination; riding: Pass "
                  "= T and Dest = the destination; delivered: Pass = Dest = the destination "
                  "with the taxi at it",
        passed="the right 500 combinations for each of 4 destinations")
