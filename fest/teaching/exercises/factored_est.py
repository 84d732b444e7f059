"""Exercise checks of the Factored-EST notebooks (06 and 07).

Decision trees of initial states and Factored-EST sizes (06); decay, pruning and the
conflation of state paths in difference graphs (07).
"""

from __future__ import annotations

from fest.checks import is_int
from fest.errors import InvalidSettingsError
from fest.settings import Settings
from fest.structures.est import ExtendedSequenceTree
from fest.structures.factored_est import FactoredEST, conflation_share
from fest.structures.initial_tree import InitialStateTree
from fest.teaching.exercises.base import Verdict, as_float, not_whole

__all__ = ["check_conflation_share", "check_decays_until_pruned", "check_fest_size",
           "check_tree_edges"]


def check_tree_edges(states, answer: object) -> Verdict:
    """Exercise: edges of the decision tree of initial states holding ``states`` (Sec. 3.1).

    Examples
    --------
    >>> check_tree_edges([(0, 1), (0, 2)], 3)
    [correct] tree edges: 3 edges for 2 states
    """
    name = "tree edges"
    states = [tuple(s) for s in states]
    tree = InitialStateTree(len(states[0]))
    for s in states:
        tree.insert(s, R=0.0, alpha=1.0)
    expected = tree.n_edges
    if not is_int(answer):
        return not_whole(name, answer)
    if answer == expected:
        return Verdict(name, True, f"{expected} edges for {len(tree)} states")
    hint = "walk each state from the root: only the first value where it leaves the tree " \
        "and the values after it need new edges"
    if answer == len(set(states)) * len(states[0]):
        hint = "a shared prefix is stored once: states with the same first values share edges"
    return Verdict(name, False, f"{answer} is not the number of edges", hint)


def check_fest_size(history, answer: object, mode: str = "thesis") -> Verdict:
    """Exercise: the size (units: docs/internals.md#size-units) of a Factored-EST holding one
    history.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> check_fest_size(History([(0, 0), (1, 0), (1, 1)], [0, 1], [0.0, 0.0]), 17)
    [correct] F-EST size: 17 units (edges 6, tree_edges 4, leaves 2, graph_nodes 2, entries 3)
    """
    name = "F-EST size"
    f = FactoredEST(Settings(), mode=mode)
    f.add_history(history)
    parts = f.size(detail=True)
    expected = sum(parts.values())
    if not is_int(answer):
        return not_whole(name, answer)
    if answer == expected:
        shown = ", ".join(f"{k} {v}" for k, v in parts.items() if v)
        return Verdict(name, True, f"{expected} units ({shown})")
    est = ExtendedSequenceTree(Settings())
    est.add_history(history)
    hint = "edge 3, decision-tree edge 2, leaf 2, graph node 2, graph link 1, entry 3"
    if answer == est.size():
        hint = "that is the EST size; F-EST stores differences, not whole states"
    return Verdict(name, False, f"{answer} units is not the size", hint)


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
    if not is_int(answer):
        return not_whole(name, answer)
    if answer == expected:
        return Verdict(name, True, f"a value of 1 falls below {threshold:g} at update {expected}")
    hint = "the smallest n with xi_decay ** n < threshold"
    if abs(answer - expected) == 1:
        hint = "off by one: a leaf is pruned when xi < threshold right after a decay"
    return Verdict(name, False, f"{answer} is not the number of updates", hint)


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
    name = "conflation share"
    expected = conflation_share(structure)
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number in [0, 1], got {answer!r}")
    if abs(value - expected) <= 1e-9:
        return Verdict(name, True, f"{expected:.3g} of the graph entries")
    hint = "count graph entries (not leaves) that answer for two or more state paths, " \
        "divide by all graph entries"
    if 1.0 < value <= 100.0 and abs(value / 100.0 - expected) <= 1e-9:
        hint = "give a share in [0, 1], not a percentage"
    return Verdict(name, False, f"got {value:g}, not the share", hint)
