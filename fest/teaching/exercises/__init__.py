"""Checks for the notebook exercises: a clear verdict and a hint, never a bare assert.

Every notebook ends with exercises; the cell after a student's answer calls one of the
``check_*`` functions of this package. A check computes the reference answer with the
library (so it never goes stale), compares, and returns a :class:`Verdict` that prints as one
line (plus a hint when wrong). Checks accept wrong answers of the wrong type gracefully: they
say what was expected instead of raising from deep inside.

The checks live in one module per notebook, named as the notebook:

- ``mdp_basics``: notebook 01
- ``value_and_policy_iteration``: notebook 02
- ``q_learning``: notebook 03
- ``extended_sequence_trees``: notebook 04
- ``history_diffing``: notebook 05
- ``decision_trees_and_difference_graphs``: notebook 06
- ``factored_est``: notebook 07
- ``hexq``: notebook 08
- ``experiments``: notebook 09
- ``scaling``: notebook 10
- ``build_your_own_domain``: notebook 11
- ``structured_dynamic_programming``: notebook 12
- ``learning_the_structure``: notebook 13
- ``conclusion``: notebook 14

and are all re-exported here, with :class:`Verdict` and :class:`NotYet` (:mod:`.base`).
"""

from __future__ import annotations

from fest.teaching.exercises.base import NotYet, Verdict
from fest.teaching.exercises.build_your_own_domain import (
    check_many_lamps,
    check_memory_claim,
    check_optimal_start_value,
    check_parents_fn,
)
from fest.teaching.exercises.conclusion import check_locked_in_fn, check_smaller_share
from fest.teaching.exercises.decision_trees_and_difference_graphs import (
    check_add_state_diff,
    check_contains_fn,
    check_factored_add_history_fn,
    check_fest_size_fn,
    check_tree_edges_fn,
    fest_as_dicts,
)
from fest.teaching.exercises.experiments import (
    check_bootstrap_ci,
    check_mean_curve,
    check_window_means,
)
from fest.teaching.exercises.extended_sequence_trees import (
    check_add_history_fn,
    check_est_stored_return,
    check_probable_histories_fn,
)
from fest.teaching.exercises.factored_est import (
    LearnerParts,
    SequenceStub,
    check_conflation_share_fn,
    check_decays_until_pruned_fn,
    check_factored_epsilon_greedy,
    check_learning_loop_fn,
)
from fest.teaching.exercises.hexq import (
    check_first_optimal_episode_fn,
    check_level1_exits,
    check_smdp_update,
    check_variable_order_fn,
)
from fest.teaching.exercises.history_diffing import check_apply_diff_fn, check_history_diff_fn
from fest.teaching.exercises.learning_the_structure import check_best_split, check_chi_square
from fest.teaching.exercises.mdp_basics import (
    check_expected_reward,
    check_policy_value_fn,
    check_taxi_valid_fn,
)
from fest.teaching.exercises.q_learning import (
    check_boltzmann_probabilities,
    check_q_learning_loop,
    check_q_update,
)
from fest.teaching.exercises.scaling import check_est_units_fn, check_loglog_slope
from fest.teaching.exercises.structured_dynamic_programming import (
    check_merge_max,
    check_regress_one,
)
from fest.teaching.exercises.value_and_policy_iteration import (
    check_bellman_backup,
    check_greedy_policy_fn,
    check_iterative_evaluation_fn,
)

__all__ = [
    "LearnerParts",
    "NotYet",
    "SequenceStub",
    "Verdict",
    "check_add_history_fn",
    "check_add_state_diff",
    "check_apply_diff_fn",
    "check_bellman_backup",
    "check_best_split",
    "check_boltzmann_probabilities",
    "check_bootstrap_ci",
    "check_chi_square",
    "check_conflation_share_fn",
    "check_contains_fn",
    "check_decays_until_pruned_fn",
    "check_est_stored_return",
    "check_est_units_fn",
    "check_expected_reward",
    "check_factored_add_history_fn",
    "check_factored_epsilon_greedy",
    "check_fest_size_fn",
    "check_first_optimal_episode_fn",
    "check_greedy_policy_fn",
    "check_history_diff_fn",
    "check_iterative_evaluation_fn",
    "check_learning_loop_fn",
    "check_level1_exits",
    "check_locked_in_fn",
    "check_loglog_slope",
    "check_many_lamps",
    "check_mean_curve",
    "check_memory_claim",
    "check_merge_max",
    "check_optimal_start_value",
    "check_parents_fn",
    "check_policy_value_fn",
    "check_probable_histories_fn",
    "check_q_learning_loop",
    "check_q_update",
    "check_regress_one",
    "check_smaller_share",
    "check_smdp_update",
    "check_taxi_valid_fn",
    "check_tree_edges_fn",
    "check_variable_order_fn",
    "check_window_means",
    "fest_as_dicts",
]
