"""Exercise checks of the Factored-EST notebooks (06 and 07).

Decision trees of initial states and Factored-EST sizes (06); decay, pruning and the
conflation of state paths in difference graphs (07).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from fest.checks import check_int, is_int
from fest.learning.policies import Choice, factored_epsilon_greedy
from fest.settings import Settings
from fest.structures.diff_graph import EMPTY, DifferenceGraph
from fest.structures.est import ExtendedSequenceTree
from fest.structures.factored_est import FactoredEST, conflation_share
from fest.structures.history import History, history_diff
from fest.structures.initial_tree import InitialStateTree
from fest.teaching.exercises.base import (
    Case,
    Verdict,
    as_float,
    check_function,
    random_histories,
    read_whole,
)

__all__ = ["SequenceStub", "check_add_state_diff", "check_conflation_share_fn",
           "check_contains_fn", "check_decays_until_pruned_fn", "check_factored_epsilon_greedy",
           "check_fest_size_fn", "check_tree_edges_fn"]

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

    Examples
    --------
    >>> def tree_edges(states):
    ...     return len({s[:i] for s in states for i in range(1, len(s) + 1)})
    >>> check_tree_edges_fn(tree_edges)
    [correct] tree edges: the edges of Sec. 3.1's tree for 23 lists of states
    >>> check_tree_edges_fn(lambda states: len(set(states)) * len(states[0])).hint[:24]
    'a prefix shared by sever'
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

    Examples
    --------
    >>> from fest.structures.history import history_diff
    >>> def fest_size(history):
    ...     if len(history) == 0:
    ...         return 0
    ...     units = 3 * len(history) + 2 * len(history.states[0]) + 2
    ...     for _, d, _ in history_diff(history).steps[:-1]:
    ...         units += 2 * max(len(d), 1) + max(len(d) - 1, 0) + 3
    ...     return units
    >>> check_fest_size_fn(fest_size)
    [correct] F-EST size: the units of one stored history on 23 histories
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


def _random_fest(rng: np.random.Generator, mode: str) -> FactoredEST:
    """A small Factored-EST of histories that share their actions from one start and
    diverge (so that thesis-mode entries stand for several paths), plus a few others."""
    n = int(rng.integers(2, 4))
    start = tuple(int(v) for v in rng.integers(0, 3, size=n))
    actions = [int(a) for a in rng.integers(0, 2, size=int(rng.integers(2, 5)))]
    f = FactoredEST(Settings(), mode=mode)
    for _ in range(int(rng.integers(1, 5))):
        own = actions if rng.random() < 0.7 else \
            [int(a) for a in rng.integers(0, 2, size=len(actions))]
        states = [start, *(tuple(int(v) for v in rng.integers(0, 3, size=n)) for _ in own)]
        f.add_history(History(states, own, [float(v) for v in rng.integers(-1, 3, size=len(own))]))
    return f


def _read_share(out: object, case: Case) -> float:
    value = as_float(out)
    if value is None:
        raise ValueError(f"expected a number in [0, 1], got {out!r}")
    return value


def check_conflation_share_fn(share: Callable[[list], object], n_cases: int = 20,
                              seed: int = 0) -> Verdict:
    """Exercise: write ``share(continuations)``, the conflation share of a Factored-EST from
    the list of its continuations (:meth:`~fest.structures.factored_est.FactoredEST.continuations`).

    Each continuation is one concrete state path the structure answers for, with
    ``stored``, the leaf (a path of one state) or graph entry at its end. The share is the
    number of graph entries that two or more paths end in, divided by the number of graph
    entries (0 when there are none). The reference is
    :func:`fest.structures.factored_est.conflation_share` of the structure, on ``n_cases``
    seeded random structures of diverging histories (a third of them in mode "exact",
    share 0), plus one without graph entries and one holding a single history.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.

    Examples
    --------
    >>> from collections import Counter
    >>> def share(continuations):
    ...     paths = Counter(c.stored for c in continuations if len(c.states) > 1)
    ...     return sum(k >= 2 for k in paths.values()) / len(paths) if paths else 0.0
    >>> check_conflation_share_fn(share)
    [correct] conflation share: the share of conflated entries of 22 structures
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    structures = [_random_fest(rng, "exact" if i % 3 == 2 else "thesis") for i in range(n)]
    for histories in ([History([(0, 0), (1, 0)], [0], [1.0])],
                      [History([(0, 0), (1, 0), (1, 1), (0, 0)], [0, 0, 0], [0.0, 0.0, 1.0])]):
        f = FactoredEST(Settings())
        for h in histories:
            f.add_history(h)
        structures.append(f)
    labels = [f"random structure {i + 1} (mode {s.mode})" for i, s in enumerate(structures)]
    labels[n:] = ["a structure without graph entries", "a single history"]
    cases = []
    for label, f in zip(labels, structures, strict=True):
        paths = list(f.continuations())
        per_entry: dict[object, int] = {}
        for c in paths:
            per_entry[c.stored] = per_entry.get(c.stored, 0) + 1
        entries = [c.stored for c in paths if len(c.states) > 1]
        expected = conflation_share(f)
        cases.append(Case(label, (list(paths),), expected, {
            "give a share in [0, 1], not a percentage": 100 * expected if expected else None,
            "count graph entries only: a path of one state ends in a leaf, not an entry":
                sum(k >= 2 for k in per_entry.values()) / len(per_entry),
            "divide by the number of graph entries": sum(
                per_entry[e] >= 2 for e in set(entries)) if expected else None,
            "that is the share of entries that stand for a single path": 1 - expected,
            "count entries, not state paths: an entry that three paths end in is one "
            "conflated entry": sum(per_entry[e] >= 2 for e in entries) / len(entries)
                if entries else None,
            "two paths already make an entry conflated": sum(
                per_entry[e] > 2 for e in set(entries)) / len(set(entries))
                if entries else None,
        }))
    return check_function(
        "conflation share", share, cases,
        usage="call it as share(continuations) and return a number in [0, 1]",
        read=_read_share, same=lambda got, want: abs(got - want) <= 1e-9,
        what="the conflation share",
        otherwise="none of the usual slips explains it: list the paths of a two-history "
                  "structure by hand and compare",
        passed=f"the share of conflated entries of {n + 2} structures",
        errors={ZeroDivisionError: "a structure without graph entries has share 0"})


