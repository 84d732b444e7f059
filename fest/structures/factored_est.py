"""Factored Extended Sequence Tree (thesis Sec. 3.3, Alg. 12, 13, 15; Fig. 3.3).

A Factored-EST is ``<D, N, E>``: the root's children are decision trees of initial
states (:class:`~fest.structures.initial_tree.InitialStateTree`), every deeper node is a state
difference graph (:class:`~fest.structures.diff_graph.DifferenceGraph`), and every edge carries an
action and its eligibility psi. The edge ``a_i`` leads to the node that holds state
``s_i`` (the state in which ``a_i`` is taken): the decision tree holds ``s_1``, the
graph at depth ``i`` holds ``diff(i)``, the change from ``s_{i-1}`` to ``s_i``.

Two linking modes (docs/internals.md#modes, docs/ambiguities.md#linking-modes):

- ``"thesis"``: every entry links to the leaf of the history's initial state, as the
  thesis does. A stored continuation can then stand for several concrete state paths.
- ``"exact"``: every entry links to its predecessor (the leaf at depth 2, the entry of
  the parent graph deeper) and is keyed by its whole difference set, so every stored
  continuation is one concrete state path. The key costs ``|S| - 1`` extra references
  for difference sets of two or more variables (``size(detail=True)["entry_diffs"]``).

It has the interface of :class:`fest.structures.est.ExtendedSequenceTree` (docs/internals.md).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Iterator, Mapping, Sequence
from functools import partial
from typing import Any

import networkx as nx

from fest.checks import check_int, is_int
from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidSettingsError,
    InvalidStateError,
)
from fest.settings import Settings
from fest.structures.decay import Saved, restore
from fest.structures.delta_starts import DeltaStarts, StartRecords
from fest.structures.diff_graph import EMPTY, DifferenceGraph, Entry
from fest.structures.factored_parts import (
    Continuation,
    DiffNode,
    FactoredCursor,
    LazyEntry,
    LazyLeaf,
    TreeNode,
    children_containing,
    conflation_counts,
    continuations,
    next_link,
)
from fest.structures.history import (
    History,
    ProbableHistories,
    check_history,
    history_diff,
)
from fest.structures.initial_tree import InitialStateTree, Leaf, StoredValue
from fest.structures.packed import PackedFactoredEST
from fest.structures.sequence import Node, SequenceBase

__all__ = ["MODES", "STARTS", "FactoredEST", "conflation_share"]

#: Linking modes of difference-graph entries.
MODES = ("thesis", "exact")
#: Stores of the initial states of the root children: the thesis' decision trees (Sec. 3.1),
#: or delta-coded records (:mod:`fest.structures.delta_starts`, beyond the thesis).
STARTS = ("tree", "delta")

State = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]


class FactoredEST(SequenceBase):
    """Factored Extended Sequence Tree (Alg. 12 add, Alg. 15 update).

    Parameters
    ----------
    settings : Settings
        Uses ``alpha``, ``gamma``, ``psi_decay``, ``xi_decay``, ``psi_threshold`` and
        ``xi_threshold``.
    mode : {"thesis", "exact"}
        How entries are linked (module docstring).
    variables : sequence of Variable, optional
        The domain's variables (``name``, ``values``): states are checked against them
        and :meth:`to_networkx` shows their labels. Without them the number of variables
        is ``n_variables``, or fixed by the first history.
    decay_mode : {"eager", "lazy"}
        "eager" (the reference, default) multiplies every psi and xi at each update, as
        Alg. 15 reads. "lazy": each value decays on read and :meth:`update` removes only
        what expires, with what it alone reached (O(items expiring), not O(size)); the same
        structure (docs/internals.md#decay).
    n_variables : int, optional
        The number of variables when ``variables`` are not given.
    starts : {"tree", "delta"}
        How the initial states of the root children are stored: "tree" (default), the
        decision trees of Sec. 3.1; "delta" (beyond the thesis), as delta-coded records
        shared by the root children, each a link to the record of the episode's previous
        state plus that step's difference set (:mod:`fest.structures.delta_starts`), and
        graph labels counted as one interned reference. The same answers (``actions_at``,
        cursors, stored values) in fewer units when there are many variables
        (docs/internals.md#delta-starts).

    Raises
    ------
    InvalidSettingsError
        If ``settings`` is not a Settings, ``mode`` is not one of :data:`MODES`,
        ``decay_mode`` not one of :data:`DECAY_MODES` or ``starts`` not one of :data:`STARTS`.
    InvalidModelError
        If ``n_variables`` is not an integer >= 1 or not the number of ``variables``.

    See Also
    --------
    fest.structures.est.ExtendedSequenceTree : the unfactored tree (Alg. 5), with the same
        read API.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> f = FactoredEST(Settings(gamma=0.5))
    >>> f.add_history(History([(0, 0), (1, 0), (1, 1), (0, 0)], [2, 0, 1], [0.0, 0.0, 8.0]))
    >>> f.actions_at((0, 0))
    [(2, 2.0)]
    >>> cursor = f.activate((0, 0), 2)
    >>> cursor.next_action((1, 0)), cursor.next_action((1, 1)), cursor.next_action((0, 0))
    (0, 1, None)
    >>> f.size(detail=True)
    {'edges': 9, 'tree_edges': 4, 'leaves': 2, 'graph_nodes': 4, 'graph_links': 0, \
'entries': 6, 'entry_diffs': 0}
    """

    def __init__(self, settings: Settings, mode: str = "thesis",
                 variables: Sequence[Any] | None = None, decay_mode: str = "eager",
                 n_variables: int | None = None, starts: str = "tree") -> None:
        super().__init__(settings, decay_mode)
        if mode not in MODES:
            raise InvalidSettingsError(f"mode must be one of {MODES}, got {mode!r}")
        if starts not in STARTS:
            raise InvalidSettingsError(f"starts must be one of {STARTS}, got {starts!r}")
        self.mode = mode
        self.starts = starts
        self.variables = list(variables) if variables is not None else None
        if n_variables is not None:
            n_variables = check_int("n_variables", n_variables, minimum=1,
                                    error=InvalidModelError)
        if self.variables is not None:
            if n_variables not in (None, len(self.variables)):
                raise InvalidModelError(f"n_variables {n_variables} is not the number of "
                                        f"variables {len(self.variables)}")
            n_variables = len(self.variables)
        self.n_variables = n_variables
        self._sizes = None if self.variables is None else \
            tuple(len(v.values) for v in self.variables)
        self.root: Node[TreeNode] = Node()
        self._labels: dict[tuple[int, ...], tuple[int, ...]] = {}  # interned graph labels
        self._records = StartRecords(self._labels) if starts == "delta" else None
        # units of a graph node: (variable, value), or one reference to an interned label
        self._node_units = 1 if starts == "delta" else 2
        # the entries of every graph: one maker for all graphs, not a closure per graph (the
        # structure tells a lazy entry its node and graph node when it stores it)
        self._new_entry: Any = Entry
        if decay_mode == "lazy":
            self._new_entry = partial(LazyEntry, clock=self._xi)
            # link -> the entries linked to it, removed with it (Alg. 15's LS); a defaultdict
            # makes a link's dict only when its first entry comes (setdefault(link, {})
            # would build a dict at every new entry)
            self._dependents: defaultdict[object, dict[Entry, None]] = defaultdict(dict)

    # -- validation ---------------------------------------------------------------------
    def _check_state(self, state: Sequence[int]) -> State:
        state = tuple(state)
        if self.n_variables is not None and len(state) != self.n_variables:
            raise InvalidStateError(
                f"state {state!r} has {len(state)} values, expected {self.n_variables}")
        sizes = self._sizes
        for i, value in enumerate(state):
            size = sizes[i] if sizes is not None else None
            # the exact-class test spares the common case the slower abstract-type check
            if (value.__class__ is not int and not is_int(value)) or value < 0 \
                    or (size is not None and value >= size):
                expected = f"an index in [0, {size})" if size is not None else "an index >= 0"
                raise InvalidStateError(
                    f"state {state!r}: value {value!r} of variable {i} is not {expected}")
        return state

    # -- Alg. 12 ------------------------------------------------------------------------
    def add_history(self, history: History) -> None:
        """FACTORED-EST-ADD-HISTORY (Alg. 12): add one probable pi*-history.

        ``R[i]`` is the discounted return from ``s_i`` (``history.returns(gamma)``,
        with the reward of the step from ``s_i``: docs/ambiguities.md#alg12-rewards); a
        new entry gets the history's ``R[i]`` (line 30 erratum:
        docs/ambiguities.md#alg12-line30). The final state has no action and is not
        stored (line 23 runs to ``t - 1``).

        Parameters
        ----------
        history : History
            One probable history; a history without steps adds nothing.

        Raises
        ------
        InvalidHistoryError
            If ``history`` is not a History.
        InvalidStateError
            If a state does not fit the structure's variables.
        """
        if len(check_history(history)) == 0:
            return
        for state in history.states:
            self._check_new_state(state)
        diffs = [S for _, S, _ in history_diff(history).steps]  # line 2
        self._add_path(history.states, history.actions, diffs,
                       history.returns(self.settings.gamma), range(len(history)))  # lines 3-6

    def add_probable(self, batch: ProbableHistories, k: int) -> None:
        """Alg. 12 on ``batch.history(k)``, reading the batch's work, done once per episode.

        The same structure as ``add_history(batch.history(k))``: the batch's difference sets
        and returns are those of its histories, and every state of its episode is checked
        at the batch's first use by this structure (a bad state anywhere in the episode is
        refused before anything of it is added).

        Raises
        ------
        InvalidHistoryError
            If ``batch`` is not a ProbableHistories or ``k`` not one of its indices.
        InvalidSettingsError
            If the batch's gamma is not ``settings.gamma``.
        InvalidStateError
            If a state of the episode does not fit the structure's variables.
        """
        self._check_batch(batch, k)
        batch.checked(self, self._check_new_state)
        episode = batch.episode
        self._add_path(episode.states, episode.actions, batch.diffs(), batch.returns,
                       batch.paths[k])

    def _check_new_state(self, state: State) -> None:
        """Check a state to be added; the first one fixes the number of variables."""
        self._check_state(state)
        if self.n_variables is None:
            self.n_variables = len(state)

    def _add_path(self, states: Sequence[State], A: Sequence[int], D: Sequence[Diff],
                  G: Sequence[float], path: Sequence[int]) -> None:
        """Alg. 12 lines 7-37 for the steps at positions ``path`` of checked states.

        Step ``j`` takes ``A[p]`` in ``states[p]`` with return ``G[p]`` (``p = path[j]``); the
        difference set into its state is ``D[path[j - 1]]``.
        """
        alpha = self.settings.alpha
        first = path[0]
        a1 = A[first]
        edge = self.root.children.get(a1)
        if edge is not None:  # lines 8-15
            edge.psi += 1.0
        else:  # lines 16-20
            edge = self._link(self.root, a1, self._new_tree())
            self._units += 3
        tree = edge.child.content
        n_before = len(tree)
        if self._records is None:
            units = tree.n_edges + n_before
            leaf = tree.insert(states[first], G[first], alpha, check=False)
            if len(tree) != n_before:
                self._units += 2 * (tree.n_edges + len(tree) - units)
        else:  # the start state as a delta from the episode's previous state
            after = (states[first - 1], D[first - 1]) if first > 0 else None
            leaf = tree.insert(states[first], G[first], alpha, after=after)
            self._units += 3 * (len(tree) - n_before)
        current, link, before = edge.child, leaf, first  # lines 21-22
        # entry_key and next_link of the mode, inlined: this loop runs once per stored step
        exact, lazy = self.mode == "exact", self.decay_mode == "lazy"
        node_units = self._node_units
        for p in path[1:]:  # line 23 (the states s_2 .. s_{t-1})
            a_i, diff = A[p], D[before]
            edge = current.children.get(a_i)
            if edge is not None:  # line 24
                edge.psi += 1.0  # line 25
            else:  # lines 32-36
                edge = self._link(current, a_i, self._new_graph())
                self._units += 3
            graph = edge.child.content
            key = diff if exact else None
            entry = graph.find(diff, link, key, check=False)  # diff: built by state_diff
            if entry is not None:  # lines 26-28 (StoredValue.visit)
                entry.xi += 1.0
                entry.R += alpha * (G[p] - entry.R)
            else:  # line 30 with R[i]
                units = (node_units * len(graph.nodes) + graph.n_links + 3 * graph.n_entries
                         + graph.n_diff_refs)
                entry, created = graph.add(diff, link, G[p], key, check=False)
                self._units += (node_units * len(graph.nodes) + graph.n_links
                                + 3 * graph.n_entries + graph.n_diff_refs - units)
                if not created:  # the last node already held this link: one entry per link
                    entry.visit(G[p], alpha)
                elif lazy:
                    entry.label, entry.node = diff[-1] if diff else EMPTY, edge.child
                    self._dependents[link][entry] = None
            current, before = edge.child, p  # line 37
            if exact:
                link = entry

    def _graph_units(self, graph: DifferenceGraph) -> int:
        """Units of a graph's own items (its counters: O(1))."""
        return (self._node_units * len(graph) + graph.n_links + 3 * graph.n_entries
                + graph.n_diff_refs)

    def _content_units(self, node: TreeNode | DiffNode) -> int:
        """Units of what a node stores besides its edge: tree edges and leaves (with their
        record links under delta-coded starts), or a graph."""
        if isinstance(node, TreeNode):
            leaf_units = 2 if self._records is None else 3
            return 2 * node.content.n_edges + leaf_units * len(node.content)
        return self._graph_units(node.content)

    def _shared_units(self) -> int:
        """Units shared by the whole structure: the records and interned labels of
        delta-coded starts (O(1)); none for decision trees."""
        if self._records is None:
            return 0
        return self._records.n_units + 2 * len(self._labels)

    def _new_tree(self) -> TreeNode:
        """A node holding an empty store of initial states (a decision tree, or delta-coded
        records); its leaves decay lazily if the xi do."""
        n = self.n_variables
        assert n is not None, "fixed by the first history"
        new_leaf: Any = Leaf
        if self.decay_mode == "lazy":
            def new_leaf(state: State, R: float) -> Leaf:
                return LazyLeaf(state, R, self._xi, node)
        store = InitialStateTree(n, new_leaf) if self._records is None else \
            DeltaStarts(n, self._records, new_leaf)
        node = TreeNode(store)
        return node

    def _new_graph(self) -> DiffNode:
        """A node holding an empty difference graph (its entries decay lazily if xi do)."""
        return DiffNode(DifferenceGraph(self._new_entry, self._labels))

    # -- Alg. 15 ------------------------------------------------------------------------
    def update(self) -> None:
        """UPDATE-NODE (Alg. 15) from the root: decay psi and xi, prune.

        Following the prose (docs/ambiguities.md#alg15-order): a decision tree first
        decays its leaves and collects the deleted ones in LS, then its children are
        updated with LS; a
        graph runs UPDATE-GRAPH (Alg. 10) with LS before its children. In mode
        "thesis" every graph below a tree gets that tree's LS; in mode "exact" a graph's
        children get the entries it removed, so deleting a predecessor removes what only
        it reached. A child that stores no state afterwards is removed with its parent
        edge and subtree (lines 9-10).

        With ``decay_mode="lazy"`` the same items are removed (:meth:`_update_lazy`).
        """
        if self.decay_mode == "lazy":
            self._update_lazy()
            return
        s = self.settings
        stack: list[tuple[Node[Any], frozenset[object]]] = [(self.root, frozenset())]
        while stack:  # iterative: paths can be longer than Python's recursion limit
            node, LS = stack.pop()
            for action in sorted(node.children):  # lines 2-3
                edge = node.children[action]
                edge.psi *= s.psi_decay  # line 4
                if edge.psi < s.psi_threshold:  # lines 5-6
                    del node.children[action]
                    self._drop_starts(edge.child)
                    continue
                child_LS = self._update_content(edge.child, LS)  # line 8
                if edge.child.is_empty():  # lines 9-10
                    del node.children[action]
                    continue
                stack.append((edge.child, child_LS))
        # eager decay visits everything anyway
        self._units = self._count()["total"] - self._shared_units()

    def _drop_starts(self, node: TreeNode | DiffNode) -> None:
        """Release the records of a removed root child's leaves (delta-coded starts)."""
        if self._records is not None and isinstance(node, TreeNode):
            for leaf in node.content.leaves():
                node.content.prune(leaf)

    def _update_content(self, node: TreeNode | DiffNode,
                        LS: frozenset[object]) -> frozenset[object]:
        """Decay and prune one node's own states (lines 14-23); return LS for its children.

        A node's emptiness depends on its own states only, so updating the content
        before the children and checking it right away is the order of the prose.
        """
        s = self.settings  # validated: the contents need not check the decay again
        if isinstance(node, TreeNode):  # lines 16-23
            return frozenset(node.content.decay_leaves(s.xi_decay, s.xi_threshold, check=False))
        removed = node.content.update(LS, s.xi_decay, s.xi_threshold, check=False)
        return LS if self.mode == "thesis" else frozenset(removed)

    def _update_lazy(self) -> None:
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
        expired_edges = self._psi.advance()
        expired = self._xi.advance()
        for edge in expired_edges:
            if edge.parent is not None:  # not gone with an ancestor
                self._remove(edge, self._forget)
        changed: dict[int, TreeNode | DiffNode] = {}
        while expired:
            item = expired.pop()
            node = item.node
            if node.removed or not self._holds(node, item):
                continue  # removed already (with its subtree, or as a dependant)
            units = self._content_units(node)
            if isinstance(node, TreeNode):
                node.content.prune(item)
            else:
                node.content.remove(item.label, item)
                self._dependents.get(item.link, {}).pop(item, None)
            self._units += self._content_units(node) - units
            self._xi.forget(item)
            changed[id(node)] = node
            expired.extend(self._dependents.pop(item, {}))
        for node in changed.values():
            if node.removed:
                continue
            if isinstance(node, DiffNode):
                units = self._graph_units(node.content)
                node.content.prune_nodes()
                self._units += self._graph_units(node.content) - units
            if node.is_empty():
                self._remove(node.up, self._forget)

    @staticmethod
    def _holds(node: TreeNode | DiffNode, item: Any) -> bool:
        """True while ``item`` (a lazy leaf of a tree node, or entry of a graph node) is stored."""
        if isinstance(node, TreeNode):
            return node.content.lookup(item.state, check=False) is item
        graph_node = node.content.nodes.get(item.label)
        return graph_node is not None and graph_node.D.get((item.link, item.diff)) is item

    def _forget(self, node: TreeNode | DiffNode) -> None:
        """Take the items of a removed node out of the queue and out of ``_dependents``."""
        self._units -= self._content_units(node)
        if isinstance(node, TreeNode):
            for leaf in node.content.leaves():
                self._xi.forget(leaf)
                self._dependents.pop(leaf, None)
            self._drop_starts(node)
            return
        dependents = self._dependents
        for graph_node in node.content.nodes.values():  # in any order: forgetting commutes
            for entry in graph_node.D.values():
                self._xi.forget(entry)
                dependents.pop(entry, None)
                linked = dependents.get(entry.link)
                if linked is not None:
                    linked.pop(entry, None)

    # -- restoring a saved structure ----------------------------------------------------
    def saved_starts(self) -> tuple[list[tuple[int, ...]], list[tuple[int, tuple]]]:
        """The interned labels and start records, as :meth:`restore_starts` takes them.

        Records are numbered parents first (by chain depth, then state), so that each
        links to an earlier one and equal stores give equal lists whatever their ids.

        Raises
        ------
        InvalidModelError
            If the structure does not use ``starts="delta"``.
        """
        records = self._records
        if records is None:
            raise InvalidModelError("only a structure with starts='delta' has start records")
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
        if self._records is None:
            raise InvalidModelError("only a structure with starts='delta' has start records")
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
        self._records.restore(records)
        for rid in self._records.records():
            self._check_state(self._records.decode(rid))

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
        self._units += self._graph_units(node.content)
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
        units = self._content_units(node)
        leaf = node.content.insert(state, float(R), self.settings.alpha, check=False)
        self._units += self._content_units(node) - units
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
        if (diff is None) != (self.mode == "thesis"):
            raise InvalidModelError(f"an entry with diff {diff!r} is wrong for mode "
                                    f"{self.mode!r}")
        entry = node.content.restore_entry(label, link, float(R), diff)
        self._units += 3 + max(len(diff or ()) - 1, 0)
        restore(entry, "xi", xi)
        if isinstance(entry, LazyEntry):  # the bookkeeping add_history does for a new entry
            entry.label, entry.node = label, node
            self._dependents[link][entry] = None
        return entry

    # -- reading ------------------------------------------------------------------------
    def _nodes(self) -> Iterator[tuple[TreeNode | DiffNode, int]]:
        """Every non-root node with its depth, depth first in action order."""
        stack: list[tuple[TreeNode | DiffNode, int]] = [
            (edge.child, 1) for _, edge in sorted(self.root.children.items(), reverse=True)]
        while stack:
            node, depth = stack.pop()
            yield node, depth
            stack.extend((edge.child, depth + 1)
                         for _, edge in sorted(node.children.items(), reverse=True))

    def size(self, detail: bool = False, memory: bool = False) -> int | dict[str, int]:
        """Stored items by the unit rule (docs/internals.md#size-units).

        An F-EST edge 3 (action, psi, child link); a decision-tree edge 2 (value,
        link); a leaf 2 (xi, R); a graph node 2 (variable, value; also the EMPTY
        node); a link between graph nodes 1; an entry 3 (link, R, xi). Mode "exact"
        adds ``|S| - 1`` references per entry whose key S has two or more variables
        (``entry_diffs``; the last label is the node the entry sits in). The total is a
        counter kept by every insertion and removal (O(1)); the parts are counted by
        walking the structure. With ``starts="delta"`` a graph node is 1 (a reference to
        an interned label), a leaf adds 1 (its record link: ``start_links``), and the
        parts ``start_records`` (a keyframe its k values, a delta record 1 + 1 per changed
        variable) and ``labels`` (2 per interned label) are added
        (docs/internals.md#delta-starts).

        Parameters
        ----------
        detail : bool
            Return the parts instead of the total.
        memory : bool
            With ``detail``: add ``"bytes"``, the deep bytes of the structure
            (:func:`fest.structures.sequence.deep_sizeof`; docs/ambiguities.md#size-bytes).

        Returns
        -------
        int or dict of str to int
        """
        if not detail:
            return self._units + self._shared_units()
        parts = self._count()
        del parts["total"]
        return self._with_bytes(parts) if memory else parts

    def item_counts(self) -> dict[str, int]:
        """The stored items: ``nodes`` (one per edge, below the root), ``tree_edges`` and
        ``leaves`` of the decision trees, ``graph_nodes``, ``links`` and ``entries`` of the
        difference graphs, and the interned ``labels`` (delta starts; 0 otherwise).

        See Also
        --------
        size : the same items in units.
        """
        parts = self._count()
        return {"nodes": parts["edges"] // 3, "tree_edges": parts["tree_edges"] // 2,
                "leaves": parts["leaves"] // 2,
                "graph_nodes": parts["graph_nodes"] // self._node_units,
                "links": parts["graph_links"], "entries": parts["entries"] // 3,
                "labels": len(self._labels)}

    def _count(self) -> dict[str, int]:
        """The units by part and in total, counted item by item (no counter is read)."""
        parts = dict.fromkeys(("edges", "tree_edges", "leaves", "graph_nodes", "graph_links",
                               "entries", "entry_diffs"), 0)
        for node, _ in self._nodes():
            parts["edges"] += 3
            if isinstance(node, TreeNode):
                parts["tree_edges"] += 2 * node.content.count_edges()
                parts["leaves"] += 2 * sum(1 for _ in node.content.leaves())
                continue
            graph = node.content
            parts["graph_nodes"] += self._node_units * len(graph.nodes)
            parts["graph_links"] += sum(len(n.out) for n in graph.nodes.values())
            for _, entry in graph.entries():
                parts["entries"] += 3
                parts["entry_diffs"] += max(len(entry.diff or ()) - 1, 0)
        if self._records is not None:
            parts["start_links"] = parts["leaves"] // 2
            parts["start_records"] = self._records.units()
            parts["labels"] = 2 * len(self._labels)
        return {**parts, "total": sum(parts.values())}

    def actions_at(self, state: Sequence[int]) -> list[tuple[int, float]]:
        """Root choices whose decision tree contains ``state`` (Alg. 14 lines 6-12).

        Returns
        -------
        list of (int, float)
            ``(action, R of the state's leaf)``, by R descending, then action ascending.

        Raises
        ------
        InvalidStateError
            If ``state`` does not fit the structure's variables.
        """
        state = self._check_state(state)
        found = []
        for action, edge in self.root.children.items():
            leaf = edge.child.content.lookup(state, check=False)
            if leaf is not None:
                found.append((action, leaf.R))
        # most states start one sequence or none: nothing to sort (this runs every step)
        return sorted(found, key=lambda p: (-p[1], p[0])) if len(found) > 1 else found

    def activate(self, state: Sequence[int], action: int) -> FactoredCursor:
        """Start following the decision tree reached by ``action`` from ``state`` (Alg. 13).

        Raises
        ------
        InvalidStateError
            If ``state`` does not fit the structure's variables.
        InvalidActionError
            If no root edge ``action`` leads to a tree containing ``state``.
        """
        state = self._check_state(state)
        edge = self.root.children.get(action)
        leaf = edge.child.content.lookup(state, check=False) if edge is not None else None
        if edge is None or leaf is None:
            usable = [a for a, _ in self.actions_at(state)]
            raise InvalidActionError(
                f"no root edge for action {action!r} whose decision tree contains state "
                f"{state}; usable there: {usable}")
        return FactoredCursor(self.mode, edge.child, state, leaf)

    def lookup(self, states: Sequence[Sequence[int]],
               actions: Sequence[int]) -> tuple[float, float] | None:
        """(R, xi) stored for a concrete state path under an action sequence, or None.

        ``actions[i]`` is taken in ``states[i]``; the path is answered when the tree of
        ``actions[0]`` contains ``states[0]`` and every graph ``actions[i]`` contains the
        step to ``states[i]`` (the containment rule of the mode).

        Raises
        ------
        InvalidStateError
            If the lengths differ or are zero, or a state does not fit.
        """
        if len(states) != len(actions) or not states:
            raise InvalidStateError(
                f"lookup needs as many states as actions (>= 1), got {len(states)} states "
                f"and {len(actions)} actions")
        path = [self._check_state(s) for s in states]
        edge = self.root.children.get(actions[0])
        leaf = edge.child.content.lookup(path[0], check=False) if edge is not None else None
        if edge is None or leaf is None:
            return None
        node: TreeNode | DiffNode = edge.child
        link: object = leaf
        stored: StoredValue = leaf
        for i in range(1, len(path)):
            step = {a: (child, entry) for a, child, entry in
                    children_containing(node, path[i - 1], path[i], link, self.mode)}
            if actions[i] not in step:
                return None
            node, stored = step[actions[i]]
            link = next_link(self.mode, link, stored)
        return stored.R, stored.xi

    def pack(self) -> PackedFactoredEST:
        """A compact, read-only copy in flat arrays, with the same read API.

        The copy answers ``actions_at``, ``activate`` (and the cursor's ``next_action``) and
        ``lookup`` exactly as the structure does now (values read now, lazily decayed ones
        decayed), in both modes and with both start stores; ``nbytes`` is its size in bytes
        (docs/internals.md#packed).

        Returns
        -------
        fest.structures.packed.PackedFactoredEST

        Examples
        --------
        >>> f = FactoredEST(Settings())
        >>> f.add_history(History([(0, 0), (1, 0), (1, 1)], [2, 0], [0.0, 1.0]))
        >>> packed = f.pack()
        >>> packed.lookup([(0, 0), (1, 0)], [2, 0]) == f.lookup([(0, 0), (1, 0)], [2, 0])
        True
        """
        return PackedFactoredEST(self)

    def continuations(self) -> Iterator[Continuation]:
        """Every concrete state path the structure answers for (small structures: tests).

        A graph entry is reached from a path ending in ``s`` by every chain of its node
        (:meth:`DifferenceGraph.chains`) that is a real change of ``s`` and matches the
        entry's key. In mode "thesis" the number of paths can grow as a product over the
        depth; :func:`conflation_share` counts them without listing them.
        """
        return continuations(self.root, self.mode)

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
            if isinstance(node, TreeNode):
                for leaf in node.content.leaves():
                    names[leaf] = f"node{len(names) + 1}"
        n_leaves = len(names)
        for node, _ in nodes:
            if isinstance(node, DiffNode):
                for _, entry in node.content.entries():
                    names[entry] = f"e{len(names) - n_leaves + 1}"
        parents: list[Node[Any]] = [self.root, *(node for node, _ in nodes)]
        for parent in parents:
            for action, edge in sorted(parent.children.items()):
                G.add_edge(ids[id(parent)], ids[id(edge.child)], kind="action", action=action,
                           psi=edge.psi)
        for node, depth in nodes:
            fid = ids[id(node)]
            kind = "tree" if isinstance(node, TreeNode) else "graph"
            G.add_node(fid, kind=kind, depth=depth)
            part = node.content.to_networkx(self.variables, names)
            G.update(nx.relabel_nodes(part, lambda n, fid=fid: (fid, n)))
            # a tree is reached through its root, a graph contains all its nodes
            G.add_edges_from(((fid, (fid, n)) for n in (part if kind == "graph" else [()])),
                             kind="contains")
        return G


def conflation_share(structure: FactoredEST) -> float:
    """Share of graph entries that stand for more than one concrete state path.

    An entry stands for every state path that :meth:`FactoredEST.lookup` answers with
    it. Paths are counted per (state, link) and depth, capped at 2, so no path is
    listed. In mode "exact" every entry stands for exactly one path (share 0).

    Parameters
    ----------
    structure : FactoredEST

    Returns
    -------
    float
        In [0, 1]; 0.0 when there are no entries.

    Raises
    ------
    InvalidModelError
        If ``structure`` is not a FactoredEST.

    Examples
    --------
    >>> from fest.structures.history import History
    >>> f = FactoredEST(Settings())
    >>> f.add_history(History([(0, 0), (1, 0), (1, 1), (0, 0)], [0, 0, 0], [0.0] * 3))
    >>> f.add_history(History([(0, 0), (2, 0), (2, 2), (0, 0)], [0, 0, 0], [0.0] * 3))
    >>> conflation_share(f)      # {y:1} and {y:2} each also follow the other history's x
    0.5
    """
    if not isinstance(structure, FactoredEST):
        raise InvalidModelError(f"conflation_share needs a FactoredEST, got {structure!r}")
    conflated, total = conflation_counts(structure.root, structure.mode)
    return conflated / total if total else 0.0
