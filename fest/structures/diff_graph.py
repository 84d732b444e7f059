"""State difference graphs (thesis Sec. 3.2, Alg. 9, 10; Figs. 3.5, 3.6).

Every Factored-EST node below a decision tree is a :class:`DifferenceGraph`. A graph
node ``<x, v, D>`` carries a *label* ``(x, v)`` (variable index, value index) and a list
``D`` of :class:`Entry` ``(link, R, xi)``. A difference set ``S = ((x1, v1), ..., (xk,
vk))``, sorted by variable index as Alg. 8 builds it, is stored as the chain of nodes
``x1:v1 -> x2:v2 -> ... -> xk:vk`` with its entry in the last node; the empty set has
its own node, labelled :data:`EMPTY`.

Choices (docs/ambiguities.md):

- Labels are unique per graph (Alg. 9 line 4 looks a label up anywhere in the graph,
  so "add a neighbour" at line 11 links to the node of that label, creating it when
  missing).
- Alg. 9 line 10 reads ``i < k`` (docs/ambiguities.md#alg9-line10): with ``i < k - 1``
  the last pair of a difference set is never linked.
- Entries of one node are unique per key: ``(link, None)`` in the thesis' linking, or
  ``(link, S)`` when the caller keys by the whole difference set (Factored-EST mode
  "exact"). Adding a set whose last node already holds the key returns that entry
  (``created=False``) instead of a duplicate that no look-up could tell apart.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from typing import Any

import networkx as nx

from fest.checks import is_int
from fest.errors import InvalidModelError, InvalidStateError
from fest.structures.decay import check_decay, decay_eagerly
from fest.structures.initial_tree import StoredValue, value_label

__all__ = ["EMPTY", "DifferenceGraph", "Entry", "GraphNode", "InternedDifferenceGraph"]

Label = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]

#: Label of the node that stores empty difference sets (an action that changed nothing).
EMPTY: Label = ()


class Entry(StoredValue):
    """An entry ``(l_m, R_m, xi_m)`` of a graph node's list D (Sec. 3.2).

    ``link`` is the decision-tree leaf of the history's initial state (the thesis), or
    the predecessor entry (Factored-EST mode "exact"); ``diff`` is None, or the whole
    difference set in mode "exact", where it is part of the key.
    """

    __slots__ = ("diff", "link")

    def __init__(self, link: object, R: float, diff: Diff | None = None) -> None:
        super().__init__(R, 1.0)
        self.link = link
        self.diff = diff

    def __repr__(self) -> str:
        return f"Entry(R={self.R:g}, xi={self.xi:g}, diff={self.diff})"


class GraphNode:
    """A graph node ``<x, v, D>``: its label, entries D (by key) and outgoing links.

    The labels the links lead to are stored as a tuple in the order the links were made
    (most nodes have one link or none, and a tuple of one costs a quarter of a set);
    :attr:`out` reads them as a set.
    """

    __slots__ = ("D", "_out", "label")

    def __init__(self, label: Label) -> None:
        self.label = label
        self.D: dict[tuple[object, Diff | None], Entry] = {}
        self._out: tuple[Label, ...] = ()

    @property
    def out(self) -> set[Label]:
        """The labels this node's links lead to (a new set)."""
        return set(self._out)


def _check_diff(S: Sequence[Sequence[int]]) -> Diff:
    """``S`` as a difference set sorted by strictly increasing variable index."""
    S = tuple(tuple(pair) for pair in S)
    for i, pair in enumerate(S):
        if len(pair) != 2 or any(not is_int(v) or v < 0 for v in pair):
            raise InvalidStateError(
                f"difference set {S!r} holds {pair!r}, expected (variable, value) indices")
        if i and pair[0] <= S[i - 1][0]:
            raise InvalidStateError(
                f"difference set {S!r} is not sorted by distinct variable indices")
    return S


