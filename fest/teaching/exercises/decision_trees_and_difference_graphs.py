"""Exercise checks of notebook 06 (decision trees and difference graphs): decision-tree edges,
Factored-EST sizes, adding a difference set to a graph, finding one in it, and adding a whole
history (Alg. 12) to a Factored-EST written as dicts (:func:`fest_as_dicts`).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fest.checks import check_int
from fest.domains.taxi import TaxiEnv
from fest.errors import InvalidSettingsError
from fest.settings import Settings
from fest.structures.diff_graph import EMPTY, DifferenceGraph
from fest.structures.est import ExtendedSequenceTree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History, history_diff
from fest.structures.initial_tree import InitialStateTree
from fest.teaching.exercises.base import (
    AnyOf,
    Case,
    Verdict,
    check_function,
    random_histories,
    read_whole,
)

__all__ = [
    "check_add_history_fn",
    "check_add_state_diff",
    "check_contains_fn",
    "check_fest_size_fn",
    "check_tree_edges_fn",
    "fest_as_dicts",
]

Label = tuple[int, ...]
Links = dict[Label, frozenset[Label]]


def _random_states(rng: np.random.Generator) -> list[tuple[int, ...]]:
    """A few states of 2 to 6 variables over small domains: prefixes are shared, some states
    repeat."""
    n = int(rng.integers(2, 7))
    pool = [tuple(int(v) for v in rng.integers(0, 3, size=n))
            for _ in range(int(rng.integers(1, 7)))]
    return [pool[int(rng.integers(len(pool)))] for _ in range(int(rng.integers(1, 9)))]


def _tree_edges(states: Sequence[tuple[int, ...]]) -> int:
    tree = InitialStateTree(len(states[0]))
    for s in states:
        tree.insert(s, R=0.0, alpha=1.0)
    return tree.n_edges


def check_tree_edges_fn(tree_edges: Callable[[list], object], n_cases: int = 20,
                        seed: int = 0) -> Verdict:
    """Exercise: write ``tree_edges(states)``, the number of edges of the decision tree of
    initial states that holds ``states`` (Sec. 3.1).

    The tree tests the variables in order, one level each; a state is a path from the root
    to its leaf, one edge per variable value, and a prefix shared by several states is
    stored once. The reference inserts the states into an
    :class:`~fest.structures.initial_tree.InitialStateTree` and reads
    :attr:`~fest.structures.initial_tree.InitialStateTree.n_edges`, on ``n_cases`` seeded
    random lists of states (some repeated) plus one state, one state three times, and
    states that differ only in their last variable.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    lists = [_random_states(rng) for _ in range(n)]
    lists += [[(1, 0, 2)], [(1, 0, 2)] * 3, [(0, 1, 0, 0), (0, 1, 0, 1), (0, 1, 0, 2)]]
    labels = [f"random states {i + 1}" for i in range(n)] + \
        ["one state", "one state three times", "states that differ in the last variable"]
    cases = []
    for label, states in zip(labels, lists, strict=True):
        expected, k = _tree_edges(states), len(states[0])
        pairs = {(b, s[b]) for s in states for b in range(k)}
        cases.append(Case(f"{label} ({len(states)} states of {k} variables)",
                          (list(states),), expected, {
            "a prefix shared by several states is stored once: their paths share those "
            "edges": k * len(set(states)),
            "a state inserted twice is one path, and shared prefixes are stored once":
                k * len(states),
            "you counted the nodes: the root has no edge above it": expected + 1,
            "an edge is a value on a path: the same value below two different prefixes is "
            "two edges": len(pairs),
        }))
    return check_function(
        "tree edges", tree_edges, cases,
        usage="call it as tree_edges(states) and return a whole number", read=read_whole,
        what="the number of edges",
        otherwise="none of the usual slips explains it: draw the tree of three states by "
                  "hand and count",
        passed=f"the edges of Sec. 3.1's tree for {n + 3} lists of states")


def _one_history_units(history: History, mistake: str = "") -> int:
    """The units of a Factored-EST holding ``history`` alone, counted part by part (with a
    usual ``mistake``): an edge per action, the initial state's path and leaf, one graph
    per later step."""
    t, k = len(history), len(history.states[0])
    if t == 0:
        return 0
    diffs = [d for _, d, _ in history_diff(history).steps]
    stored = diffs if mistake == "last diff" else diffs[:-1]
    units = (0 if mistake == "no edges" else 3 * t) + (k if mistake == "tree edge 1" else 2 * k)
    units += 0 if mistake == "no leaf" else 2
    for d in stored:
        nodes = len(d) if mistake == "no empty" else max(len(d), 1)
        links = 0 if mistake == "no links" else max(len(d) - 1, 0)
        units += 2 * nodes + links + (0 if mistake == "no entries" or
                                      (mistake == "no empty" and not d) else 3)
    return units