def _pruned_after(xi_decay: float, threshold: float) -> int:
    """Updates until a leaf inserted once is pruned, by the library's decay (Alg. 15)."""
    tree = InitialStateTree(1)
    tree.insert((0,), R=0.0, alpha=1.0)
    n = 0
    while len(tree):
        n += 1
        tree.decay(xi_decay, threshold)
    return n


def check_decays_until_pruned_fn(decays_until_pruned: Callable[[float, float], object],
                                 n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: write ``decays_until_pruned(xi_decay, threshold)``, the number of updates
    after which a leaf inserted once (xi = 1) is pruned (Alg. 15: xi falls below the
    threshold).

    The reference decays a one-leaf :class:`~fest.structures.initial_tree.InitialStateTree`
    until the leaf is gone, on ``n_cases`` seeded random pairs plus a threshold that ``xi``
    hits exactly.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.

    Examples
    --------
    >>> def decays_until_pruned(xi_decay, threshold):
    ...     n, xi = 0, 1.0
    ...     while xi >= threshold:
    ...         n, xi = n + 1, xi * xi_decay
    ...     return n
    >>> check_decays_until_pruned_fn(decays_until_pruned)
    [correct] decays until pruned: the first update with xi < threshold on 21 cases
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    pairs = [(float(rng.choice([0.5, 0.8, 0.9, 0.95, 0.99])),
              float(rng.choice([0.3, 0.1, 0.05, 0.01]))) for _ in range(n)] + [(0.5, 0.25)]
    cases = []
    for i, (decay, threshold) in enumerate(pairs):
        expected = _pruned_after(decay, threshold)
        ratio = math.log(threshold) / math.log(decay)
        cases.append(Case(f"case {i + 1} (xi_decay {decay:g}, threshold {threshold:g})",
                          (decay, threshold), expected, {
                              "off by one: count the update after which xi is below the "
                              "threshold": expected - 1,
                              "one update too many: the leaf goes at the first update "
                              "that leaves xi below the threshold": expected + 1,
                              "the ratio of the two logarithms is upside down":
                                  round(1 / ratio) if ratio else None,
                          }))
    return check_function(
        "decays until pruned", decays_until_pruned, cases,
        usage="call it as decays_until_pruned(xi_decay, threshold) and return a whole number",
        read=read_whole, what="the number of updates until the leaf is pruned",
        otherwise="none of the usual slips explains it: decay a weight of 1 by hand a few "
                  "times and count",
        passed=f"the first update with xi < threshold on {n + 1} cases")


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

    Examples
    --------
    >>> def add_state_diff(graph, S):
    ...     if not S:
    ...         graph.setdefault((), set())
    ...     for i, pair in enumerate(S):
    ...         graph.setdefault(pair, set())
    ...         if i + 1 < len(S):
    ...             graph[pair].add(S[i + 1])
    ...             graph.setdefault(S[i + 1], set())
    ...     return graph
    >>> check_add_state_diff(add_state_diff)
    [correct] ADD-STATE-DIFF: the nodes and links of Alg. 9 on 23 graphs
    >>> check_add_state_diff(lambda graph, S: graph).hint[:28]
    'your graph did not change: a'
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


class SequenceStub:
    """What Alg. 14 reads of an EST or Factored-EST: ``actions_at(state)``, here fixed.

    Parameters
    ----------
    choices : sequence of (int, float)
        The root choices ``(action, R)`` whose continuation contains the state, sorted by
        R descending (ties by action); empty when no stored sequence applies.

    Examples
    --------
    >>> SequenceStub([(2, 5.0), (0, 1.0)]).actions_at((3, 1))
    [(2, 5.0), (0, 1.0)]
    """

    def __init__(self, choices: Sequence[tuple[int, float]]) -> None:
        self.choices = [(int(a), float(R)) for a, R in choices]

    def actions_at(self, state: tuple[int, ...]) -> list[tuple[int, float]]:
        """The root choices ``[(action, R), ...]`` for ``state`` (the same for every state)."""
        return list(self.choices)


class _Scripted:
    """A stand-in generator: ``random()`` returns ``u``, ``integers(n)`` returns ``k`` and
    records ``n``, so that every branch of a policy can be enumerated with its weight."""

    def __init__(self, u: float, k: int) -> None:
        self.u, self.k, self.n = u, k, 0

    def random(self) -> float:
        return self.u

    def integers(self, n: int) -> int:
        self.n = int(n)
        return self.k


Outcome = tuple[int, bool]


def _policy_distribution(policy: Callable[[_Scripted], Choice], epsilon: float
                         ) -> dict[Outcome, float]:
    """The exact distribution of ``policy(rng)`` over (action, meta), by enumeration."""
    out: dict[Outcome, float] = {}
    for u, weight in ((0.0, epsilon), (1.0, 1.0 - epsilon)):
        if weight == 0:
            continue
        first = _Scripted(u, 0)
        choice = policy(first)
        draws = max(first.n, 1)
        for k in range(draws):
            c = policy(_Scripted(u, k)) if k else choice
            key = (c.action, c.meta)
            out[key] = out.get(key, 0.0) + weight / draws
    return out


def _greedy_variant(values: list[float], rng: _Scripted, mistake: str) -> int:
    best = [i for i, v in enumerate(values) if v == max(values)]
    return best[0] if mistake == "argmax" or len(best) == 1 else best[rng.integers(len(best))]


def _feg_variant(choices: list[tuple[int, float]], q: list[float], epsilon: float,
                 mistake: str) -> dict[Outcome, float]:
    """The exact distribution of a usual ``mistake`` of factored epsilon-greedy."""
    def policy(rng: _Scripted) -> Choice:
        values, meta = list(q), None
        if choices and mistake != "no meta":
            meta = choices[-1] if mistake == "lowest R" else choices[0]
            values.append(meta[1])
        explore = rng.random() < (1 - epsilon if mistake == "inverted" else epsilon)
        if mistake == "never explore":
            explore = False
        if explore:
            k = rng.integers(len(q) if mistake == "explore primitives" else len(values))
        else:
            k = _greedy_variant(values, rng, mistake)
        if meta is not None and k == len(q):
            return Choice(meta[0], True, meta[1])
        return Choice(k, False, values[k])
    return _policy_distribution(policy, epsilon if mistake != "inverted" else 1 - epsilon)


_FEG_HINTS = {
    "no meta": "the meta-action a_M is missing: when actions_at(state) is not empty, its "
               "first choice is one more candidate, valued by its R",
    "lowest R": "a_M is the root choice with the largest R: actions_at lists them by R, "
                "largest first",
    "never explore": "with probability epsilon pick a candidate uniformly at random",
    "inverted": "explore with probability epsilon, not 1 - epsilon",
    "explore primitives": "the random branch draws from the |A| + 1 candidates: a_M "
                          "included",
    "argmax": "ties among the best candidates are broken uniformly at random, not by the "
              "first one",
}


def _sample(fn: Callable[..., object], state: tuple[int, ...], structure: SequenceStub,
            q: np.ndarray, epsilon: float, seed: int, draws: int) -> dict[Outcome, float]:
    """The share of each (action, meta) in ``draws`` calls of the student's ``fn``."""
    rng = np.random.default_rng(seed)
    counts: dict[Outcome, int] = {}
    for _ in range(draws):
        out = fn(state, structure, q.copy(), epsilon, rng)
        if isinstance(out, Choice):
            key = (out.action, out.meta)
        elif isinstance(out, tuple) and len(out) == 2 and is_int(out[0]):
            key = (int(out[0]), bool(out[1]))
        else:
            raise TypeError(f"return (action, meta), got {out!r}")
        counts[key] = counts.get(key, 0) + 1
    return {k: c / draws for k, c in counts.items()}


def _same_distribution(got: dict[Outcome, float], want: dict[Outcome, float]) -> bool:
    """Same support, and every share within 0.05 of its probability (about 4.5 standard
    errors at 2,000 draws)."""
    return set(got) == {k for k, p in want.items() if p > 0} and \
        all(abs(got[k] - p) <= 0.05 for k, p in want.items() if p > 0)


def check_factored_epsilon_greedy(policy: Callable[..., object], n_cases: int = 12,
                                  seed: int = 0, draws: int = 2000) -> Verdict:
    """Exercise: write ``policy(state, structure, q_values, epsilon, rng)``, FACTORED-epsilon-
    GREEDY (Alg. 14), returning ``(action, meta)``.

    The candidates are the primitive actions, valued ``q_values[a]``, plus the meta-action
    a_M when ``structure.actions_at(state)`` is not empty: its first ``(action, R)``,
    valued R. With probability ``epsilon`` a candidate is drawn uniformly (a_M included),
    otherwise one of largest value, ties uniformly; ``meta`` says whether a_M was chosen.
    The structure is a :class:`SequenceStub`. The check draws ``draws`` times with a seeded
    ``rng`` on each of ``n_cases`` random cases plus two edge cases (no stored sequence;
    a_M tied with the best primitive), and compares the shares of each (action, meta) with
    the exact distribution of :func:`fest.learning.policies.factored_epsilon_greedy`.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` or ``draws`` is not an integer >= 1.

    Examples
    --------
    >>> def policy(state, structure, q_values, epsilon, rng):
    ...     values = list(q_values)
    ...     choices = structure.actions_at(state)
    ...     if choices:
    ...         values.append(choices[0][1])
    ...     if rng.random() < epsilon:
    ...         k = int(rng.integers(len(values)))
    ...     else:
    ...         best = [i for i, v in enumerate(values) if v == max(values)]
    ...         k = best[int(rng.integers(len(best)))]
    ...     if k == len(q_values):
    ...         return choices[0][0], True
    ...     return k, False
    >>> check_factored_epsilon_greedy(policy)
    [correct] factored epsilon-greedy: (action, meta) drawn as by Alg. 14 on 14 cases
    """
    n = check_int("n_cases", n_cases, minimum=1)
    check_int("draws", draws, minimum=1)
    rng = np.random.default_rng(seed)
    settings = []
    for _ in range(n):
        A = int(rng.integers(2, 5))
        q = rng.integers(-2, 3, size=A).astype(float)
        choices = sorted({(int(rng.integers(A)), float(rng.integers(-2, 4)))
                          for _ in range(int(rng.integers(0, 4)))}, key=lambda c: (-c[1], c[0]))
        settings.append((choices, q, float(rng.choice([0.0, 0.2, 0.5, 1.0]))))
    settings += [([], np.array([1.0, 3.0, 0.0]), 0.3),
                 ([(0, 3.0), (2, 1.0)], np.array([1.0, 3.0, 0.0]), 0.3)]
    labels = [f"random case {i + 1}" for i in range(n)] + ["no stored sequence",
                                                           "a_M tied with the best action"]
    cases = []
    for i, (label, (choices, q, epsilon)) in enumerate(zip(labels, settings, strict=True)):
        stub = SequenceStub(choices)
        want = _policy_distribution(
            lambda r, stub=stub, q=q, e=epsilon: factored_epsilon_greedy(
                (0,), stub, q, e, r, check=False), epsilon)  # type: ignore[arg-type]
        cases.append(Case(f"{label} (Q {q.tolist()}, actions_at {choices}, epsilon "
                          f"{epsilon:g})", (policy, (0,), stub, q, epsilon, seed + i, draws),
                          want, {hint: _feg_variant(choices, q.tolist(), epsilon, key)
                                 for key, hint in _FEG_HINTS.items()}))
    return check_function(
        "factored epsilon-greedy", _sample, cases,
        usage="call it as policy(state, structure, q_values, epsilon, rng) and return "
              "(action, meta)",
        read=lambda out, case: out, same=_same_distribution,
        what="the distribution of Alg. 14",
        otherwise="the shares of (action, meta) differ from Alg. 14's, and none of the usual "
                  "slips explains it: follow each branch (explore, greedy, ties, a_M) by hand "
                  "on one case",
        passed=f"(action, meta) drawn as by Alg. 14 on {n + 2} cases")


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

    Examples
    --------
    >>> def contains(graph, ends, S):
    ...     labels = list(S) or [()]
    ...     return (all(x in graph for x in labels)
    ...             and all(labels[i + 1] in graph[labels[i]] for i in range(len(labels) - 1))
    ...             and labels[-1] in ends)
    >>> check_contains_fn(contains)
    [correct] containment test: Sec. 3.2's rule on 20 graphs (every stored set, its tails and ...
    >>> check_contains_fn(lambda graph, ends, S: True).passed
    False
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
