"""Restoring and exporting a Factored-EST: what loading and drawing need, apart from the
algorithms.

:class:`FactoredIO` is a base of :class:`~fest.structures.factored_est.FactoredEST`: the
restore methods rebuild a saved structure item by item through the structure's own
invariants (:mod:`fest.serialize` calls them), and :meth:`FactoredIO.to_networkx` draws it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import networkx as nx

from fest.checks import is_int
from fest.errors import InvalidModelError
from fest.structures.decay import Saved, restore
from fest.structures.delta_starts import StartRecords
from fest.structures.diff_graph import Entry
from fest.structures.factored_parts import DiffNode, Linking, TreeNode
from fest.structures.initial_tree import Leaf, StoredValue
from fest.structures.sequence import Node

if TYPE_CHECKING:
    from fest.settings import Settings

__all__ = ["FactoredIO"]

Diff = tuple[tuple[int, int], ...]


class FactoredIO:
    """Restore and export methods of :class:`~fest.structures.factored_est.FactoredEST`."""

    # what the structure provides (declared for the type checker)
    mode: str
    n_variables: int | None
    variables: list[Any] | None
    settings: Settings
    root: Node[TreeNode]
    _labels: dict[tuple[int, ...], tuple[int, ...]]
    _records: StartRecords | None
    _units: int
    _linking: Linking
    _book: Any

    _check_state: Callable[[Sequence[int]], tuple[int, ...]]
    _new_tree: Callable[[], TreeNode]
    _new_graph: Callable[[], DiffNode]
    _link: Callable[[Node[Any], int, Any], Any]
    _nodes: Callable[[], Iterator[tuple[TreeNode | DiffNode, int]]]

    def saved_starts(self) -> tuple[list[tuple[int, ...]], list[tuple[int, tuple]]]:
        """The interned labels and start records, as :meth:`restore_starts` takes them.

        Records are numbered parents first (by chain depth, then state), so that each
        links to an earlier one and equal stores give equal lists whatever their ids.

        Raises
        ------
        InvalidModelError
            If the structure does not use ``starts="delta"``.
        """
        records = self._delta_records()
        order = sorted(records.records(),
                       key=lambda rid: (records.depth[rid], records.decode(rid)))
        position = {rid: i for i, rid in enumerate(order)}
        rows = [(position[records.parent[rid]] if records.parent[rid] >= 0 else -1,
                 records.delta[rid]) for rid in order]
        return list(self._labels), rows

    def restore_starts(self, labels: Sequence[tuple[int, ...]],
                       records: Sequence[tuple[int, tuple]]) -> None:
        """Rebuild the interned labels and start records of delta-coded starts (loading).

        Call it on the empty structure, before :meth:`restore_tree`; every record must then
        get a leaf or a record linked to it (:meth:`restore_leaf`).

        Parameters
        ----------
        labels : sequence of tuple
            The interned graph labels (``(variable, value)`` pairs, and ``()``), in the
            order they were interned.
        records : sequence of (int, tuple)
            As :meth:`fest.structures.delta_starts.StartRecords.restore`.

        Raises
        ------
        InvalidModelError
            If the structure does not use ``starts="delta"``, is not empty, or a record
            does not fit (:meth:`~fest.structures.delta_starts.StartRecords.restore`).
        InvalidStateError
            If a record's state does not fit the structure's variables.
        """
        start_records = self._delta_records()
        if self.root.children or self._labels:
            raise InvalidModelError("start records are restored into an empty structure")
        n = self.n_variables
        for label in labels:
            label = tuple(label)
            self._labels.setdefault(label, label)
        for parent, delta in records:
            pairs = [delta] if parent < 0 else delta
            if n is None or any(len(p) != (n if parent < 0 else 2) for p in pairs) \
                    or (parent >= 0 and not all(is_int(p[0]) and 0 <= p[0] < n
                                                for p in pairs)):
                raise InvalidModelError(f"record delta {delta!r} does not fit "
                                        f"{n} variables")
        start_records.restore(records)
        for rid in start_records.records():
            self._check_state(start_records.decode(rid))

    def unlinked_starts(self) -> list[int]:
        """Start records no leaf or record links to: none, except after
        :meth:`restore_starts` while leaves are missing (empty with ``starts="tree"``)."""
        return [] if self._records is None else self._records.unlinked()

    def restore_tree(self, action: int, psi: Saved) -> TreeNode:
        """Rebuild a root edge to an empty decision tree (loading a saved structure).

        Restore :attr:`clock` first under lazy decay, then the tree's leaves
        (:meth:`restore_leaf`) and the nodes below it (:meth:`restore_graph`).

        Raises
        ------
        InvalidModelError
            If the root has an edge ``action`` already, the number of variables is not
            known, or ``psi`` does not fit the decay (:func:`fest.structures.decay.restore`).
        """
        if self.n_variables is None:
            raise InvalidModelError("a decision tree needs n_variables")
        return self._restore_edge(self.root, action, psi, self._new_tree())

    def restore_graph(self, parent: TreeNode | DiffNode, action: int, psi: Saved,
                      links: Mapping[tuple[int, ...], Iterable[tuple[int, ...]]]) -> DiffNode:
        """Rebuild an edge from ``parent`` to a difference graph with its nodes and links.

        ``links`` maps every graph node's label to the labels its links lead to
        (:meth:`DifferenceGraph.restore_nodes`); the entries follow by
        :meth:`restore_entry`.

        Raises
        ------
        InvalidModelError
            If ``parent`` has an edge ``action`` already, a link leads to a label not
            given, or ``psi`` does not fit the decay.
        """
        node = self._new_graph()
        node.content.restore_nodes(links)
        self._restore_edge(parent, action, psi, node)
        self._units += node.content.units
        return node

    def _restore_edge(self, parent: Node[Any], action: int, psi: Saved, child: Any) -> Any:
        if action in parent.children:
            raise InvalidModelError(f"action {action} appears twice under one node")
        restore(self._link(parent, action, child), "psi", psi)
        self._units += 3
        return child

    def restore_leaf(self, node: TreeNode, state: Sequence[int], R: float,
                     xi: Saved) -> Leaf:
        """Rebuild the leaf ``(state, R, xi)`` of a decision tree restored before.

        Raises
        ------
        InvalidStateError
            If ``state`` does not fit the structure's variables.
        InvalidModelError
            If the tree holds ``state`` already, or ``xi`` does not fit the decay.
        """
        state = self._check_state(state)
        if node.content.lookup(state, check=False) is not None:
            raise InvalidModelError(f"leaf {state} appears twice")
        if self._records is not None and self._records.find(state) is None:
            raise InvalidModelError(f"leaf {state} has no start record")
        units = node.content.units
        leaf = node.content.insert(state, float(R), self.settings.alpha, check=False)
        self._units += node.content.units - units
        restore(leaf, "xi", xi)
        return leaf

    def restore_entry(self, node: DiffNode, label: tuple[int, ...], link: StoredValue,
                      diff: Diff | None, R: float, xi: Saved) -> Entry:
        """Rebuild an entry of the graph node ``label`` of a graph restored before.

        Parameters
        ----------
        node : DiffNode
        label : tuple of int
            The graph node holding the entry (the last label of its difference set).
        link : Leaf or Entry
            A leaf (mode "thesis") or the entry of the parent graph (mode "exact"),
            restored before.
        diff : tuple of (int, int) or None
            The entry's whole difference set in mode "exact", None in mode "thesis".
        R : float
        xi : Saved

        Raises
        ------
        InvalidModelError
            If ``diff`` does not fit the mode, the node ``label`` is not in the graph or
            holds the key already, or ``xi`` does not fit the decay.
        """
        if (diff is None) != (self._linking.key(()) is None):
            raise InvalidModelError(f"an entry with diff {diff!r} is wrong for mode "
                                    f"{self.mode!r}")
        graph = node.content
        units = graph.units
        entry = graph.restore_entry(label, link, float(R), diff)
        self._units += graph.units - units
        restore(entry, "xi", xi)
        self._book.entry_stored(self, node, entry, label)  # as Alg. 12 does for a new entry
        return entry

    def _delta_records(self) -> StartRecords:
        """The start records, or InvalidModelError if the structure has none."""
        if self._records is None:
            raise InvalidModelError("only a structure with starts='delta' has start records")
        return self._records

    def to_networkx(self) -> nx.DiGraph:
        """The whole structure as one networkx DiGraph (for drawing and inspection).

        Node ``kind`` is ``"root"``, ``"tree"`` or ``"graph"`` for F-EST nodes (with
        ``depth``), ``"dt"`` for decision-tree internal nodes (``variable``),
        ``"leaf"`` (``state``, ``labels``, ``R``, ``xi``, ``name``) and ``"diff"`` for
        graph nodes (``variable``, ``value``, ``entries``: list of dicts with ``link``,
        ``R``, ``xi`` and in mode "exact" ``diff``). Edge ``kind`` is ``"action"``
        (``action``, ``psi``), ``"value"`` (decision-tree edge: ``value``),
        ``"contains"`` (F-EST node to its tree root or graph nodes) and ``"link"``
        (between graph nodes). Leaves are named ``node1, node2, ...`` and entries
        ``e1, e2, ...`` in depth-first order; entry links use these names.
        """
        G = nx.DiGraph(mode=self.mode)
        G.add_node("root", kind="root", depth=0)
        nodes = list(self._nodes())
        ids = {id(node): f"n{k}" for k, (node, _) in enumerate(nodes, start=1)}
        ids[id(self.root)] = "root"
        names: dict[object, str] = {}
        for node, _ in nodes:  # name every leaf first: entries link to them
            if node.kind == "tree":
                for leaf in node.content.leaves():
                    names[leaf] = f"node{len(names) + 1}"
        n_leaves = len(names)
        for node, _ in nodes:
            if node.kind == "graph":
                for _, entry in node.content.entries():
                    names[entry] = f"e{len(names) - n_leaves + 1}"
        parents: list[Node[Any]] = [self.root, *(node for node, _ in nodes)]
        for parent in parents:
            for action, edge in sorted(parent.children.items()):
                G.add_edge(ids[id(parent)], ids[id(edge.child)], kind="action", action=action,
                           psi=edge.psi)
        for node, depth in nodes:
            fid = ids[id(node)]
            kind = node.kind
            G.add_node(fid, kind=kind, depth=depth)
            part = node.content.to_networkx(self.variables, names)
            G.update(nx.relabel_nodes(part, lambda n, fid=fid: (fid, n)))
            # a tree is reached through its root, a graph contains all its nodes
            G.add_edges_from(((fid, (fid, n)) for n in (part if kind == "graph" else [()])),
                             kind="contains")
        return G
