"""The two stores of a Factored-EST's initial states, as small strategy classes.

``FactoredEST(starts=...)`` names one: :class:`TreeStarts` keeps each root child's initial
states in a decision tree (thesis Sec. 3.1); :class:`DeltaCodedStarts` (beyond the thesis)
keeps them as leaves linked to delta-coded records shared by all root children, and counts
graph labels as one interned reference (docs/internals.md#delta-starts). A start store
says which store and which difference graph a new node holds, which records the structure
shares, and what they add to its size; the stores themselves (their ``units``,
``add_start`` and ``release``) do the rest.
"""

from __future__ import annotations

from collections.abc import Callable

from fest.structures.delta_starts import DeltaStarts, StartRecords
from fest.structures.diff_graph import DifferenceGraph, InternedDifferenceGraph
from fest.structures.initial_tree import InitialStateTree, Leaf, StartStore

__all__ = ["START_STORES", "DeltaCodedStarts", "TreeStarts"]

State = tuple[int, ...]
Labels = dict[tuple[int, ...], tuple[int, ...]]


class TreeStarts:
    """``starts="tree"``: decision trees of initial states, nothing shared."""

    name = "tree"
    #: The difference graph of a node below a tree (a graph node is 2 units).
    graph = DifferenceGraph

    @staticmethod
    def new_records(labels: Labels) -> StartRecords | None:
        """The records the root children share: none."""
        return None

    @staticmethod
    def new_store(n_variables: int, records: StartRecords | None,
                  new_leaf: Callable[[State, float], Leaf]) -> StartStore:
        """An empty decision tree."""
        return InitialStateTree(n_variables, new_leaf)

    @staticmethod
    def shared_units(records: StartRecords | None, labels: Labels) -> int:
        """Units shared by the whole structure: none."""
        return 0

    @staticmethod
    def shared_parts(records: StartRecords | None, labels: Labels,
                     leaf_units: int) -> dict[str, int]:
        """The parts of :meth:`FactoredEST.size` that the store adds: none."""
        return {}


class DeltaCodedStarts:
    """``starts="delta"``: leaves linked to delta-coded records, labels interned."""

    name = "delta"
    #: The difference graph of a node below a tree (a graph node is 1 unit: a reference).
    graph = InternedDifferenceGraph

    @staticmethod
    def new_records(labels: Labels) -> StartRecords | None:
        """The records the root children share (interning their pairs with the labels)."""
        return StartRecords(labels)

    @staticmethod
    def new_store(n_variables: int, records: StartRecords | None,
                  new_leaf: Callable[[State, float], Leaf]) -> StartStore:
        """An empty store of leaves linked to ``records``."""
        assert records is not None, "made by new_records"
        return DeltaStarts(n_variables, records, new_leaf)

    @staticmethod
    def shared_units(records: StartRecords | None, labels: Labels) -> int:
        """The records and the interned labels (2 units each; counters: O(1))."""
        assert records is not None, "made by new_records"
        return records.n_units + 2 * len(labels)

    @staticmethod
    def shared_parts(records: StartRecords | None, labels: Labels,
                     leaf_units: int) -> dict[str, int]:
        """``start_links`` (1 a leaf), ``start_records`` and ``labels``, counted one by one."""
        assert records is not None, "made by new_records"
        return {"start_links": leaf_units // 2, "start_records": records.units(),
                "labels": 2 * len(labels)}


StartStoreKind = type[TreeStarts] | type[DeltaCodedStarts]
#: The start stores by name (``FactoredEST(starts=...)``).
START_STORES: dict[str, StartStoreKind] = {"tree": TreeStarts, "delta": DeltaCodedStarts}
