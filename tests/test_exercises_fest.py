"""The implement-it checks of notebooks 05-07 on factored histories and Factored-EST: a right
function passes, each usual mistake fails with its own hint, a constant fails.

The right functions are written here from the definitions (the thesis' Sec. 3.1-3.3 and
the unit rule of docs/internals.md), not with the library functions the checks compare
against.
"""

from __future__ import annotations

from collections import Counter

import pytest

from fest.teaching import exercises as ex
from tests.test_exercises_implement import generic, not_yet

# --- 05: replaying a factored history, counting its values --------------------------------


def replay(factored, *, alias=False, from_initial=False):
    state, states = list(factored.initial), []
    states.append(state if alias else tuple(state))
    for _, diff, _ in factored.steps:
        if from_initial:
            state = list(factored.initial)
        for b, v in diff:
            state[b] = v
        states.append(state if alias else tuple(state))
    return states


@pytest.mark.parametrize("wrong,hint", [
    (lambda f: replay(f)[1:], "initial state is missing"),
    (lambda f: replay(f)[:-1], "last state is missing"),
    (lambda f: replay(f, alias=True), "share one list"),
    (lambda f: replay(f, from_initial=True), "applied to the initial state"),
    (lambda f: [f.initial] * (len(f) + 1), "never change"),
])
def test_apply_diff_fn_mistakes(wrong, hint):
    verdict = ex.check_apply_diff_fn(wrong)
    not_yet(verdict, hint)
    generic(verdict)


def test_apply_diff_fn_right_and_degenerate():
    assert ex.check_apply_diff_fn(replay)
    generic(ex.check_apply_diff_fn(lambda f: [(0, 1, 2, 0)]))
    assert "list of states" in ex.check_apply_diff_fn(lambda f: 7).message


# --- 06: the edges of a decision tree, the size of a Factored-EST -------------------------

def tree_edges(states):
    return len({s[:i] for s in states for i in range(1, len(s) + 1)})


@pytest.mark.parametrize("wrong,hint", [
    (lambda st: len(set(st)) * len(st[0]), "shared by several states"),
    (lambda st: len(st) * len(st[0]), "inserted twice"),
    (lambda st: tree_edges(st) + 1, "counted the nodes"),
    (lambda st: len({(b, s[b]) for s in st for b in range(len(s))}), "value on a path"),
])
def test_tree_edges_fn_mistakes(wrong, hint):
    verdict = ex.check_tree_edges_fn(wrong)
    not_yet(verdict, hint)
    generic(verdict)


def test_tree_edges_fn_right_and_degenerate():
    assert ex.check_tree_edges_fn(tree_edges)
    generic(ex.check_tree_edges_fn(lambda st: 13))         # notebook 06's old answer
    assert "whole number" in ex.check_tree_edges_fn(lambda st: None).message


def fest_size(history, *, last=False, empty=True, links=True):
    """Units of one stored history, part by part, with ``history.states`` diffed by hand."""
    S, t = history.states, len(history)
    if t == 0:
        return 0
    units = 3 * t + 2 * len(S[0]) + 2               # edges, the initial state's path, its leaf
    for i in range(1, t + 1 if last else t):        # graphs of s_1 .. s_{t-1}
        changed = sum(u != v for u, v in zip(S[i - 1], S[i], strict=True))
        if changed or empty:
            units += 2 * max(changed, 1) + (max(changed - 1, 0) if links else 0) + 3
    return units


@pytest.mark.parametrize("wrong,hint", [
    (lambda h: fest_size(h, last=True), "final state has no action"),
    (lambda h: fest_size(h, empty=False), "changes nothing is stored too"),
    (lambda h: fest_size(h, links=False), "links each pair"),
    (lambda h: len(h) * (len(h.states[0]) + 5), "EST size"),
])
def test_fest_size_fn_mistakes(wrong, hint):
    verdict = ex.check_fest_size_fn(wrong)
    not_yet(verdict, hint)
    generic(verdict)


def test_fest_size_fn_right_and_degenerate():
    assert ex.check_fest_size_fn(fest_size)
    generic(ex.check_fest_size_fn(lambda h: 29))           # notebook 06's old answer


# --- 07: the conflation share -------------------------------------------------------------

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
