"""What the exercise-check tests share: how a not-yet verdict must read, and right answers
written from the definitions (never with the library function a check compares with)."""

from __future__ import annotations

import re

import numpy as np

from fest.teaching import exercises as ex

#: The implement-it check of each exercise, by the exercise's name in its verdicts
CHECKS = {
    "policy value": ex.check_policy_value_fn,
    "taxi valid states": ex.check_taxi_valid_fn,
    "Bellman backup": ex.check_bellman_backup,
    "greedy policy": ex.check_greedy_policy_fn,
    "iterative policy evaluation": ex.check_iterative_evaluation_fn,
    "Q-learning loop": ex.check_q_learning_loop,
    "probable histories": ex.check_probable_histories_fn,
    "ADD-HISTORY": ex.check_add_history_fn,
    "history diff": ex.check_history_diff_fn,
    "replay": ex.check_apply_diff_fn,
    "tree edges": ex.check_tree_edges_fn,
    "F-EST size": ex.check_fest_size_fn,
    "ADD-STATE-DIFF": ex.check_add_state_diff,
    "containment test": ex.check_contains_fn,
    "FACTORED-EST-ADD-HISTORY": ex.check_factored_add_history_fn,
    "conflation share": ex.check_conflation_share_fn,
    "decays until pruned": ex.check_decays_until_pruned_fn,
    "factored epsilon-greedy": ex.check_factored_epsilon_greedy,
    "Alg. 13 loop": ex.check_learning_loop_fn,
    "variable order": ex.check_variable_order_fn,
    "first optimal episode": ex.check_first_optimal_episode_fn,
    "EST units": ex.check_est_units_fn,
    "DBN parents": ex.check_parents_fn,
    "Merge with max": ex.check_merge_max,
    "one Regress": ex.check_regress_one,
    "chi-square": ex.check_chi_square,
    "best split": ex.check_best_split,
    "many lamps": ex.check_many_lamps,
    "locked in": ex.check_locked_in_fn,
}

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


def first_optimal(steps, optimal):
    for episode, n in enumerate(steps, start=1):
        if n <= optimal:
            return episode
    return None
