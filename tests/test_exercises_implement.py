"""The implement-it exercise checks: a right function passes whatever its shape, each usual
mistake fails with its own hint, and no not-yet verdict shows the expected answer.

The right functions are written here from the algorithms' definitions (Alg. 3, 8, 9, 11, 14,
HEXQ's order), not with the library functions that the checks compare against.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from fest.errors import InvalidSettingsError
from fest.teaching import exercises as ex

SHAPE = re.compile(r"^on .+ your function gives a result, which is not [^\[\]{}=]*$")


def not_yet(verdict: ex.Verdict, hint: str) -> None:
    """``verdict`` failed with ``hint`` in its hint, and its message shows no value."""
    assert not verdict, verdict
    assert hint in verdict.hint, verdict
    assert "expected" not in verdict.message or "expected a" in verdict.message, verdict


def generic(verdict: ex.Verdict) -> None:
    """A wrong result (not a type error) is named by its case only, never by a value."""
    assert not verdict
    assert SHAPE.match(verdict.message), verdict


# --- 03: the Q-learning loop -------------------------------------------------------------

def q_loop(Q, transitions, alpha, gamma, *, terminal=True, sarsa=False, sequential=True,
           use_alpha=True, use_gamma=True):
    table, start = Q.copy(), Q.copy()
    for i, (s, a, r, s2, done) in enumerate(transitions):
        read = table if sequential else start
        if sarsa:
            nxt = transitions[i + 1][1] if i + 1 < len(transitions) else a
            boot = read[s2, nxt]
        else:
            boot = read[s2].max()
        target = r if done and terminal else r + (gamma if use_gamma else 1.0) * boot
        table[s, a] = target if not use_alpha else read[s, a] + alpha * (target - read[s, a])
    return table


def q_loop_in_place(Q, transitions, alpha, gamma):
    for s, a, r, s2, done in transitions:
        Q[s][a] = (1 - alpha) * Q[s][a] + alpha * (r + (0 if done else gamma * max(Q[s2])))
    return Q.tolist()  # another container, the same numbers


@pytest.mark.parametrize("options,hint", [
    ({"terminal": False}, "terminal next state"),
    ({"sarsa": True}, "SARSA"),
    ({"sequential": False}, "one after another"),
    ({"use_alpha": False}, "alpha is missing"),
    ({"use_gamma": False}, "gamma is missing"),
])
def test_q_learning_loop_mistakes(options, hint):
    verdict = ex.check_q_learning_loop(lambda *args: q_loop(*args, **options))
    not_yet(verdict, hint)
    generic(verdict)


def test_q_learning_loop_right_and_degenerate():
    assert ex.check_q_learning_loop(q_loop)
    assert ex.check_q_learning_loop(q_loop_in_place)
    not_yet(ex.check_q_learning_loop(lambda Q, t, a, g: Q), "did not change")
    not_yet(ex.check_q_learning_loop(lambda Q, t, a, g: np.zeros_like(Q)), "all zeros")
    generic(ex.check_q_learning_loop(lambda Q, t, a, g: np.full_like(Q, 1.5)))
    assert "transposed" in ex.check_q_learning_loop(lambda *args: q_loop(*args).T).message
    assert "returned None" in ex.check_q_learning_loop(lambda *args: None).message

    def wrong_axis(Q, transitions, alpha, gamma):
        for s, a, r, s2, done in transitions:
            Q[s, a] += alpha * (r + (0 if done else gamma * Q.max(axis=0)[s2]) - Q[s, a])
        return Q
    not_yet(ex.check_q_learning_loop(wrong_axis), "wrong axis")


# --- 04: probable histories (Alg. 11) ----------------------------------------------------

def probable(history, gamma, *, strict=True):
    S, A, r = history.states, history.actions, history.rewards
    best, R = {}, {}
    for i in reversed(range(len(A))):
        tail = [] if i == len(A) - 1 else best[S[i + 1]]
        value = r[i] + (0.0 if i == len(A) - 1 else gamma * R[S[i + 1]])
        if S[i] not in R or value > R[S[i]] or (not strict and value == R[S[i]]):
            best[S[i]], R[S[i]] = [A[i], *tail], value
    return best


def test_probable_histories_fn():
    assert ex.check_probable_histories_fn(probable)
    first = ex.check_probable_histories_fn(
        lambda h, g: {s: h.actions[h.states.index(s):] for s in h.states[:-1]})
    not_yet(first, "first visit")
    generic(first)
    not_yet(ex.check_probable_histories_fn(
        lambda h, g: {s: p[:-1] for s, p in probable(h, g).items()}), "last step is missing")
    not_yet(ex.check_probable_histories_fn(
        lambda h, g: {s: p[1:] for s, p in probable(h, g).items()}), "off by one")
    not_yet(ex.check_probable_histories_fn(lambda h, g: probable(h, 1.0)), "discounted")
    not_yet(ex.check_probable_histories_fn(lambda h, g: probable(h, g, strict=False)),
            "strictly higher")
    not_yet(ex.check_probable_histories_fn(lambda h, g: {}), "empty")
    assert "expected a dict" in ex.check_probable_histories_fn(lambda h, g: 0).message


# --- 05: history diff (Alg. 8) -----------------------------------------------------------

def diff_history(history):
    S = history.states
    return [{(b, S[i + 1][b]) for b in range(len(S[0])) if S[i + 1][b] != S[i][b]}
            for i in range(len(S) - 1)]


def test_history_diff_fn():
    assert ex.check_history_diff_fn(diff_history)
    whole = ex.check_history_diff_fn(lambda h: [list(enumerate(s)) for s in h.states[1:]])
    not_yet(whole, "only the variables whose value changed")
    generic(whole)
    not_yet(ex.check_history_diff_fn(lambda h: [
        [(b, v) for b, v in enumerate(s) if v != h.states[0][b]] for s in h.states[1:]]),
        "not with the initial state")
    not_yet(ex.check_history_diff_fn(lambda h: [
        [(b, h.states[i][b]) for b, _ in d] for i, d in enumerate(diff_history(h))]),
        "not the old ones")
    def late(h):
        d = diff_history(h)
        return [[], *d[:-1]] if d else []
    not_yet(ex.check_history_diff_fn(late), "off by one")
    assert "one per action" in ex.check_history_diff_fn(lambda h: diff_history(h)[1:]).message
    assert "one per action" in ex.check_history_diff_fn(lambda h: []).message


# --- 06: ADD-STATE-DIFF (Alg. 9) ---------------------------------------------------------

def add_state_diff(graph, S, *, last_link=True, reverse=False, replace=False, empty=True):
    graph = {k: set(v) for k, v in graph.items()}  # a new dict: also right
    if not S and empty:
        graph.setdefault((), set())
    for i, pair in enumerate(S):
        graph.setdefault(pair, set())
        if i + 1 < len(S) - (0 if last_link else 1):
            graph.setdefault(S[i + 1], set())
            if reverse:
                graph[S[i + 1]].add(pair)
            elif replace:
                graph[pair] = {S[i + 1]}
            else:
                graph[pair].add(S[i + 1])
    return graph


@pytest.mark.parametrize("options,hint", [
    ({"last_link": False}, "last pair"),
    ({"reverse": True}, "wrong way"),
    ({"replace": True}, "keeps the links"),
    ({"empty": False}, "own node"),
])
def test_add_state_diff_mistakes(options, hint):
    verdict = ex.check_add_state_diff(lambda g, S: add_state_diff(g, S, **options))
    not_yet(verdict, hint)
    generic(verdict)


def test_add_state_diff_right_and_degenerate():
    assert ex.check_add_state_diff(add_state_diff)
    not_yet(ex.check_add_state_diff(lambda g, S: g), "did not change")
    generic(ex.check_add_state_diff(lambda g, S: {}))
    assert "expected the graph" in ex.check_add_state_diff(lambda g, S: None).message


# --- 07: factored epsilon-greedy (Alg. 14) and the decay count ---------------------------

def policy(state, structure, q_values, epsilon, rng, *, meta=True, explore=True,
           ties=True, all_candidates=True):
    values = [float(v) for v in q_values]
    choices = structure.actions_at(state) if meta else []
    if choices:
        values.append(choices[0][1])
    if explore and rng.random() < epsilon:
        k = int(rng.integers(len(values) if all_candidates else len(q_values)))
    else:
        best = [i for i, v in enumerate(values) if v == max(values)]
        k = best[int(rng.integers(len(best)))] if ties else best[0]
    return (choices[0][0], True) if k == len(q_values) else (k, False)


@pytest.mark.parametrize("options,hint", [
    ({"meta": False}, "a_M is missing"),
    ({"explore": False}, "with probability epsilon"),
    ({"ties": False}, "uniformly at random"),
    ({"all_candidates": False}, "a_M included"),
])
def test_factored_epsilon_greedy_mistakes(options, hint):
    verdict = ex.check_factored_epsilon_greedy(lambda *a: policy(*a, **options), n_cases=6,
                                               draws=1000)
    not_yet(verdict, hint)
    generic(verdict)


def test_factored_epsilon_greedy_right_and_degenerate():
    assert ex.check_factored_epsilon_greedy(policy, n_cases=6, draws=1000)
    generic(ex.check_factored_epsilon_greedy(lambda *a: (0, False), n_cases=6, draws=100))
    assert "return (action, meta)" in ex.check_factored_epsilon_greedy(
        lambda *a: "north", n_cases=2, draws=10).message
    assert ex.SequenceStub([(1, 2.0)]).actions_at((0,)) == [(1, 2.0)]


def test_decays_until_pruned_fn():
    def right(decay, threshold):
        return math.floor(math.log(threshold) / math.log(decay)) + 1
    assert ex.check_decays_until_pruned_fn(right)
    # ceil misses the one case where xi hits the threshold exactly (0.5 ** 2 = 0.25)
    not_yet(ex.check_decays_until_pruned_fn(
        lambda d, t: math.ceil(math.log(t) / math.log(d))), "off by one")
    not_yet(ex.check_decays_until_pruned_fn(lambda d, t: right(d, t) + 1), "one update too many")
    generic(ex.check_decays_until_pruned_fn(lambda d, t: 90))
    assert "whole number" in ex.check_decays_until_pruned_fn(lambda d, t: 3.5).message


# --- 01: the value of a policy, taxi's valid states --------------------------------------

def evaluate(mdp, policy, *, terminal=True, transposed="", use_gamma=True):
    n = mdp.n_states
    P = np.array([[mdp.P[policy[s], s, t] for t in range(n)] for s in range(n)])
    r = np.array([(mdp.P[policy[s], s] * mdp.R[policy[s], s]).sum() for s in range(n)])
    if transposed == "before zeroing":
        P = P.T.copy()
    if terminal:
        P[mdp.terminal], r[mdp.terminal] = 0.0, 0.0
    if transposed == "after zeroing":
        P = P.T
    V = np.zeros(n)
    for _ in range(5000):  # iterate the Bellman equation (another route than a solve)
        V = r + (mdp.gamma if use_gamma else 0.999) * P @ V
    return V


@pytest.mark.parametrize("options,hint", [
    ({"terminal": False}, "terminal states"),
    ({"transposed": "before zeroing"}, "transposed"),
    ({"transposed": "after zeroing"}, "transposed"),
])
def test_policy_value_fn_mistakes(options, hint):
    verdict = ex.check_policy_value_fn(lambda m, p: evaluate(m, p, **options), n_cases=5)
    not_yet(verdict, hint)
    generic(verdict)


def test_policy_value_fn():
    assert ex.check_policy_value_fn(evaluate, n_cases=5)
    zeros = ex.check_policy_value_fn(lambda m, p: np.zeros(m.n_states), n_cases=5)
    generic(zeros)
    assert "one per state" in ex.check_policy_value_fn(lambda m, p: np.zeros(4)).message


def is_valid(state, destination):
    dest, passenger, x, y = state
    d = "RGBY".index(destination)
    if passenger == 4:  # riding
        return dest == d
    if passenger != dest:
        return False
    cell = {"R": (1, 5), "G": (5, 5), "B": (4, 1), "Y": (1, 1)}[destination]
    return passenger != d or (x + 1, y + 1) == cell


def test_taxi_valid_fn():
    assert ex.check_taxi_valid_fn(is_valid)
    not_yet(ex.check_taxi_valid_fn(lambda s, d: True), "every combination")

    def no_delivery(s, d):
        return is_valid(s, d) and not (s[1] == s[0] == "RGBY".index(d))
    not_yet(ex.check_taxi_valid_fn(no_delivery), "delivered state is missing")
    not_yet(ex.check_taxi_valid_fn(lambda s, d: False), "accepts no combination")
    generic(ex.check_taxi_valid_fn(lambda s, d: s[1] == 4))
    assert "Pass =" not in ex.check_taxi_valid_fn(lambda s, d: s[1] == 4).hint  # no rule


# --- 02: the greedy policy, policy evaluation by iteration -------------------------------

def greedy(mdp, V, *, sign=1.0, gamma=None, reward=True, future=True):
    g = mdp.gamma if gamma is None else gamma
    n = mdp.n_states
    Q = np.array([[sum(mdp.P[a, s, t] * ((mdp.R[a, s, t] if reward else 0.0)
                                         + (g * V[t] if future else 0.0)) for t in range(n))
                   for s in range(n)] for a in range(mdp.n_actions)])
    return [int(np.argmax(sign * Q[:, s])) for s in range(n)]  # a list: also right


@pytest.mark.parametrize("options,hint", [
    ({"sign": -1.0}, "smallest Q"),
    ({"gamma": 1.0}, "gamma is missing"),
    ({"reward": False}, "immediate reward is missing"),
    ({"future": False}, "V is not used"),
])
def test_greedy_policy_fn_mistakes(options, hint):
    verdict = ex.check_greedy_policy_fn(lambda m, V: greedy(m, V, **options))
    not_yet(verdict, hint)
    generic(verdict)


def test_greedy_policy_fn_right_and_degenerate():
    assert ex.check_greedy_policy_fn(greedy)
    # any maximiser: the last action of largest Q instead of the first
    assert ex.check_greedy_policy_fn(lambda m, V: [
        m.n_actions - 1 - int(np.argmax(m.q_values(V)[::-1, s])) for s in range(m.n_states)])
    generic(ex.check_greedy_policy_fn(lambda m, V: np.zeros(m.n_states, dtype=int)))
    assert "wrong axis" in ex.check_greedy_policy_fn(
        lambda m, V: m.q_values(V).argmax(axis=1)).message
    assert "action indices in" in ex.check_greedy_policy_fn(
        lambda m, V: [m.n_actions] * m.n_states).message


def sweeps(mdp, policy, theta, *, inplace=False, terminal=True, use_gamma=True, late=0,
           early=False, transposed=False):
    n = mdp.n_states
    P = np.array([[mdp.P[policy[s], s, t] for t in range(n)] for s in range(n)])
    P = P.T if transposed else P
    r = np.array([mdp.r[policy[s], s] for s in range(n)])
    g = mdp.gamma if use_gamma else 1.0
    V = [0.0] * n
    while True:
        old = list(V)
        source = V if inplace else old
        for s in range(n):
            V[s] = 0.0 if terminal and mdp.terminal[s] else \
                r[s] + g * sum(P[s, t] * source[t] for t in range(n))
        if max(abs(a - b) for a, b in zip(V, old, strict=True)) < theta:
            if late:
                late -= 1
                continue
            return old if early else V


@pytest.mark.parametrize("options,hint", [
    ({"terminal": False}, "never backed up"),
    ({"use_gamma": False}, "gamma is missing"),
    ({"early": True}, "one sweep short"),
    ({"late": 1}, "one sweep too many"),
    ({"inplace": True, "early": True}, "one sweep short"),
    ({"transposed": True}, "transposed"),
])
def test_iterative_evaluation_fn_mistakes(options, hint):
    verdict = ex.check_iterative_evaluation_fn(lambda *a: sweeps(*a, **options))
    not_yet(verdict, hint)
    generic(verdict)


def test_iterative_evaluation_fn_right_and_degenerate():
    assert ex.check_iterative_evaluation_fn(sweeps)
    assert ex.check_iterative_evaluation_fn(lambda *a: sweeps(*a, inplace=True))
    # a linear solve gives V^pi itself, not the iterate at theta
    not_yet(ex.check_iterative_evaluation_fn(lambda m, p, theta: evaluate(m, p)), "V^pi itself")
    generic(ex.check_iterative_evaluation_fn(lambda m, p, theta: np.zeros(m.n_states)))


# --- 08: HEXQ's variable order, the first optimal episode --------------------------------

def order(transitions, n_variables, *, increasing=False, ties_reversed=False):
    changes = [sum(t.state[i] != t.next_state[i] for t in transitions) for i in range(n_variables)]
    sign = 1 if increasing else -1
    return sorted(range(n_variables),
                  key=lambda i: (sign * changes[i], -i if ties_reversed else i))


def test_variable_order_fn():
    assert ex.check_variable_order_fn(order)
    not_yet(ex.check_variable_order_fn(lambda t, n: order(t, n, increasing=True)),
            "decreasing order")
    not_yet(ex.check_variable_order_fn(lambda t, n: order(t, n, ties_reversed=True)),
            "lower index first")
    not_yet(ex.check_variable_order_fn(
        lambda t, n: [sum(x.state[i] != x.next_state[i] for x in t) for i in range(n)]),
        "not the change counts")
    generic(ex.check_variable_order_fn(lambda t, n: list(range(n))))
    assert "list of variable indices" in ex.check_variable_order_fn(lambda t, n: 3).message


def first_optimal(steps, optimal):
    for episode, n in enumerate(steps, start=1):
        if n <= optimal:
            return episode
    return None


def test_first_optimal_episode_fn():
    assert ex.check_first_optimal_episode_fn(first_optimal)
    not_yet(ex.check_first_optimal_episode_fn(
        lambda s, o: next((e for e, n in enumerate(s) if n <= o), None)), "counted from 1")
    not_yet(ex.check_first_optimal_episode_fn(lambda s, o: first_optimal(s, o - 1)),
            "exactly the optimal count")
    not_yet(ex.check_first_optimal_episode_fn(lambda s, o: first_optimal(s, o) or -1),
            "return None")
    generic(ex.check_first_optimal_episode_fn(lambda s, o: 3))


# --- 10 and 11: the size of an EST, DBN parents ------------------------------------------

def est_units(histories, *, merge=True, share=True, xi_r=2, edge=3):
    edges, tuples, steps = set(), [], 0
    for h in histories:
        for i in range(len(h)):
            edges.add(tuple(h.actions[:i + 1]))
            tuples.append((tuple(h.actions[:i + 1]), h.states[i]))
            steps += 1
    kept = set(tuples) if merge else tuples
    return edge * (len(edges) if share else steps) + sum(len(s) + xi_r for _, s in kept)


@pytest.mark.parametrize("options,hint", [
    ({"xi_r": 0}, "xi and its return R"),
    ({"merge": False}, "same tuple"),
    ({"share": False}, "share those edges"),
    ({"edge": 1}, "an edge is 3 units"),
])
def test_est_units_fn_mistakes(options, hint):
    verdict = ex.check_est_units_fn(lambda hs: est_units(hs, **options))
    not_yet(verdict, hint)
    generic(verdict)


def test_est_units_fn_right_and_degenerate():
    assert ex.check_est_units_fn(est_units)
    # the formula of notebook 04, k + 2, is the size of one tuple only
    generic(ex.check_est_units_fn(lambda hs: len(hs[0].states[0]) + 2 if hs else 0))
    assert "whole number" in ex.check_est_units_fn(lambda hs: "many").message


def parents(fmdp, action, variable, *, persist=True, root_only=False):
    cpt = fmdp.dbns[fmdp.actions.index(action)].cpts.get(variable)
    if cpt is None:
        return {variable} if persist else set()
    found, todo = set(), [cpt]
    while todo:
        node = todo.pop()
        if not node.is_leaf:
            found.add(node.variable.name)
            todo.extend([] if root_only else (node.child(v) for v in node.variable.values))
    return found


def test_parents_fn():
    assert ex.check_parents_fn(parents)
    not_yet(ex.check_parents_fn(lambda *a: parents(*a, persist=False)), "itself")
    not_yet(ex.check_parents_fn(lambda *a: parents(*a, root_only=True)), "not only at its root")
    generic(ex.check_parents_fn(lambda *a: {"lamp2", "pos"}))
    assert "set of variable names" in ex.check_parents_fn(lambda *a: "pos").message


# --- every implement-it check: n_cases, a stub, a crash ----------------------------------

N_CASES = [ex.check_q_learning_loop, ex.check_probable_histories_fn, ex.check_history_diff_fn,
           ex.check_apply_diff_fn, ex.check_tree_edges_fn,
           ex.check_fest_size_fn, ex.check_conflation_share_fn,
           ex.check_add_state_diff, ex.check_factored_epsilon_greedy,
           ex.check_decays_until_pruned_fn, ex.check_policy_value_fn,
           ex.check_greedy_policy_fn, ex.check_iterative_evaluation_fn,
           ex.check_variable_order_fn, ex.check_first_optimal_episode_fn,
           ex.check_bellman_backup, ex.check_merge_max, ex.check_regress_one]


@pytest.mark.parametrize("check", N_CASES)
def test_n_cases_is_refused_below_one(check):
    with pytest.raises(InvalidSettingsError, match="n_cases"):
        check(lambda *args: None, n_cases=0)


@pytest.mark.parametrize("check", [*N_CASES, ex.check_taxi_valid_fn,
                                   ex.check_est_units_fn, ex.check_parents_fn])
def test_a_stub_propagates_and_a_crash_is_a_verdict(check):
    def stub(*args):
        raise NotImplementedError

    def crash(*args):
        raise KeyError("oops")
    with pytest.raises(NotImplementedError):
        check(stub)
    verdict = check(crash)
    assert not verdict and "raised KeyError" in verdict.message


# --- nbgrader: require -------------------------------------------------------------------

def test_require_returns_a_pass_and_raises_not_yet():
    right = ex.check_first_optimal_episode_fn(first_optimal)
    assert right.require() is right
    wrong = ex.check_first_optimal_episode_fn(lambda s, o: 3)
    with pytest.raises(ex.NotYet) as info:
        wrong.require()
    assert isinstance(info.value, AssertionError)
    assert str(info.value) == repr(wrong)
    assert wrong.message in str(info.value) and wrong.hint in str(info.value)


def _contains(graph, ends, S):
    """The containment test written from Sec. 3.2's bullets."""
    labels = list(S) or [()]
    return (all(x in graph for x in labels)
            and all(labels[i + 1] in graph[labels[i]] for i in range(len(labels) - 1))
            and labels[-1] in ends)


def test_containment_check_takes_the_rule_and_names_each_mistake():
    assert ex.check_contains_fn(_contains).passed

    def no_links(graph, ends, S):
        labels = list(S) or [()]
        return all(x in graph for x in labels) and labels[-1] in ends

    def no_entry(graph, ends, S):
        labels = list(S) or [()]
        return all(x in graph for x in labels) and all(
            labels[i + 1] in graph[labels[i]] for i in range(len(labels) - 1))

    def empty_always(graph, ends, S):
        return True if not S else _contains(graph, ends, S)

    for wrong, hint in ((no_links, "link to the next"), (no_entry, "hold an entry"),
                        (empty_always, "only when the node () holds an entry")):
        verdict = ex.check_contains_fn(wrong)
        assert not verdict.passed and hint in verdict.hint, (wrong.__name__, verdict)
    for constant in (True, False, None):
        assert not ex.check_contains_fn(lambda g, e, S, c=constant: c).passed