_SIZE_HINTS = {
    "last diff": "the final state has no action: the step into it is not stored",
    "no empty": "a step that changes nothing is stored too: in the node () of its graph, "
                "with its entry",
    "no links": "a difference set of several pairs links each pair to the next, 1 unit "
                "per link",
    "no leaf": "the initial state's leaf (xi, R) is 2 units",
    "tree edge 1": "a decision-tree edge is 2 units (value, link)",
    "no entries": "each graph holds an entry for the history (link, R, xi): 3 units",
    "no edges": "every action is an edge of the structure: 3 units (action, psi, child "
                "link)",
}


def check_fest_size_fn(fest_size: Callable[[History], object], n_cases: int = 20,
                       seed: int = 0) -> Verdict:
    """Exercise: write ``fest_size(history)``, the size in units of a Factored-EST (mode
    "thesis") holding ``history`` alone (docs/internals.md#size-units).

    The reference adds the history to a fresh :class:`~fest.structures.factored_est.FactoredEST`
    and reads :meth:`~fest.structures.factored_est.FactoredEST.size`, on ``n_cases`` seeded
    random histories (steps that change nothing, one or several variables) plus a history
    without steps, one step, and a step that changes every variable.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    histories = [h for i in range(n) for h in random_histories(rng, 1, 2 + i % 4)]
    histories += [History([(0, 1, 2)], [], []), History([(0, 1), (1, 1)], [2], [1.0]),
                  History([(0, 0, 0), (1, 2, 1), (1, 2, 1), (0, 0, 0)], [0, 1, 0],
                          [0.0, 1.0, 0.0])]
    labels = [f"random history {i + 1}" for i in range(n)] + \
        ["a history without steps", "one step", "a step that changes every variable"]
    cases = []
    for label, h in zip(labels, histories, strict=True):
        f = FactoredEST(Settings())
        f.add_history(h)
        est = ExtendedSequenceTree(Settings())
        est.add_history(h)
        cases.append(Case(f"{label} ({len(h)} steps, {len(h.states[0])} variables)", (h,),
                          f.size(), {
            **{hint: _one_history_units(h, key) for key, hint in _SIZE_HINTS.items()},
            "that is the EST size of the history: F-EST stores the initial state in a "
            "decision tree and then only differences": est.size()}))
    return check_function(
        "F-EST size", fest_size, cases,
        usage="call it as fest_size(history) and return a whole number", read=read_whole,
        what="the size in units",
        otherwise="none of the usual slips explains it: draw the structure of a two-step "
                  "history and count its parts",
        passed=f"the units of one stored history on {n + 3} histories")


def _graph_links(g: DifferenceGraph) -> Links:
    return {label: frozenset(node.out) for label, node in g.nodes.items()}


def _add_variant(links: Links, S: Sequence[tuple[int, int]], mistake: str) -> Links:
    """The graph a usual ``mistake`` of ADD-STATE-DIFF leaves (labels -> linked labels)."""
    out = {label: set(nxt) for label, nxt in links.items()}
    if not S:
        if mistake != "no empty":
            out.setdefault(EMPTY, set())
        return {k: frozenset(v) for k, v in out.items()}
    for i, label in enumerate(S):
        out.setdefault(label, set())
        later = S[i + 1:] if mistake == "all later" else S[i + 1:i + 2]
        if mistake == "erratum" and i + 2 >= len(S):
            later = ()
        if mistake == "replace" and later:
            out[label] = set()
        for nxt in later:
            if mistake == "reverse":
                out.setdefault(nxt, set()).add(label)
            else:
                out.setdefault(nxt, set())
                out[label].add(nxt)
    return {k: frozenset(v) for k, v in out.items()}


_ADD_HINTS = {
    "erratum": "the last pair of the set is not linked: the loop links pair i to pair i + 1 "
               "for every i < k (the thesis' i < k - 1 misses the last link)",
    "all later": "link each pair only to the next pair of the set, not to every later one",
    "reverse": "the links point the wrong way: from a pair to the pair after it",
    "no empty": "an empty difference set is stored in its own node, labelled ()",
    "replace": "add the new link: a label already in the graph is the same node, and it "
               "keeps the links it had from other sets",
}


def _random_set(rng: np.random.Generator) -> tuple[tuple[int, int], ...]:
    variables = sorted(rng.choice(4, size=int(rng.integers(0, 5)), replace=False))
    return tuple((int(b), int(rng.integers(3))) for b in variables)


def _read_links(out: object, case: Case) -> Links:
    if not isinstance(out, dict):
        raise ValueError(f"expected the graph, a dict label -> set of labels, got "
                         f"{type(out).__name__}")
    try:
        return {tuple(int(v) for v in k): frozenset(tuple(int(v) for v in x) for x in nxt)
                for k, nxt in out.items()}
    except (TypeError, ValueError):
        raise ValueError("labels must be (variable, value) pairs, or () for the empty set, "
                         "and each maps to a set of labels") from None


def check_add_state_diff(add_state_diff: Callable[[dict, list], object], n_cases: int = 20,
                         seed: int = 0) -> Verdict:
    """Exercise: write ``add_state_diff(graph, S)``, the nodes and links of ADD-STATE-DIFF
    (Alg. 9, with ``i < k`` at line 10).

    ``graph`` is a dict from node label to the set of labels it links to: a label is a
    ``(variable, value)`` pair, or ``()`` for the node of the empty set. ``S`` is a
    difference set, a list of pairs sorted by variable. The function adds a node for each
    pair that has none, links each pair to the next one of ``S`` (keeping the links the
    node has), uses ``()`` when ``S`` is empty, and returns the graph (it may change it in
    place: the check passes a copy). Entries are left out. The reference is
    :meth:`fest.structures.diff_graph.DifferenceGraph.add`, on ``n_cases`` seeded random
    graphs grown by earlier sets, plus an empty set, a one-pair set, and a set whose
    labels are all in the graph already.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    sets = [[_random_set(rng) for _ in range(int(rng.integers(0, 6)))] + [_random_set(rng)]
            for _ in range(n)]
    sets += [[((0, 1), (2, 0)), ((1, 2),)],
             [((0, 1), (1, 2)), ((1, 2), (3, 0)), ((0, 1), (3, 0))],
             [((0, 1), (2, 0)), ()]]
    labels = [f"random graph {i + 1}" for i in range(n)] + \
        ["a one-pair set", "labels already in the graph", "an empty set"]
    cases = []
    for label, adds in zip(labels, sets, strict=True):
        g = DifferenceGraph()
        for S in adds[:-1]:
            g.add(S, link=0, R=0.0)
        before = _graph_links(g)
        g.add(adds[-1], link=0, R=0.0)
        S = list(adds[-1])
        cases.append(Case(f"{label}, S = {S}",
                          ({k: set(v) for k, v in before.items()}, list(S)), _graph_links(g),
                          {hint: _add_variant(before, S, key)
                           for key, hint in _ADD_HINTS.items()} | {
                              "your graph did not change: add the nodes and links of S":
                                  before}))
    return check_function(
        "ADD-STATE-DIFF", add_state_diff, cases,
        usage="call it as add_state_diff(graph, S) and return the graph (label -> set of "
              "labels)",
        read=_read_links, what="the graph after adding S",
        otherwise="none of the usual slips explains it: add two sets that share a pair to an "
                  "empty graph by hand and compare",
        passed=f"the nodes and links of Alg. 9 on {n + 3} graphs")


