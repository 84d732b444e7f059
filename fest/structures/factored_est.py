"""Factored Extended Sequence Tree (thesis Sec. 3.3, Alg. 12, 13, 15; Fig. 3.3).

A Factored-EST is ``<D, N, E>``: the root's children are decision trees of initial
states (:class:`~fest.structures.initial_tree.InitialStateTree`), every deeper node is a state
difference graph (:class:`~fest.structures.diff_graph.DifferenceGraph`), and every edge carries an
action and its eligibility psi. The edge ``a_i`` leads to the node that holds state
``s_i`` (the state in which ``a_i`` is taken): the decision tree holds ``s_1``, the
graph at depth ``i`` holds ``diff(i)``, the change from ``s_{i-1}`` to ``s_i``.

Two linking modes (DESIGN.md, THESIS-NOTES 8, docs/ambiguities.md):

- ``"thesis"``: every entry links to the leaf of the history's initial state, as the
  thesis does. A stored continuation can then stand for several concrete state paths.
- ``"exact"``: every entry links to its predecessor (the leaf at depth 2, the entry of
  the parent graph deeper) and is keyed by its whole difference set, so every stored
  continuation is one concrete state path. The key costs ``|S| - 1`` extra references
  for difference sets of two or more variables (``size(detail=True)["entry_diffs"]``).

It has the interface of :class:`fest.structures.est.ExtendedSequenceTree` (docs/internals.md).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx

from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidSettingsError,
    InvalidStateError,
)
from fest.settings import Settings
from fest.structures.decay import DECAYS, DecayedValue, LazyDecay, RawSlots
from fest.structures.diff_graph import EMPTY, DifferenceGraph, Entry
from fest.structures.history import History, history_diff, state_diff
from fest.structures.initial_tree import InitialStateTree, Leaf, StoredValue

__all__ = ["DECAYS", "MODES", "Continuation", "FactoredCursor", "FactoredEST", "conflation_share"]

#: Linking modes of difference-graph entries.
MODES = ("thesis", "exact")

State = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]


class _Edge:
    """An F-EST edge ``<a, psi>`` to a child node."""

    __slots__ = ("child", "psi")

    def __init__(self, child: _Node) -> None:
        self.psi = 1.0
        self.child = child


class _Node:
    """An F-EST node: the root (content None), a decision tree or a difference graph."""

    __slots__ = ("children", "content", "up")

    def __init__(self, content: InitialStateTree | DifferenceGraph | None) -> None:
        self.content = content
        self.children: dict[int, _Edge] = {}
        self.up: _LazyEdge | None = None  # the edge into this node (lazy decay only)

    def is_empty(self) -> bool:
        """True when the node stores no state (Alg. 15 line 9)."""
        if isinstance(self.content, InitialStateTree):
            return len(self.content) == 0
        return self.content.n_entries == 0  # type: ignore[union-attr]


class _LazyEdge(RawSlots, _Edge):
    """An edge whose psi decays on read; it knows its place, for pruning from the queue."""

    __slots__ = ("_clock", "_stamp", "_value", "action", "parent")
    psi = DecayedValue()

    def __init__(self, child: _Node, clock: LazyDecay, parent: _Node, action: int) -> None:
        self._clock, self.parent, self.action = clock, parent, action
        super().__init__(child)


class _LazyLeaf(RawSlots, Leaf):
    """A decision-tree leaf whose xi decays on read (``node``: the F-EST node of its tree)."""

    __slots__ = ("_clock", "_stamp", "_value", "node")
    xi = DecayedValue()

    def __init__(self, state: State, R: float, clock: LazyDecay, node: _Node) -> None:
        self._clock, self.node = clock, node
        super().__init__(state, R)


class _LazyEntry(RawSlots, Entry):
    """A graph entry whose xi decays on read (``node``: its F-EST node; ``label``: its
    graph node)."""

    __slots__ = ("_clock", "_stamp", "_value", "label", "node")
    xi = DecayedValue()

    def __init__(self, link: object, R: float, diff: Diff | None, clock: LazyDecay,
                 node: _Node) -> None:
        self._clock, self.node, self.label = clock, node, None
        super().__init__(link, R, diff)


@dataclass(frozen=True)
class Continuation:
    """One concrete state path the structure answers for, with the stored values at its end.

    ``states[i]`` is the state in which ``actions[i]`` is taken; ``R`` and ``xi`` are
    those of the leaf (one state) or of the entry reached by the last step; ``stored``
    is that leaf or entry.
    """

    states: tuple[State, ...]
    actions: tuple[int, ...]
    R: float
    xi: float
    stored: StoredValue


class FactoredEST:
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
        is fixed by the first history.
    decay : {"eager", "lazy"}
        "eager" (the reference, default) multiplies every psi and xi at each update, as
        Alg. 15 reads. "lazy" stores each value with the update count of its last write,
        decays it on read and prunes from expiry queues (:mod:`fest.structures.decay`), so an update
        costs O(items expiring or removed with them) instead of O(size); it gives the same
        structure, and the same numbers to about 1e-12 relative
        (tests/test_factored_est_lazy.py; docs/ambiguities.md).

    Raises
    ------
    InvalidSettingsError
        If ``settings`` is not a Settings, ``mode`` is not one of :data:`MODES` or
        ``decay`` not one of :data:`DECAYS`.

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
                 variables: Sequence[Any] | None = None, decay: str = "eager") -> None:
        if not isinstance(settings, Settings):
            raise InvalidSettingsError(f"settings must be a fest.Settings, got {settings!r}")
        if mode not in MODES:
            raise InvalidSettingsError(f"mode must be one of {MODES}, got {mode!r}")
        if decay not in DECAYS:
            raise InvalidSettingsError(f"decay must be one of {DECAYS}, got {decay!r}")
        self.settings = settings
        self.mode = mode
        self.decay = decay
        self.variables = list(variables) if variables is not None else None
        self.n_variables = len(self.variables) if self.variables is not None else None
        self.root = _Node(None)
        if decay == "lazy":
            self._psi = LazyDecay(settings.psi_decay, settings.psi_threshold)
            self._xi = LazyDecay(settings.xi_decay, settings.xi_threshold)
            # link -> the entries linked to it, removed with it (Alg. 15's LS)
            self._dependents: dict[object, dict[Entry, None]] = {}

    # -- validation ---------------------------------------------------------------------
    def _check_state(self, state: Sequence[int]) -> State:
        state = tuple(state)
        if self.n_variables is not None and len(state) != self.n_variables:
            raise InvalidStateError(
                f"state {state!r} has {len(state)} values, expected {self.n_variables}")
        for i, value in enumerate(state):
            size = len(self.variables[i].values) if self.variables is not None else None
            if isinstance(value, bool) or not isinstance(value, int) or value < 0 \
                    or (size is not None and value >= size):
                expected = f"an index in [0, {size})" if size is not None else "an index >= 0"
                raise InvalidStateError(
                    f"state {state!r}: value {value!r} of variable {i} is not {expected}")
        return state

    def _key(self, S: Diff) -> Diff | None:
        """The key an entry carries besides its link: None (thesis) or its set S (exact)."""
        return None if self.mode == "thesis" else S

    def _next_link(self, link: object, entry: StoredValue) -> object:
        """The link of the next step's entries: the initial leaf (thesis) or this entry."""
        return link if self.mode == "thesis" else entry

    # -- Alg. 12 ------------------------------------------------------------------------
    def add_history(self, history: History) -> None:
        """FACTORED-EST-ADD-HISTORY (Alg. 12): add one probable pi*-history.

        ``R[i]`` is the discounted return from ``s_i`` (``history.returns(gamma)``,
        with the reward of the step from ``s_i``: THESIS-NOTES 11); a new entry gets
        the history's ``R[i]`` (line 30 erratum, THESIS-NOTES 2). The final state has no
        action and is not stored (line 23 runs to ``t - 1``).

        Parameters
        ----------
        history : History
            One probable history; a history without steps adds nothing.

        Raises
        ------
        InvalidStateError
            If a state does not fit the structure's variables.
        """
        if not isinstance(history, History):
            raise InvalidStateError(
                f"history must be a fest.structures.history.History, got {history!r}")
        if len(history) == 0:
            return
        for state in history.states:
            self._check_state(state)
        if self.n_variables is None:
            self.n_variables = len(history.states[0])
        alpha = self.settings.alpha
        h = history_diff(history)  # line 2
        R = history.returns(self.settings.gamma)  # lines 3-6
        a1 = history.actions[0]
        edge = self.root.children.get(a1)
        if edge is not None:  # lines 8-15
            edge.psi += 1.0
        else:  # lines 16-20
            edge = self.root.children[a1] = self._new_edge(self.root, a1, tree=True)
        leaf = edge.child.content.insert(h.initial, R[0], alpha)  # type: ignore[union-attr]
        current, link = edge.child, leaf  # lines 21-22
        for i in range(1, len(history)):  # line 23 (0-based: states s_2 .. s_{t-1})
            a_i, S = history.actions[i], h.steps[i - 1][1]
            edge = current.children.get(a_i)
            if edge is not None:  # line 24
                edge.psi += 1.0  # line 25
            else:  # lines 32-36
                edge = current.children[a_i] = self._new_edge(current, a_i, tree=False)
            graph: DifferenceGraph = edge.child.content  # type: ignore[assignment]
            key = self._key(S)
            entry = graph.find(S, link, key)
            if entry is not None:  # lines 26-28
                entry.visit(R[i], alpha)
            else:  # line 30 with R[i]
                entry, created = graph.add(S, link, R[i], key)
                if not created:  # the last node already held this link: one entry per link
                    entry.visit(R[i], alpha)
                elif self.decay == "lazy":
                    entry.label = S[-1] if S else EMPTY
                    self._dependents.setdefault(link, {})[entry] = None
            current, link = edge.child, self._next_link(link, entry)  # line 37

    def _new_edge(self, parent: _Node, action: int, tree: bool) -> _Edge:
        """A new edge (psi 1) to a new node holding an empty decision tree or graph."""
        if self.decay == "eager":
            content = InitialStateTree(self.n_variables) if tree else DifferenceGraph()
            return _Edge(_Node(content))
        node = _Node(None)
        if tree:
            node.content = InitialStateTree(
                self.n_variables, lambda state, R: _LazyLeaf(state, R, self._xi, node))
        else:
            node.content = DifferenceGraph(
                lambda link, R, key: _LazyEntry(link, R, key, self._xi, node))
        node.up = _LazyEdge(node, self._psi, parent, action)
        return node.up

    # -- Alg. 15 ------------------------------------------------------------------------
    def update(self) -> None:
        """UPDATE-NODE (Alg. 15) from the root: decay psi and xi, prune.

        Following the prose (THESIS-NOTES 11): a decision tree first decays its leaves
        and collects the deleted ones in LS, then its children are updated with LS; a
        graph runs UPDATE-GRAPH (Alg. 10) with LS before its children. In mode
        "thesis" every graph below a tree gets that tree's LS; in mode "exact" a graph's
        children get the entries it removed, so deleting a predecessor removes what only
        it reached. A child that stores no state afterwards is removed with its parent
        edge and subtree (lines 9-10).

        With ``decay="lazy"`` the same items are removed (:meth:`_update_lazy`).
        """
        if self.decay == "lazy":
            self._update_lazy()
            return
        s = self.settings
        stack: list[tuple[_Node, frozenset[object]]] = [(self.root, frozenset())]
        while stack:  # iterative: paths can be longer than Python's recursion limit
            node, LS = stack.pop()
            for action in sorted(node.children):  # lines 2-3
                edge = node.children[action]
                edge.psi *= s.psi_decay  # line 4
                if edge.psi < s.psi_threshold:  # lines 5-6
                    del node.children[action]
                    continue
                child_LS = self._update_content(edge.child, LS)  # line 8
                if edge.child.is_empty():  # lines 9-10
                    del node.children[action]
                    continue
                stack.append((edge.child, child_LS))

    def _update_content(self, node: _Node, LS: frozenset[object]) -> frozenset[object]:
        """Decay and prune one node's own states (lines 14-23); return LS for its children.

        A node's emptiness depends on its own states only, so updating the content
        before the children and checking it right away is the order of the prose.
        """
        s = self.settings
        if isinstance(node.content, InitialStateTree):  # lines 16-23
            return frozenset(node.content.decay(s.xi_decay, s.xi_threshold))
        removed = node.content.update(LS, s.xi_decay, s.xi_threshold)  # type: ignore[union-attr]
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
            if edge.child.content is not None:  # not gone with an ancestor
                self._remove_edge(edge)
        changed: dict[int, _Node] = {}
        while expired:
            item = expired.pop()
            node = item.node
            if node.content is None or not self._holds(node, item):
                continue  # removed already (with its subtree, or as a dependant)
            if isinstance(item, Leaf):
                node.content.prune(item)  # type: ignore[union-attr]
            else:
                node.content.remove(item.label, item)  # type: ignore[union-attr]
                self._dependents.get(item.link, {}).pop(item, None)
            self._xi.forget(item)
            changed[id(node)] = node
            expired.extend(self._dependents.pop(item, {}))
        for node in changed.values():
            if node.content is None:
                continue
            if isinstance(node.content, DifferenceGraph):
                node.content.prune_nodes()
            if node.is_empty():
                self._remove_edge(node.up)

    @staticmethod
    def _holds(node: _Node, item: StoredValue) -> bool:
        """True while ``item`` is stored in ``node``'s content."""
        if isinstance(item, Leaf):
            return node.content.lookup(item.state) is item  # type: ignore[union-attr]
        graph_node = node.content.nodes.get(item.label)  # type: ignore[union-attr]
        return graph_node is not None and \
            graph_node.D.get((item.link, item.diff)) is item  # type: ignore[attr-defined]

    def _remove_edge(self, edge: _LazyEdge) -> None:
        """Delete ``edge`` and its subtree; forget every item of it in the queues."""
        del edge.parent.children[edge.action]
        stack = [edge]
        while stack:
            e = stack.pop()
            self._psi.forget(e)
            node = e.child
            content = node.content
            items = content.leaves() if isinstance(content, InitialStateTree) else \
                (entry for _, entry in content.entries())  # type: ignore[union-attr]
            for item in items:
                self._xi.forget(item)
                self._dependents.pop(item, None)
                if isinstance(item, Entry):
                    self._dependents.get(item.link, {}).pop(item, None)
            node.content = None  # marks the node (and so its items) as removed
            stack.extend(node.children.values())

    # -- reading ------------------------------------------------------------------------
    def _nodes(self) -> Iterator[tuple[_Node, int]]:
        """Every non-root node with its depth, depth first in action order."""
        stack = [(edge.child, 1) for _, edge in sorted(self.root.children.items(),
                                                      reverse=True)]
        while stack:
            node, depth = stack.pop()
            yield node, depth
            stack.extend((edge.child, depth + 1)
                         for _, edge in sorted(node.children.items(), reverse=True))

    def size(self, detail: bool = False) -> int | dict[str, int]:
        """Stored items by the unit rule of DESIGN.md.

        An F-EST edge 3 (action, psi, child link); a decision-tree edge 2 (value,
        link); a leaf 2 (xi, R); a graph node 2 (variable, value; also the EMPTY
        node); a link between graph nodes 1; an entry 3 (link, R, xi). Mode "exact"
        adds ``|S| - 1`` references per entry whose key S has two or more variables
        (``entry_diffs``; the last label is the node the entry sits in).

        Parameters
        ----------
        detail : bool
            Return the parts instead of the total.

        Returns
        -------
        int or dict of str to int
        """
        parts = dict.fromkeys(("edges", "tree_edges", "leaves", "graph_nodes", "graph_links",
                               "entries", "entry_diffs"), 0)
        for node, _ in self._nodes():
            parts["edges"] += 3
            content = node.content
            if isinstance(content, InitialStateTree):
                parts["tree_edges"] += 2 * content.n_edges
                parts["leaves"] += 2 * len(content)
                continue
            parts["graph_nodes"] += 2 * len(content)  # type: ignore[arg-type]
            parts["graph_links"] += content.n_links  # type: ignore[union-attr]
            parts["entries"] += 3 * content.n_entries  # type: ignore[union-attr]
            if self.mode == "exact":
                parts["entry_diffs"] += sum(max(len(e.diff) - 1, 0)
                                            for _, e in content.entries())  # type: ignore
        return parts if detail else sum(parts.values())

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
            leaf = edge.child.content.lookup(state)  # type: ignore[union-attr]
            if leaf is not None:
                found.append((action, leaf.R))
        return sorted(found, key=lambda p: (-p[1], p[0]))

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
        leaf = edge.child.content.lookup(state) if edge is not None else None  # type: ignore
        if leaf is None:
            usable = [a for a, _ in self.actions_at(state)]
            raise InvalidActionError(
                f"no root edge for action {action!r} whose decision tree contains state "
                f"{state}; usable there: {usable}")
        return FactoredCursor(self, edge.child, state, leaf)  # type: ignore[union-attr]

    def _children_containing(self, node: _Node, state: State, observed: State,
                             link: object) -> list[tuple[int, _Node, StoredValue]]:
        """(action, child, entry) for every child graph containing the step to ``observed``."""
        S = state_diff(state, observed)
        key = self._key(S)
        found = []
        for action, edge in sorted(node.children.items()):
            entry = edge.child.content.find(S, link, key)  # type: ignore[union-attr]
            if entry is not None:
                found.append((action, edge.child, entry))
        return found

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
        leaf = edge.child.content.lookup(path[0]) if edge is not None else None  # type: ignore
        if leaf is None:
            return None
        node, link, stored = edge.child, leaf, leaf  # type: ignore[union-attr]
        for i in range(1, len(path)):
            step = {a: (child, entry) for a, child, entry in
                    self._children_containing(node, path[i - 1], path[i], link)}
            if actions[i] not in step:
                return None
            node, stored = step[actions[i]]
            link = self._next_link(link, stored)
        return stored.R, stored.xi

    def continuations(self) -> Iterator[Continuation]:
        """Every concrete state path the structure answers for (small structures: tests).

        A graph entry is reached from a path ending in ``s`` by every chain of its node
        (:meth:`DifferenceGraph.chains`) that is a real change of ``s`` and matches the
        entry's key. In mode "thesis" the number of paths can grow as a product over the
        depth; :func:`conflation_share` counts them without listing them.
        """
        indexes: dict[int, dict[object, list[tuple[StoredValue, list[Diff]]]]] = {}
        stack: list[tuple[_Node, tuple[State, ...], tuple[int, ...], object, StoredValue]] = [
            (edge.child, (leaf.state,), (a1,), leaf, leaf)
            for a1, edge in sorted(self.root.children.items(), reverse=True)
            for leaf in reversed(list(edge.child.content.leaves()))]  # type: ignore[union-attr]
        while stack:
            node, states, actions, link, stored = stack.pop()
            yield Continuation(states, actions, stored.R, stored.xi, stored)
            for action, edge in sorted(node.children.items(), reverse=True):
                graph: DifferenceGraph = edge.child.content  # type: ignore[assignment]
                if id(graph) not in indexes:
                    indexes[id(graph)] = _graph_index(graph)
                index = indexes[id(graph)]
                for state, entry in reversed(list(_successors(index, states[-1], link))):
                    stack.append((edge.child, (*states, state), (*actions, action),
                                  self._next_link(link, entry), entry))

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
            if isinstance(node.content, InitialStateTree):
                for leaf in node.content.leaves():
                    names[leaf] = f"node{len(names) + 1}"
        n_leaves = len(names)
        for node, _ in nodes:
            if isinstance(node.content, DifferenceGraph):
                for _, entry in node.content.entries():
                    names[entry] = f"e{len(names) - n_leaves + 1}"
        for parent, _ in [(self.root, 0), *nodes]:
            for action, edge in sorted(parent.children.items()):
                G.add_edge(ids[id(parent)], ids[id(edge.child)], kind="action", action=action,
                           psi=edge.psi)
        for node, depth in nodes:
            fid = ids[id(node)]
            content = node.content
            kind = "tree" if isinstance(content, InitialStateTree) else "graph"
            G.add_node(fid, kind=kind, depth=depth)
            part = content.to_networkx(self.variables, names)  # type: ignore[union-attr]
            G.update(nx.relabel_nodes(part, lambda n, fid=fid: (fid, n)))
            # a tree is reached through its root, a graph contains all its nodes
            G.add_edges_from(((fid, (fid, n)) for n in (part if kind == "graph" else [()])),
                             kind="contains")
        return G


