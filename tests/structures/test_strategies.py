"""The strategy classes and container unit counts the Factored-EST is built from."""

from __future__ import annotations

from types import SimpleNamespace

from fest.settings import Settings
from fest.structures.decay import decay_eagerly
from fest.structures.delta_starts import DeltaStarts, StartRecords
from fest.structures.diff_graph import DifferenceGraph, InternedDifferenceGraph
from fest.structures.factored_est import FactoredEST
from fest.structures.factored_parts import LINKINGS, ExactLinking, ThesisLinking
from fest.structures.history import History
from fest.structures.initial_tree import InitialStateTree


def test_decay_eagerly_multiplies_every_value_and_deletes_those_strictly_below() -> None:
    items = {k: SimpleNamespace(xi=xi) for k, xi in (("a", 1.0), ("b", 0.5), ("c", 0.6))}
    a, b, c = items["a"], items["b"], items["c"]
    # 0.5 * 0.5 = 0.25 < 0.3; 0.6 * 0.5 = 0.3 is not below 0.3 (strict); 1.0 -> 0.5
    assert decay_eagerly(items, 0.5, 0.3) == [b]
    assert list(items) == ["a", "c"] and (a.xi, b.xi, c.xi) == (0.5, 0.25, 0.3)
    assert decay_eagerly(items, 0.5, 0.3) == [a, c] and items == {}  # 0.25, 0.15


def test_a_graph_counts_its_own_units_by_the_unit_rule() -> None:
    for graph, node_units in ((DifferenceGraph(), 2), (InternedDifferenceGraph(), 1)):
        graph.add(((0, 1), (1, 4)), link="l1", R=0.0)            # 2 nodes, 1 link, 1 entry
        graph.add(((0, 1), (1, 4)), link="l2", R=0.0, key=((0, 1), (1, 4)))  # + 1 diff ref
        graph.add((), link="l1", R=0.0)                          # the EMPTY node, 1 entry
        assert graph.units == node_units * 3 + 1 + 3 * 3 + 1


def test_a_start_store_counts_its_own_units() -> None:
    tree = InitialStateTree(2)
    tree.insert((0, 1), 1.0, 0.1)
    tree.insert((0, 2), 1.0, 0.1)  # shares the edge of value 0: 3 edges, 2 leaves
    assert tree.units == 2 * 3 + 2 * 2
    starts = DeltaStarts(2, StartRecords())
    starts.insert((0, 1), 1.0, 0.1)
    starts.insert((1, 1), 1.0, 0.1, after=((0, 1), ((0, 1),)))
    assert starts.units == 3 * 2  # no tree edges; a leaf is xi, R and its record link


def test_the_linking_modes_key_link_and_pass_on_what_they_say() -> None:
    assert LINKINGS == {"thesis": ThesisLinking, "exact": ExactLinking}
    S, leaf, entry, removed = ((0, 1),), object(), object(), [object()]
    LS = frozenset([leaf])
    assert (ThesisLinking.key(S), ThesisLinking.next_link(leaf, entry)) == (None, leaf)
    assert (ExactLinking.key(S), ExactLinking.next_link(leaf, entry)) == (S, entry)
    assert ThesisLinking.child_LS(LS, removed) is LS
    assert ExactLinking.child_LS(LS, removed) == frozenset(removed)


def test_the_structure_size_is_its_edges_plus_its_containers_plus_what_they_share() -> None:
    history = History([(0, 0), (1, 0), (1, 1), (0, 0)], [2, 0, 1], [0.0, 0.0, 8.0])
    for mode in ("thesis", "exact"):
        for starts in ("tree", "delta"):
            for decay_mode in ("eager", "lazy"):
                f = FactoredEST(Settings(), mode=mode, starts=starts, decay_mode=decay_mode)
                f.add_history(history)
                f.add_history(History(history.states[1:], history.actions[1:],
                                      history.rewards[1:]))
                f.update()
                nodes = list(f._nodes())
                shared = f._store_kind.shared_units(f._records, f._labels)
                assert f.size() == (3 * len(nodes) + sum(n.content.units for n, _ in nodes)
                                    + shared)
