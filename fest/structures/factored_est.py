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
Alg. 12 (:meth:`FactoredEST._add_path`) and Alg. 15 (:meth:`FactoredEST._update_node`) are
written once; where the options differ they ask a strategy class: the linking mode
(:mod:`fest.structures.factored_parts`), the start store
(:mod:`fest.structures.factored_starts`) and the decay book
(:mod:`fest.structures.factored_decay`). Restoring and drawing are in
:mod:`fest.structures.factored_io`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, ClassVar

from fest.checks import check_int, is_int
from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidSettingsError,
    InvalidStateError,
)
from fest.settings import Settings
from fest.structures.diff_graph import EMPTY
from fest.structures.factored_decay import FactoredEagerBook, FactoredLazyBook
from fest.structures.factored_io import FactoredIO
from fest.structures.factored_parts import (
    LINKINGS,
    Continuation,
    DiffNode,
    FactoredCursor,
    Linking,
    TreeNode,
    children_containing,
    conflation_counts,
    continuations,
)
from fest.structures.factored_starts import START_STORES
from fest.structures.history import (
    History,
    ProbableHistories,
    check_history,
    check_lookup_path,
    history_diff,
)
from fest.structures.initial_tree import StoredValue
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


class FactoredEST(SequenceBase, FactoredIO):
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
    fest.structures.factored_io.FactoredIO : its restore methods and :meth:`to_networkx`.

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

    BOOKS: ClassVar[Mapping[str, Any]] = {"eager": FactoredEagerBook,
                                          "lazy": FactoredLazyBook}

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
        # the start store (:mod:`fest.structures.factored_starts`): a class, stores nothing
        self._store_kind = START_STORES[starts]
        self._records = self._store_kind.new_records(self._labels)
        # the entries of every graph: one maker for all graphs, not a closure per graph (the
        # decay book tells a lazy entry its node and graph node when it is stored)
        self._book.prepare(self)

    # -- the strategies of the modes (classes: a structure stores none of them) ----------
    @property
    def _linking(self) -> Linking:
        """The linking mode (:class:`~fest.structures.factored_parts.ThesisLinking` or
        :class:`~fest.structures.factored_parts.ExactLinking`)."""
        return LINKINGS[self.mode]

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
        InvalidHistoryError, InvalidSettingsError
            For a bad batch or index, as
            :meth:`fest.structures.est.ExtendedSequenceTree.add_probable`.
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
        key_of, next_link = self._linking.key, self._linking.next_link
        entry_stored, follow = self._book.entry_stored, self._follow
        first = path[0]
        current = follow(self.root, A[first], self._new_tree)  # lines 7-9, 16-17, 19
        store = current.content
        units = store.units
        link = store.add_start(states, D, first, G[first], alpha)  # lines 10-15, 18
        self._units += store.units - units
        before = first  # lines 21-22: L = l, current = d
        for p in path[1:]:  # line 23 (the states s_2 .. s_{t-1})
            diff = D[before]
            node = follow(current, A[p], self._new_graph)  # lines 24-25, 32-33, 35
            graph = node.content
            key = key_of(diff)
            entry = graph.find(diff, link, key, check=False)  # line 26 (diff: by state_diff)
            if entry is None:  # lines 30, 34: ADD-STATE-DIFF, with R[i]
                units = graph.units
                entry, created = graph.add(diff, link, G[p], key, check=False)
                self._units += graph.units - units
                if created:
                    entry_stored(self, node, entry, diff[-1] if diff else EMPTY)
                else:  # the last node already held this link: one entry per link
                    entry.visit(G[p], alpha)
            else:  # lines 27-28
                entry.visit(G[p], alpha)
            current, before = node, p  # line 37
            link = next_link(link, entry)

    def _follow(self, node: Node[Any], action: int, new_child: Callable[[], Any]) -> Any:
        """The child of ``node`` by ``action``: its psi incremented (Alg. 12 lines 9, 25), or
        a new edge ``<action, 1>`` to ``new_child()`` (lines 17, 19, 33, 35)."""
        edge = node.children.get(action)
        if edge is not None:
            edge.psi += 1.0
        else:
            edge = self._link(node, action, new_child())
            self._units += 3
        return edge.child

    def _shared_units(self) -> int:
        """Units shared by the whole structure: the records and interned labels of
        delta-coded starts (O(1)); none for decision trees."""
        return self._store_kind.shared_units(self._records, self._labels)

    def _new_tree(self) -> TreeNode:
        """A node holding an empty store of initial states (a decision tree, or delta-coded
        records); its leaves decay lazily if the xi do."""
        return self._book.new_tree(self)

    def _new_graph(self) -> DiffNode:
        """A node holding an empty difference graph (its entries decay lazily if xi do)."""
        return DiffNode(self._store_kind.graph(self._new_entry, self._labels))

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

        With ``decay_mode="lazy"`` the same items are removed from the expiry queues
        (:class:`~fest.structures.factored_decay.FactoredLazyBook`).
        """
        self._book.update(self)

    def _update_node(self) -> None:
        """UPDATE-NODE (Alg. 15) as listed, eager decay: every psi and xi decays now."""
        s = self.settings  # validated: the contents need not check the decay again
        child_LS = self._linking.child_LS
        stack: list[tuple[Node[Any], frozenset[object]]] = [(self.root, frozenset())]
        while stack:  # iterative: paths can be longer than Python's recursion limit
            node, LS = stack.pop()
            for action in sorted(node.children):  # lines 2-3
                edge = node.children[action]
                edge.psi *= s.psi_decay  # line 4
                child = edge.child
                if edge.psi < s.psi_threshold:  # lines 5-6
                    del node.children[action]
                    child.release()
                    continue
                # line 8: the child's own states first, then (stacked) its children, as the
                # prose orders it (docs/ambiguities.md#alg15-order)
                if child.kind == "graph":  # lines 14-15: UPDATE-GRAPH (Alg. 10) with LS
                    removed = child.content.update(LS, s.xi_decay, s.xi_threshold, check=False)
                    below = child_LS(LS, removed)
                else:  # lines 16-23: the tree's deleted leaves are its children's LS (line 21)
                    below = frozenset(child.content.decay_leaves(s.xi_decay, s.xi_threshold,
                                                                 check=False))
                if child.is_empty():  # lines 9-10
                    del node.children[action]
                    continue
                stack.append((child, below))
        # eager decay visits everything anyway
        self._units = self._count()["total"] - self._shared_units()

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
                "graph_nodes": parts["graph_nodes"] // self._store_kind.graph.NODE_UNITS,
                "links": parts["graph_links"], "entries": parts["entries"] // 3,
                "labels": len(self._labels)}

    def _count(self) -> dict[str, int]:
        """The units by part and in total, counted item by item (no counter is read)."""
        parts = dict.fromkeys(("edges", "tree_edges", "leaves", "graph_nodes", "graph_links",
                               "entries", "entry_diffs"), 0)
        for node, _ in self._nodes():
            parts["edges"] += 3
            if node.kind == "tree":
                parts["tree_edges"] += 2 * node.content.count_edges()
                parts["leaves"] += 2 * sum(1 for _ in node.content.leaves())
                continue
            graph = node.content
            parts["graph_nodes"] += graph.NODE_UNITS * len(graph.nodes)
            parts["graph_links"] += sum(len(n.out) for n in graph.nodes.values())
            for _, entry in graph.entries():
                parts["entries"] += 3
                parts["entry_diffs"] += max(len(entry.diff or ()) - 1, 0)
        parts.update(self._store_kind.shared_parts(self._records, self._labels,
                                                    parts["leaves"]))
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
        check_lookup_path(states, actions)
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
            link = self._linking.next_link(link, stored)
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