_CONTAIN_HINTS = {
    "no links": "every pair's node must link to the next pair's node: nodes that merely "
                "exist do not make a chain",
    "no entry": "the last node (or () for the empty set) must hold an entry of the history: "
                "a chain that no history ended in is not contained",
    "empty always": "the empty set is contained only when the node () holds an entry",
}


def _contains_variant(links: Links, ends: frozenset, S: Sequence[tuple[int, int]],
                      mistake: str) -> bool:
    """What a usual ``mistake`` of the containment test answers for ``S``."""
    labels = list(S) or [EMPTY]
    if mistake == "empty always" and not S:
        return True
    nodes = all(label in links for label in labels)
    linked = all(labels[i + 1] in links.get(labels[i], ()) for i in range(len(labels) - 1))
    return nodes and (mistake == "no links" or linked) and (mistake == "no entry"
                                                             or labels[-1] in ends)


def check_contains_fn(contains: Callable[[dict, set, list], object], n_cases: int = 20,
                      seed: int = 0) -> Verdict:
    """Exercise: write ``contains(graph, ends, S)``, the containment test of Sec. 3.2 / Alg. 9.

    ``graph`` is a dict from node label to the set of labels it links to (as in
    :func:`check_add_state_diff`); ``ends`` is the set of labels whose node holds an entry of
    the history asked about; ``S`` is a difference set (pairs sorted by variable). ``S`` is
    contained when every pair has a node, each pair's node links to the next pair's, and the
    last node holds an entry (the node ``()`` for the empty set). Note what the rule accepts:
    the tail of a stored chain whose last node holds the entry. The reference is
    :meth:`fest.structures.diff_graph.DifferenceGraph.find` on ``n_cases`` seeded random
    graphs, each asked about the sets it stores, their tails and random sets.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        g = DifferenceGraph()
        stored = [_random_set(rng) for _ in range(int(rng.integers(1, 5)))]
        for S in stored:
            g.add(S, link=0, R=0.0)
        links = _graph_links(g)
        ends = frozenset(node.label for node, entry in g.entries() if entry.link == 0)
        asked = {S[i:] for S in stored for i in range(len(S) + 1)} | {
            _random_set(rng) for _ in range(4)}
        for S in sorted(asked):
            args = ({key: set(v) for key, v in links.items()}, set(ends), list(S))
            cases.append(Case(f"random graph {k + 1}, S = {list(S)}", args,
                              g.find(S, link=0) is not None,
                              {hint: _contains_variant(links, ends, S, key)
                               for key, hint in _CONTAIN_HINTS.items()}))
    return check_function(
        "containment test", contains, cases,
        usage="call it as contains(graph, ends, S) and return True or False",
        read=_read_bool, what="the answer of the containment test",
        otherwise="none of the usual slips explains it: ask a graph of two stored sets by "
                  "hand about one of them and about a set it does not hold",
        passed=f"Sec. 3.2's rule on {n} graphs (every stored set, its tails and random sets)")


def _read_bool(out: object, case: Case) -> bool:
    if not isinstance(out, (bool, np.bool_)):
        raise ValueError(f"expected True or False, got {out!r}")
    return bool(out)


def fest_as_dicts(structure: FactoredEST) -> dict:
    """A Factored-EST (mode "thesis", initial states in decision trees) as the dicts of
    notebook 06's Exercise 5.

    The root is ``{"children": {action: node}}``. A child of the root is ``{"psi": psi,
    "tree": {initial state: [R, xi]}, "children": {...}}``: its decision tree read as the
    leaf of each state. Every deeper node is ``{"psi": psi, "graph": {label: set of
    labels}, "entries": {label: {link: [R, xi]}}, "children": {...}}``: its difference
    graph as in Exercise 3, and the entries ``(l, R, xi)`` of each graph node, the link
    ``l`` written as the initial state whose leaf it is.

    Raises
    ------
    InvalidSettingsError
        If ``structure`` is not a FactoredEST with decision trees in mode "thesis".

    Examples
    --------
    >>> f = FactoredEST(Settings(gamma=0.5))
    >>> f.add_history(History([(0, 0), (1, 0), (1, 1)], [2, 0], [0.0, 4.0]))
    >>> fest_as_dicts(f)["children"][2]["tree"]
    {(0, 0): [2.0, 1.0]}
    """
    if not isinstance(structure, FactoredEST) or structure.mode != "thesis" or \
            structure.starts != "tree" or structure.decay_mode != "eager":
        raise InvalidSettingsError(f"expected a FactoredEST (mode 'thesis', decision trees, "
                                   f"eager decay), got {structure!r}")

    def graph_node(edge: Any) -> dict:
        g = edge.child.content
        entries: dict = {}
        for node, entry in g.entries():
            entries.setdefault(node.label, {})[entry.link.state] = [entry.R, entry.xi]
        return {"psi": edge.psi, "graph": {label: node.out for label, node in g.nodes.items()},
                "entries": entries, "children": children(edge.child)}

    def children(node: Any) -> dict:
        return {a: graph_node(e) for a, e in sorted(node.children.items())}

    return {"children": {a: {"psi": e.psi,
                             "tree": {leaf.state: [leaf.R, leaf.xi]
                                      for leaf in e.child.content.leaves()},
                             "children": children(e.child)}
                         for a, e in sorted(structure.root.children.items())}}


Canon = tuple


def _number(x: object, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{where} holds {x!r}, expected a number")
    return round(float(x), 9)


def _pair(value: object, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{where} holds {value!r}, expected a pair [R, xi]")
    return _number(value[0], where), _number(value[1], where)


def _state(key: object, where: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in key)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"{where} has the key {key!r}, expected a tuple of ints") from None


def _canon_node(node: object, depth: int, where: str) -> Canon:
    """A node of the dicts as nested sorted tuples with rounded numbers (ValueError when a
    part is missing or of the wrong kind)."""
    keys = ("psi", "tree", "children") if depth == 1 else \
        ("psi", "graph", "entries", "children")
    if not isinstance(node, dict) or set(node) != set(keys):
        raise ValueError(f"{where} is not a dict with the keys {', '.join(keys)}")
    psi = _number(node["psi"], f"{where}'s psi")
    if depth == 1:
        if not isinstance(node["tree"], dict):
            raise ValueError(f"{where}'s tree is not a dict")
        content: Canon = tuple(sorted(
            (_state(s, f"{where}'s tree"), _pair(v, f"{where}'s tree"))
            for s, v in node["tree"].items()))
    else:
        graph, entries = node["graph"], node["entries"]
        if not isinstance(graph, dict) or not isinstance(entries, dict) or \
                not all(isinstance(v, dict) for v in entries.values()):
            raise ValueError(f"{where}'s graph and entries must be dicts (entries: label -> "
                             "dict of links)")
        try:
            links = tuple(sorted((_state(k, "a graph"), tuple(sorted(_state(x, "a graph")
                                                                      for x in v)))
                                 for k, v in graph.items()))
        except TypeError:
            raise ValueError(f"{where}'s graph must map each label to a set of labels") \
                from None
        held = tuple(sorted((_state(label, "the entries"), _state(link, "the entries"),
                             _pair(v, "an entry"))
                            for label, d in entries.items() for link, v in d.items()))
        content = (links, held)
    kids = node["children"]
    if not isinstance(kids, dict):
        raise ValueError(f"{where}'s children is not a dict")
    return psi, content, tuple(sorted(
        (int(a), _canon_node(c, depth + 1, f"the node below action {a}"))
        for a, c in kids.items()))


def _read_est(out: object, case: Case) -> Canon:
    if not isinstance(out, dict) or set(out) != {"children"} or \
            not isinstance(out["children"], dict):
        raise ValueError("expected the structure, a dict {'children': {action: node}}")
    return tuple(sorted((int(a), _canon_node(c, 1, f"the root's child for action {a}"))
                        for a, c in out["children"].items()))


def _slip(est: dict, history: History, gamma: float, alpha: float, slip: str) -> dict:
    """``est`` after adding ``history`` with one usual ``slip`` of Alg. 12's graph part
    (lines 23-38), the part Exercise 5 asks for; the decision-tree part is done right."""
    S, A = history.states, history.actions
    est = copy.deepcopy(est)
    R = list(history.returns(gamma))

    def visit(store: dict, key: tuple, value: float) -> None:
        if key in store and slip != "overwrite":
            old, xi = store[key]
            store[key] = [old + alpha * (value - old), xi + 1.0]
        else:
            store[key] = [value, 1.0]

    node = est["children"].setdefault(A[0], {"psi": 0.0, "tree": {}, "children": {}})
    node["psi"] += 1.0
    visit(node["tree"], S[0], R[0])
    tree = node
    for i in range(1, len(A)):
        a, b = (S[i], S[i + 1]) if slip == "next diff" else (S[i - 1], S[i])
        diff = [(j, v) for j, (u, v) in enumerate(zip(a, b, strict=True)) if u != v]
        parent = tree if slip == "flat" else node
        child = parent["children"].get(A[i])
        if child is None:
            child = parent["children"][A[i]] = {"psi": 1.0, "graph": {}, "entries": {},
                                                "children": {}}
        elif slip == "psi one":
            child["psi"] = 1.0
        elif slip != "psi":
            child["psi"] += 1.0
        node = child
        graph = node["graph"]
        for k, pair in enumerate(diff or [()]):
            graph.setdefault(pair, set())
            if k + 1 < len(diff) and slip == "reverse":
                graph.setdefault(diff[k + 1], set()).add(pair)
            elif k + 1 < len(diff):
                graph[pair].add(diff[k + 1])
        last = (diff[0] if slip == "first node" else diff[-1]) if diff else ()
        visit(node["entries"].setdefault(last, {}), S[0], R[i - 1] if slip == "R" else R[i])
    return est


_HISTORY_HINTS = {
    "next diff": "the graph on the edge of a_i holds diff(i), the change into s_i (the "
                 "state where a_i is taken), not the change a_i makes",
    "overwrite": "a history stored before (same graph, same link) is visited, not replaced: "
                 "xi + 1 and R <- R + alpha (R[i] - R) (lines 27-28)",
    "psi": "an edge that exists already is used once more: increment its psi (line 25)",
    "flat": "each graph hangs below the previous step's node: move to the child you used "
            "(line 37)",
    "first node": "the entry goes in the node of the last pair of diff(i) (Alg. 9 line 18)",
    "reverse": "the links of a difference set point from a pair to the pair after it",
    "R": "the entry of step i holds R[i], the return from s_i",
}


#: A slip made in more than one way: psi left as it was, or set to 1 again
_SLIP_FORMS = {"psi": ("psi", "psi one")}


def _random_taxi_history(rng: np.random.Generator) -> History:
    """A random walk in taxi with a step cost, so that returns differ."""
    env = TaxiEnv(start=(int(rng.integers(1, 6)), int(rng.integers(1, 6))), passenger="B",
                  destination="G", step_reward=-1)
    s, _ = env.reset(seed=0)
    states, actions, rewards = [s], [], []
    for _ in range(int(rng.integers(1, 7))):
        a = int(rng.integers(len(env.actions)))
        s, r, done, *_ = env.step(a)
        states.append(s)
        actions.append(a)
        rewards.append(float(r))
        if done:
            break
    return History(states, actions, rewards)


def check_add_history_fn(add_history: Callable[[dict, History, float, float], object],
                         n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: complete ``add_history(est, history, gamma, alpha)``, FACTORED-EST-ADD-HISTORY
    (Alg. 12) on the dicts of :func:`fest_as_dicts`.

    The first action's node holds the initial state in its tree; every later action ``a_i``
    leads to the node whose graph receives ``diff(i)`` (Exercise 3) with an entry linked to
    the initial state; an edge, leaf or entry met again is visited (psi or xi + 1, R moved
    by alpha). The final state has no action and is not stored. The function returns the
    structure (it may change ``est`` in place: the check passes a copy). The reference adds
    the same histories to a :class:`~fest.structures.factored_est.FactoredEST` (mode
    "thesis") and reads it with :func:`fest_as_dicts`, on ``n_cases`` seeded sequences of
    random histories (some added twice, some sharing a first action) plus taxi walks.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    sequences = []
    for i in range(n):
        pool = random_histories(rng, int(rng.integers(1, 4)), 2 + i % 3) if i % 2 else \
            [_random_taxi_history(rng) for _ in range(int(rng.integers(1, 4)))]
        sequences.append([pool[int(rng.integers(len(pool)))]
                          for _ in range(int(rng.integers(1, 5)))])
    sequences.append([History([(0, 1), (1, 1), (1, 1), (0, 0)], [2, 2, 1], [1.0, 0.0, 3.0])] * 2)
    labels = [f"sequence {i + 1}" for i in range(n)] + ["one history added twice"]
    cases = []
    for k, (label, seq) in enumerate(zip(labels, sequences, strict=True)):
        settings = Settings(alpha=0.5 if k % 2 else 0.1, gamma=0.9 if k % 3 else 0.5)
        f = FactoredEST(settings)
        for h in seq[:-1]:
            f.add_history(h)
        before = fest_as_dicts(f)
        f.add_history(seq[-1])
        args = (copy.deepcopy(before), seq[-1], settings.gamma, settings.alpha)
        cases.append(Case(
            f"{label} ({len(seq) - 1} histories stored before, then one of {len(seq[-1])} "
            f"steps, gamma {settings.gamma}, alpha {settings.alpha})",
            args, _read_est(fest_as_dicts(f), None),  # type: ignore[arg-type]
            {hint: AnyOf(_read_est(_slip(before, seq[-1], settings.gamma, settings.alpha,
                                         slip), None)  # type: ignore[arg-type]
                         for slip in _SLIP_FORMS.get(key, (key,)))
             for key, hint in _HISTORY_HINTS.items()}))
    return check_function(
        "FACTORED-EST-ADD-HISTORY", add_history, cases,
        usage="call it as add_history(est, history, gamma, alpha) and return the structure "
              "(the dicts of fest_as_dicts)",
        read=_read_est, what="the structure after adding the history",
        otherwise="none of the usual slips explains it: add a two-step history to an empty "
                  "structure by hand and compare node by node",
        passed=f"Alg. 12 on {n + 1} sequences of histories, node by node")
