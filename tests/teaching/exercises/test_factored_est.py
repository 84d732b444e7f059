"""The exercise checks of notebook 07 (Factored-EST): factored epsilon-greedy, decay until
pruned, the conflation share, the learning loop of Alg. 13."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from fest.structures.history import History
from fest.teaching import exercises as ex
from tests.helpers.exercises import generic, not_yet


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


def share(continuations, *, leaves=False, per_path=False, scale=1.0):
    ends = [c.stored for c in continuations if leaves or len(c.states) > 1]
    paths = Counter(ends)
    counted = ends if per_path else list(paths)
    if not counted:
        return 0.0
    return scale * sum(paths[e] >= 2 for e in counted) / len(counted)


@pytest.mark.parametrize("wrong,hint", [
    (lambda cs: share(cs, leaves=True), "count graph entries only"),
    (lambda cs: share(cs, per_path=True), "not state paths"),
    (lambda cs: share(cs, scale=100.0), "not a percentage"),
    (lambda cs: 1 - share(cs), "single path"),
])
def test_conflation_share_fn_mistakes(wrong, hint):
    verdict = ex.check_conflation_share_fn(wrong)
    not_yet(verdict, hint)
    generic(verdict)


def test_conflation_share_fn_right_and_degenerate():
    assert ex.check_conflation_share_fn(share)
    generic(ex.check_conflation_share_fn(lambda cs: 0.5))  # notebook 07's old answer
    generic(ex.check_conflation_share_fn(lambda cs: 0.0))

    def unguarded(cs):
        paths = Counter(c.stored for c in cs if len(c.states) > 1)
        return sum(k >= 2 for k in paths.values()) / len(paths)
    not_yet(ex.check_conflation_share_fn(unguarded), "without graph entries has share 0")
    assert "number in [0, 1]" in ex.check_conflation_share_fn(lambda cs: "half").message


def episode(env, structure, parts, seed, max_steps, *, slip=""):
    # Alg. 13 in the loop of Alg. 4, written from the thesis: follow the cursor while it has
    # an action, else factored epsilon-greedy (a_M activates); Q learns every step; a
    # terminated episode updates the structure
    s, _ = env.reset(seed=seed)
    states, actions, rewards = [s], [], []
    cursor, by_tree, done = None, 0, False
    while not done and len(actions) < max_steps:
        a = cursor.next_action(s) if cursor is not None else None
        if a is None:
            cursor = None
            a, meta = parts.choose(s)
            if meta and slip != "no cursor":
                cursor = structure.activate(s, a)
        if cursor is not None:
            by_tree += 1
        s_next, r, done, _, _ = env.step(a)
        parts.learn(s, a, r, s_next, done)
        states, actions, rewards = [*states, s_next], [*actions, a], [*rewards, r]
        s = s_next
    if done or slip == "update truncated":
        parts.update(History(states, actions, rewards))
    return History(states, actions, rewards), by_tree


def test_learning_loop_fn():
    assert ex.check_learning_loop_fn(episode)
    not_yet(ex.check_learning_loop_fn(lambda *a: episode(*a, slip="no cursor")), "cursor")
    not_yet(ex.check_learning_loop_fn(lambda *a: episode(*a, slip="update truncated")),
            "truncated episode")
    generic(ex.check_learning_loop_fn(lambda *a: (episode(*a)[0], 0)))
    assert "expected a pair (History, by_tree)" in ex.check_learning_loop_fn(lambda *a: 3).message


def test_learning_loop_refuses_the_library():
    from fest.learning.agents import SequenceLearner

    def shortcut(env, structure, parts, seed, max_steps):
        learner = SequenceLearner(env, parts.settings, structure=structure)
        learner.run_episode(seed=seed)

    assert "write it yourself" in ex.check_learning_loop_fn(shortcut).message
