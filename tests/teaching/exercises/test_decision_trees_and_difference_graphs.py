"""The exercise checks of notebook 06: decision-tree edges, Factored-EST sizes, adding a
difference set to a graph and finding one in it."""

from __future__ import annotations

import pytest

from fest.errors import InvalidSettingsError
from fest.settings import Settings
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History
from fest.teaching import exercises as ex
from tests.helpers.exercises import generic, not_yet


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


def add_history(est, history, gamma, alpha, *, slip=""):
    """Alg. 12 on the dicts of fest_as_dicts, written from the listing (with one ``slip``)."""
    S, A, r = history.states, history.actions, history.rewards
    if not A:
        return est
    R = [0.0] * (len(A) + 1)
    for i in reversed(range(len(A))):
        R[i] = r[i] + gamma * R[i + 1]

    def visit(store, key, value):
        if key in store and slip != "overwrite":
            store[key] = [store[key][0] + alpha * (value - store[key][0]), store[key][1] + 1]
        else:
            store[key] = [value, 1.0]

    node = est["children"].setdefault(A[0], {"psi": 0.0, "tree": {}, "children": {}})
    node["psi"] += 1
    visit(node["tree"], S[0], R[0])
    for i in range(1, len(A)):
        before, after = (S[i], S[i + 1]) if slip == "next" else (S[i - 1], S[i])
        diff = [(j, v) for j, (u, v) in enumerate(zip(before, after, strict=True)) if u != v]
        child = node["children"].setdefault(
            A[i], {"psi": 0.0, "graph": {}, "entries": {}, "children": {}})
        child["psi"] = 1.0 if slip == "psi" else child["psi"] + 1
        child["graph"] = add_state_diff(child["graph"], diff, reverse=slip == "reverse")
        end = diff[0] if slip == "first" and diff else diff[-1] if diff else ()
        visit(child["entries"].setdefault(end, {}), S[0], R[i - 1] if slip == "R" else R[i])
        if slip != "flat":
            node = child
    return est


def test_add_history_right_and_on_the_notebook_histories():
    assert ex.check_add_history_fn(add_history)
    f = FactoredEST(Settings(gamma=0.9, alpha=0.1))
    mine = {"children": {}}
    for h in [History([(0, 1, 2), (1, 1, 2), (1, 0, 0)], [2, 1], [-1.0, -1.0]),
              History([(0, 1, 2), (1, 1, 2), (1, 0, 0), (1, 0, 0)], [2, 1, 3], [0.0, 1, 5])]:
        f.add_history(h)
        add_history(mine, h, 0.9, 0.1)
    assert ex.fest_as_dicts(f) == mine
    # by hand: the second history visits the leaf of (0, 1, 2): R 0.1 + 0.9 * -1 = -1.9, then
    # moves by alpha 0.1 towards 0 + 0.9 * (1 + 0.9 * 5) = 4.95
    assert mine["children"][2]["tree"][(0, 1, 2)] == pytest.approx([-1.9 + 0.1 * (4.95 + 1.9), 2])


@pytest.mark.parametrize("slip,hint", [
    ("next", "the change into s_i"),
    ("overwrite", "visited, not replaced"),
    ("psi", "increment its psi"),
    ("flat", "hangs below the previous"),
    ("first", "last pair"),
    ("reverse", "point from a pair"),
    ("R", "the return from s_i"),
])
def test_add_history_mistakes(slip, hint):
    verdict = ex.check_add_history_fn(lambda e, h, g, a: add_history(e, h, g, a, slip=slip))
    not_yet(verdict, hint)
    generic(verdict)


def test_add_history_degenerate_answers():
    generic(ex.check_add_history_fn(lambda e, h, g, a: {"children": {}}))
    assert "expected the structure" in ex.check_add_history_fn(lambda e, h, g, a: None).message
    assert "keys" in ex.check_add_history_fn(
        lambda e, h, g, a: {"children": {0: {}}}).message
    refused = ex.check_add_history_fn(lambda e, h, g, a: FactoredEST(Settings()) and e)
    assert not refused and "FactoredEST" in refused.message
    with pytest.raises(InvalidSettingsError):
        ex.fest_as_dicts(FactoredEST(Settings(), mode="exact"))