def _graph_index(graph: DifferenceGraph) -> dict[object, list[tuple[StoredValue, list[Diff]]]]:
    """Entries of ``graph`` by link, each with the difference sets that reach it."""
    chains = graph.chains()
    index: dict[object, list[tuple[StoredValue, list[Diff]]]] = {}
    for node, entry in graph.entries():
        sets = chains[node.label] if entry.diff is None else [entry.diff]
        index.setdefault(entry.link, []).append((entry, sets))
    return index


def _successors(index: dict[object, list[tuple[StoredValue, list[Diff]]]], state: State,
                link: object) -> Iterator[tuple[State, StoredValue]]:
    """(next state, entry) for every step from ``state`` that the indexed graph contains.

    A difference set is a step from ``state`` only if it changes every variable it
    names (that is how :func:`~fest.structures.history.history_diff` builds it).
    """
    for entry, sets in index.get(link, ()):
        for S in sets:
            if all(state[var] != val for var, val in S):
                nxt = list(state)
                for var, val in S:
                    nxt[var] = val
                yield tuple(nxt), entry


class FactoredCursor:
    """Follows stored sequences while Factored-EST is active (Alg. 13 lines 2-13).

    Made by :meth:`FactoredEST.activate`; :meth:`next_action` is called after every
    step with the observed state.
    """

    def __init__(self, structure: FactoredEST, node: _Node, state: State, leaf: Leaf) -> None:
        self.structure = structure
        self.node: _Node | None = node
        self.state = state
        self.link: object = leaf

    @property
    def active(self) -> bool:
        """False once :meth:`next_action` has returned None."""
        return self.node is not None

    def next_action(self, observed_state: Sequence[int]) -> int | None:
        """The action of the child graph that contains the observed step, largest R first.

        The difference set between the previous and the observed state is looked up in
        the children of the current node (linked to the initial state's leaf in mode
        "thesis", to the previous entry with the whole set in mode "exact"); ties go
        to the smallest action.

        Returns
        -------
        int or None
            The next action, or None when no child contains the step (the cursor is
            then inactive and keeps returning None).

        Raises
        ------
        InvalidStateError
            If ``observed_state`` does not fit the structure's variables.
        """
        observed = self.structure._check_state(observed_state)
        if self.node is None:
            return None
        found = self.structure._children_containing(self.node, self.state, observed, self.link)
        if not found:
            self.node = None
            return None
        action, self.node, entry = max(found, key=lambda f: (f[2].R, -f[0]))
        self.state = observed
        self.link = self.structure._next_link(self.link, entry)
        return action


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
    total = conflated = 0
    for edge in structure.root.children.values():
        start = {(leaf.state, leaf): 1 for leaf in edge.child.content.leaves()}  # type: ignore
        stack = [(edge.child, start)]
        while stack:
            node, counts = stack.pop()
            for child in node.children.values():
                graph: DifferenceGraph = child.child.content  # type: ignore[assignment]
                index = _graph_index(graph)
                per_entry: dict[StoredValue, int] = {}
                nxt: dict[tuple[State, object], int] = {}
                for (state, link), c in counts.items():
                    for new, entry in _successors(index, state, link):
                        per_entry[entry] = min(per_entry.get(entry, 0) + c, 2)
                        k = (new, structure._next_link(link, entry))
                        nxt[k] = min(nxt.get(k, 0) + c, 2)
                total += graph.n_entries
                conflated += sum(c >= 2 for c in per_entry.values())
                stack.append((child.child, nxt))
    return conflated / total if total else 0.0
