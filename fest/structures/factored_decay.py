"""Decay bookkeeping of a Factored-EST: eager (the thesis) or lazy (expiry queues).

:class:`~fest.structures.factored_est.FactoredEST` writes Alg. 12 and Alg. 15 once and asks
its decay book wherever the two decays differ: which leaves and entries to make, what to
note when an entry is stored, and how an update runs. :class:`FactoredEagerBook` runs
Alg. 15 as listed (:meth:`FactoredEST._update_node`); :class:`FactoredLazyBook` removes the
same items from the expiry queues at O(items expiring) (docs/internals.md#decay).
"""

from __future__ import annotations

from collections import defaultdict
from functools import partial
from typing import Any

from fest.structures.diff_graph import Entry
from fest.structures.factored_parts import DiffNode, LazyEntry, LazyLeaf, TreeNode
from fest.structures.initial_tree import Leaf, StoredValue
from fest.structures.sequence import EagerBook, LazyBook

__all__ = ["FactoredEagerBook", "FactoredLazyBook"]

State = tuple[int, ...]
Label = tuple[int, ...]
#: The structure a book serves (:class:`fest.structures.factored_est.FactoredEST`, which
#: imports this module).
FactoredEST = Any


class FactoredEagerBook(EagerBook):
    """Eager decay: plain leaves and entries, Alg. 15 walks the whole structure."""

    @staticmethod
    def prepare(fest: FactoredEST) -> None:
        """Set up a new structure: one entry maker for all its graphs."""
        fest._new_entry = Entry

    @staticmethod
    def new_tree(fest: FactoredEST) -> TreeNode:
        """A node holding an empty store of initial states."""
        n = fest.n_variables
        assert n is not None, "fixed by the first history"
        return TreeNode(fest._store_kind.new_store(n, fest._records, Leaf))

    @staticmethod
    def entry_stored(fest: FactoredEST, node: DiffNode, entry: Entry, label: Label) -> None:
        """Nothing to note for a new entry."""

    @staticmethod
    def update(fest: FactoredEST) -> None:
        """UPDATE-NODE (Alg. 15) from the root."""
        fest._update_node()


class FactoredLazyBook(LazyBook):
    """Lazy decay: leaves and entries decay on read and know their place; an update removes
    what expires, with what it alone reached."""

    @staticmethod
    def prepare(fest: FactoredEST) -> None:
        """Set up a new structure: the entry maker on the xi clock and the dependants.

        ``_dependents`` maps a link to the entries linked to it, removed with it (Alg. 15's
        LS); a defaultdict makes a link's dict only when its first entry comes.
        """
        fest._new_entry = partial(LazyEntry, clock=fest._xi)
        fest._dependents = defaultdict(dict)

    @staticmethod
    def new_tree(fest: FactoredEST) -> TreeNode:
        """A node holding an empty store whose leaves decay on read and know the node."""
        n = fest.n_variables
        assert n is not None, "fixed by the first history"
        clock = fest._xi

        def new_leaf(state: State, R: float) -> Leaf:
            return LazyLeaf(state, R, clock, node)
        node = TreeNode(fest._store_kind.new_store(n, fest._records, new_leaf))
        return node

    @staticmethod
    def entry_stored(fest: FactoredEST, node: DiffNode, entry: LazyEntry, label: Label) -> None:
        """Tell a new entry its graph node and F-EST node; list it under its link."""
        entry.label, entry.node = label, node
        fest._dependents[entry.link][entry] = None

    @classmethod
    def update(cls, fest: FactoredEST) -> None:
        """Alg. 15 from the expiry queues: remove what the eager update would remove.

        Eager removes, in one update: every edge whose psi falls below its threshold, with
        its subtree; every leaf and entry whose xi does; every entry whose link is removed
        (LS: in mode "thesis" the leaves, found in every graph below their tree; in mode
        "exact" the entries of the parent graph, so removal cascades down a path); the
        graph nodes that reach no entry any more; and every node left without states, with
        its edge and subtree. That set does not depend on the order of the removals, so
        here it is built from what expires: dependants through ``_dependents``, emptiness
        and node pruning checked once for the contents that lost something.
        """
        forget = partial(cls.forget, fest)
        expired_edges = fest._psi.advance()
        expired: list[Any] = fest._xi.advance()
        for edge in expired_edges:
            if edge.parent is not None:  # not gone with an ancestor
                fest._remove(edge, forget)
        dependents = fest._dependents
        changed: dict[int, TreeNode | DiffNode] = {}
        while expired:
            item = expired.pop()
            node = item.node
            if node.removed or not node.holds(item):
                continue  # removed already (with its subtree, or as a dependant)
            units = node.content.units
            node.discard(item)
            dependents.get(item.link, {}).pop(item, None)
            fest._units += node.content.units - units
            fest._xi.forget(item)
            changed[id(node)] = node
            expired.extend(dependents.pop(item, {}))
        for node in changed.values():
            if node.removed:
                continue
            units = node.content.units
            node.tidy()
            fest._units += node.content.units - units
            if node.is_empty():
                fest._remove(node.up, forget)

    @staticmethod
    def forget(fest: FactoredEST, node: TreeNode | DiffNode) -> None:
        """Take the items of a removed node out of the queue and out of ``_dependents``."""
        fest._units -= node.content.units
        dependents = fest._dependents
        item: StoredValue
        for item in node.items():  # in any order: forgetting commutes
            fest._xi.forget(item)
            dependents.pop(item, None)
            linked = dependents.get(item.link)
            if linked is not None:
                linked.pop(item, None)
        node.release()