class DifferenceGraph:
    """A state difference graph (Sec. 3.2): a DAG of labelled nodes with entries.

    Parameters
    ----------
    new_entry : callable, optional
        Makes a new entry as ``new_entry(link, R, key)``; default :class:`Entry`
        (Factored-EST's lazy decay passes an entry type whose xi decays on read).
    labels : dict, optional
        Shared by the graphs of one structure: every label is stored as one tuple object
        for all of them (interned), not one per graph node.

    Notes
    -----
    :meth:`add`, :meth:`find` and :meth:`update` check their arguments unless called with
    ``check=False``, as Factored-EST does at every step with difference sets it built
    (:func:`~fest.structures.history.state_diff`) and settings it has validated already.

    Examples
    --------
    Fig. 3.6 in miniature: two histories with different initial-state links share
    the chain ``0:1 -> 1:4`` and keep separate entries in its last node.

    >>> g = DifferenceGraph()
    >>> e1, created = g.add(((0, 1), (1, 4)), link="node1", R=3.0)
    >>> e4, created = g.add(((0, 1), (1, 4)), link="node4", R=5.0)
    >>> created, sorted(g.nodes), g.nodes[(0, 1)].out
    (True, [(0, 1), (1, 4)], {(1, 4)})
    >>> g.find(((0, 1), (1, 4)), "node4") is e4, g.find(((1, 4),), "node2")
    (True, None)
    >>> g.n_links, g.n_entries
    (1, 2)
    """

    __slots__ = ("_labels", "_n_diff_refs", "_n_entries", "_n_links", "new_entry", "nodes")

    def __init__(self, new_entry: Callable[[object, float, Diff | None], Entry] = Entry,
                 labels: dict[Label, Label] | None = None) -> None:
        self.nodes: dict[Label, GraphNode] = {}
        self.new_entry = new_entry
        # label -> its one shared tuple (interned across the graphs that share this dict)
        self._labels: dict[Label, Label] = {} if labels is None else labels
        # kept by every change, so that a structure's size is O(1) to read
        self._n_links = self._n_entries = self._n_diff_refs = 0

    #: Units of a graph node by the unit rule: its label (variable, value).
    NODE_UNITS = 2

    def __len__(self) -> int:
        """Number of graph nodes."""
        return len(self.nodes)

    @property
    def units(self) -> int:
        """Units of the graph's own items (counters: O(1)): :attr:`NODE_UNITS` a node, 1 a
        link, 3 an entry (link, R, xi) and :attr:`n_diff_refs` (docs/internals.md#size-units)."""
        return (self.NODE_UNITS * len(self.nodes) + self._n_links + 3 * self._n_entries
                + self._n_diff_refs)

    @property
    def n_links(self) -> int:
        """Number of links between graph nodes (a counter; O(1))."""
        return self._n_links

    @property
    def n_entries(self) -> int:
        """Number of entries over all nodes (a counter; O(1))."""
        return self._n_entries

    @property
    def n_diff_refs(self) -> int:
        """References of entry keys beyond their node: ``|S| - 1`` per key S of two or more
        variables (Factored-EST mode "exact"; 0 for entries keyed by their link only)."""
        return self._n_diff_refs

    def _count_entry(self, key: Diff | None, sign: int) -> None:
        self._n_entries += sign
        if key is not None and len(key) > 1:
            self._n_diff_refs += sign * (len(key) - 1)

    def entries(self) -> Iterator[tuple[GraphNode, Entry]]:
        """Every (node, entry) pair, nodes in label order, entries in insertion order."""
        for label in sorted(self.nodes):
            node = self.nodes[label]
            for entry in node.D.values():
                yield node, entry

    def _node(self, label: Label) -> GraphNode:
        node = self.nodes.get(label)
        if node is None:
            label = self._labels.setdefault(label, label)
            node = self.nodes[label] = GraphNode(label)
        return node

    def add(self, S: Sequence[Sequence[int]], link: object, R: float,
            key: Diff | None = None, *, check: bool = True) -> tuple[Entry, bool]:
        """ADD-STATE-DIFF (Alg. 9, with ``i < k`` at line 10): store ``S`` for ``link``.

        Parameters
        ----------
        S : sequence of (int, int)
            The difference set, sorted by increasing variable index; empty for "no change".
        link : object
            The entry's link (compared by identity or equality, used as a dict key).
        R : float
            Discounted return for the new entry (the history's R[i]:
            docs/ambiguities.md#alg12-line30).
        key : tuple or None
            Extra key of the entry: None in the thesis' linking, ``S`` in mode "exact".

        Returns
        -------
        (Entry, bool)
            The entry of ``(link, key)`` in the last node of ``S`` and whether it was
            created (``False``: it existed already, nothing was overwritten).

        Raises
        ------
        InvalidStateError
            If ``S`` is not sorted (variable, value) index pairs with distinct variables
            (unless ``check=False``).
        """
        S = _check_diff(S) if check else S
        nodes, current = self.nodes, None  # line 2
        for label in S:  # line 3
            node = nodes.get(label) or self._node(label)  # lines 4-9
            # line 10, erratum i < k: every pair links to the next, the last included
            if current is not None and label not in current._out:
                current._out += (node.label,)  # line 11
                self._n_links += 1
            current = node
        if current is None:  # lines 14-16
            current = self._node(EMPTY)
        entry = current.D.get((link, key))
        if entry is not None:
            return entry, False
        entry = current.D[(link, key)] = self.new_entry(link, R, key)  # line 18
        self._count_entry(key, 1)
        return entry, True

    def find(self, S: Sequence[Sequence[int]], link: object,
             key: Diff | None = None, *, check: bool = True) -> Entry | None:
        """The entry for ``S`` and ``link`` if the graph contains ``S`` (Sec. 3.2 bullets).

        ``S`` is contained when a node exists for every label, each label's node links
        to the next one, and the last node holds an entry ``(link, ., .)`` (under
        ``key`` as well). The empty set is contained when the :data:`EMPTY` node holds
        the entry.

        Returns
        -------
        Entry or None

        Raises
        ------
        InvalidStateError
            If ``S`` is not sorted (variable, value) index pairs with distinct variables
            (unless ``check=False``).
        """
        nodes, node = self.nodes, None
        for label in (_check_diff(S) if check else S) or (EMPTY,):
            if node is not None and label not in node._out:  # the previous node links here
                return None
            node = nodes.get(label)
            if node is None:
                return None
        return node.D.get((link, key))

    def restore_nodes(self, links: Mapping[Label, Iterable[Label]]) -> None:
        """Rebuild the nodes of an empty graph with their links (loading a saved graph).

        Parameters
        ----------
        links : mapping of label to labels
            Every node's label and the labels its links lead to.

        Raises
        ------
        InvalidModelError
            If the graph has nodes already or a link leads to a label not given.
        InvalidStateError
            If a label is neither :data:`EMPTY` nor a (variable, value) index pair.
        """
        if self.nodes:
            raise InvalidModelError("only an empty graph can be restored")
        for label, out in links.items():
            label = _check_diff((label,))[0] if label != EMPTY else EMPTY
            self._node(label)._out = tuple(dict.fromkeys(tuple(target) for target in out))
            self._n_links += len(self.nodes[label]._out)
        for label, node in self.nodes.items():
            missing = sorted(node.out - self.nodes.keys())
            if missing:
                raise InvalidModelError(f"a link of graph node {label} leads to "
                                        f"{missing}, not stored")

    def restore_entry(self, label: Label, link: object, R: float,
                      key: Diff | None = None) -> Entry:
        """Rebuild one entry ``(link, R, xi 1)`` of the node ``label`` (loading a saved graph).

        Returns
        -------
        Entry
            The new entry (its xi is set by the caller).

        Raises
        ------
        InvalidModelError
            If the graph has no node ``label`` or the node holds the key ``(link, key)``.
        """
        node = self.nodes.get(label)
        if node is None:
            raise InvalidModelError(f"an entry sits in graph node {label}, not stored")
        if (link, key) in node.D:
            raise InvalidModelError(f"an entry repeats a key of graph node {label}")
        entry = node.D[(link, key)] = self.new_entry(link, R, key)
        self._count_entry(key, 1)
        return entry

    def chains(self) -> dict[Label, list[Diff]]:
        """Every difference set the links can spell, by the label of its last node.

        A chain follows links backwards from a node; the node alone is a chain; the
        :data:`EMPTY` node gives the empty set. Used to enumerate what a graph contains.

        Examples
        --------
        >>> g = DifferenceGraph()
        >>> _ = g.add(((0, 1), (1, 2)), link="a", R=0.0)
        >>> g.chains()[(1, 2)]
        [((1, 2),), ((0, 1), (1, 2))]
        """
        into: dict[Label, list[Label]] = {}
        for node in self.nodes.values():
            for target in node._out:
                into.setdefault(target, []).append(node.label)
        result: dict[Label, list[Diff]] = {}
        for label in sorted(self.nodes):
            if label == EMPTY:
                result[label] = [()]
                continue
            found, stack = [], [(label,)]
            while stack:
                chain = stack.pop()
                found.append(chain)
                stack.extend((before, *chain)
                             for before in sorted(into.get(chain[0], ()), reverse=True))
            result[label] = found
        return result

    def to_networkx(self, variables: Sequence[Any] | None = None,
                    names: Mapping[object, str] | None = None) -> nx.DiGraph:
        """The graph as a DiGraph (for drawing): one node per label, one edge per link.

        Nodes have ``kind="diff"``, ``variable`` and ``value`` (labels for people; "" and
        "∅" for :data:`EMPTY`) and ``entries``: a list of dicts ``name``, ``link`` (the
        names of the entry and of its link, from ``names``, else "" and "?"), ``R``,
        ``xi``, and ``diff`` (name -> value label) when the entry is keyed by its set.
        Edges have ``kind="link"``.

        Parameters
        ----------
        variables : sequence of Variable, optional
            Names and value labels (:func:`fest.structures.initial_tree.value_label`).
        names : mapping, optional
            Names of entries and of their links (leaves, or entries in mode "exact").

        Examples
        --------
        >>> g = DifferenceGraph()
        >>> _ = g.add(((0, 1), (1, 4)), link="node1", R=3.0)
        >>> G = g.to_networkx(names={"node1": "node1"})
        >>> list(G.edges), G.nodes[(1, 4)]["entries"][0]["link"]
        ([((0, 1), (1, 4))], 'node1')
        """
        names = names or {}
        G = nx.DiGraph()
        for label in sorted(self.nodes):
            node = self.nodes[label]
            entries = []
            for entry in node.D.values():
                item = {"name": names.get(entry, ""), "link": names.get(entry.link, "?"),
                        "R": entry.R, "xi": entry.xi}
                if entry.diff is not None:
                    item["diff"] = dict(value_label(variables, *p) for p in entry.diff)
                entries.append(item)
            var, value = ("", "∅") if label == EMPTY else value_label(variables, *label)
            G.add_node(label, kind="diff", variable=var, value=value, entries=entries)
        for label in sorted(self.nodes):
            for target in sorted(self.nodes[label]._out):
                G.add_edge(label, target, kind="link")
        return G

    def update(self, LS: Collection[object], xi_decay: float, threshold: float, *,
               check: bool = True) -> list[Entry]:
        """UPDATE-GRAPH (Alg. 10): drop entries linked to LS, decay xi, prune, remove nodes.

        Entries whose link is in ``LS`` are removed (lines 6-8), the others have xi
        multiplied by ``xi_decay`` and are removed below ``threshold`` (lines 9-12);
        then nodes without entries whose every successor is removed are removed, until
        nothing changes (lines 14-32), together with the links into them. The decay is
        :func:`~fest.structures.decay.decay_eagerly`, the rule of every eager structure.

        Parameters
        ----------
        LS : collection
            Links of deleted predecessors (decision-tree leaves, or entries in mode
            "exact"); membership is by ``in``.
        xi_decay, threshold : float
            The decay factor in (0, 1] and the pruning threshold (entries end up
            removed when ``xi < threshold`` after the decay).

        Returns
        -------
        list of Entry
            The removed entries (by LS or by the threshold).

        Raises
        ------
        InvalidSettingsError
            Unless ``check=False``: if :func:`~fest.structures.decay.check_decay` refuses
            the decay or the threshold.
        """
        if check:
            check_decay(xi_decay, threshold, "xi_decay")
        removed = []
        for node in self.nodes.values():  # line 4
            D = node.D
            if LS:  # lines 5-8: the entries linked to a deleted predecessor go, undecayed
                removed += [D.pop(k) for k in [k for k, e in D.items() if e.link in LS]]
            removed += decay_eagerly(D, xi_decay, threshold)  # lines 9-12
        for entry in removed:
            self._count_entry(entry.diff, -1)
        self.prune_nodes()
        return removed

    def remove(self, label: Label, entry: Entry) -> None:
        """Delete ``entry`` from the node ``label`` (lines 6-12 for one entry, no decay).

        Nodes are left in place: :meth:`prune_nodes` removes those that became useless.

        Raises
        ------
        InvalidStateError
            If the node ``label`` does not hold ``entry``.
        """
        node = self.nodes.get(label)
        if node is None or node.D.get((entry.link, entry.diff)) is not entry:
            raise InvalidStateError(f"{entry!r} is not an entry of node {label!r}")
        del node.D[(entry.link, entry.diff)]
        self._count_entry(entry.diff, -1)

    def prune_nodes(self) -> None:
        """UPDATE-GRAPH lines 14-32: remove nodes without entries that reach no entry.

        Starting from the nodes with no entries and no links (lines 14-17), a node without
        entries whose every successor is removed joins them, until nothing changes (lines
        19-29); they go with the links into them (lines 30-32). The nodes that stay are
        those with entries and those linking, through nodes of the graph, to one.
        """
        E = {label for label, node in self.nodes.items()  # lines 2, 14-17
             if not node.D and not node._out}
        grown = bool(E)  # with E empty no node can join it: out <= E means no links
        while grown:  # lines 19-29
            grown = False
            for label, node in self.nodes.items():
                if label in E or node.D:
                    continue
                if all(target in E for target in node._out):  # line 25: H - E is empty
                    E.add(label)
                    grown = True
        for label in E:  # lines 30-32
            self._n_links -= len(self.nodes.pop(label)._out)
        if E:
            for node in self.nodes.values():
                if any(target in E for target in node._out):  # links into them go too
                    before = len(node._out)
                    node._out = tuple(target for target in node._out if target not in E)
                    self._n_links -= before - len(node._out)


class InternedDifferenceGraph(DifferenceGraph):
    """A difference graph whose node labels count as one reference to an interned label.

    The same graph; only the unit rule differs (Factored-EST with delta-coded starts counts
    the interned labels once for the whole structure: docs/internals.md#delta-starts).
    """

    __slots__ = ()
    NODE_UNITS = 1
