"""The parts of a Factored-EST around its algorithms (thesis Sec. 3.3, Alg. 13).

:class:`~fest.structures.factored_est.FactoredEST` (Alg. 12 and 15) is built from these:
its typed nodes (:class:`TreeNode` holds a decision tree of initial states,
:class:`DiffNode` a state difference graph), the leaves and entries whose xi decays on
read, and the reading of stored paths: which child contains an observed step
(:func:`children_containing`), the :class:`FactoredCursor` that follows a sequence while
the structure is active, and the enumeration behind
:meth:`~fest.structures.factored_est.FactoredEST.continuations` and
:func:`~fest.structures.factored_est.conflation_share`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from fest.structures.decay import DecayedValue, LazyDecay, RawSlots
from fest.structures.diff_graph import DifferenceGraph, Entry
from fest.structures.history import state_diff
from fest.structures.initial_tree import InitialStateTree, Leaf, StoredValue
from fest.structures.sequence import Node

__all__ = ["LINKINGS", "Continuation", "DiffNode", "ExactLinking", "FactoredCursor", "FactoredNode",
           "LazyEntry", "LazyLeaf", "ThesisLinking", "TreeNode", "children_containing",
           "conflation_counts", "continuations", "entry_key", "graph_index", "next_link",
           "successors"]

State = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]
#: Entries of one graph by link, each with the difference sets that reach it.
GraphIndex = dict[object, list[tuple[StoredValue, list[Diff]]]]


class FactoredNode(Node["DiffNode"]):
    """A Factored-EST node below the root: its children and what it stores, ``content``.

    The two kinds answer alike what the structure asks of a node: whether it stores no
    state (:meth:`is_empty`, Alg. 15 line 9), its stored ``items``, and (lazy decay)
    whether it ``holds`` an item, ``discard`` and ``tidy`` after removals, ``release`` when
    the node is removed. ``content.units`` is its own size by the unit rule.
    """

    __slots__ = ("content",)
    kind: str

    def __init__(self, content: Any) -> None:
        super().__init__()
        self.content = content

    def is_empty(self) -> bool:
        """True when the node stores no state (Alg. 15 line 9)."""
        return len(self.content) == 0


class TreeNode(FactoredNode):
    """A child of the Factored-EST root: the decision tree ``content`` of initial states."""

    __slots__ = ()
    kind = "tree"
    content: InitialStateTree

    def items(self) -> Iterator[Leaf]:
        """The stored leaves."""
        return self.content.leaves()

    def holds(self, leaf: Leaf) -> bool:
        """True while ``leaf`` is stored here (lazy decay: not removed already)."""
        return self.content.lookup(leaf.state, check=False) is leaf

    def discard(self, leaf: Leaf) -> None:
        """Remove a stored leaf (Alg. 15 line 20)."""
        self.content.prune(leaf)

    def tidy(self) -> None:
        """Nothing to tidy after removals: a tree prunes its paths as it deletes."""

    def release(self) -> None:
        """Give back what the store shares (delta-coded records): the node is removed."""
        self.content.release()


class DiffNode(FactoredNode):
    """A Factored-EST node below a decision tree: the difference graph ``content``."""

    __slots__ = ()
    kind = "graph"
    content: DifferenceGraph

    def is_empty(self) -> bool:
        """True when the node stores no state (Alg. 15 line 9): no entry."""
        return self.content.n_entries == 0

    def items(self) -> Iterator[Entry]:
        """The stored entries, in any order."""
        for graph_node in self.content.nodes.values():
            yield from graph_node.D.values()

    def holds(self, entry: LazyEntry) -> bool:
        """True while ``entry`` is stored here (lazy decay: not removed already)."""
        graph_node = self.content.nodes.get(entry.label)
        return graph_node is not None and graph_node.D.get((entry.link, entry.diff)) is entry

    def discard(self, entry: LazyEntry) -> None:
        """Remove a stored entry (Alg. 10 lines 6-12 for one entry)."""
        self.content.remove(entry.label, entry)

    def tidy(self) -> None:
        """Remove the graph nodes that reach no entry any more (Alg. 10 lines 14-32)."""
        self.content.prune_nodes()

    def release(self) -> None:
        """Nothing shared to give back when the node is removed."""


class LazyLeaf(RawSlots, Leaf):
    """A decision-tree leaf whose xi decays on read (``node``: the F-EST node of its tree)."""

    __slots__ = ("_clock", "_stamp", "_value", "node")
    xi = DecayedValue()
    #: A leaf links to nothing (entries link to leaves); read as an entry's link is.
    link = None

    def __init__(self, state: State, R: float, clock: LazyDecay, node: TreeNode) -> None:
        self._clock, self.node = clock, node
        super().__init__(state, R)


class LazyEntry(RawSlots, Entry):
    """A graph entry whose xi decays on read (``node``: its F-EST node; ``label``: its
    graph node; both None until the structure that stores the entry sets them)."""

    __slots__ = ("_clock", "_stamp", "_value", "label", "node")
    xi = DecayedValue()

    def __init__(self, link: object, R: float, diff: Diff | None, clock: LazyDecay) -> None:
        self._clock = clock
        self.node: DiffNode | None = None
        self.label: tuple[int, ...] | None = None
        super().__init__(link, R, diff)


class ThesisLinking:
    """Linking mode "thesis": every entry links to the leaf of the history's initial state.

    A linking mode says what an entry is keyed by besides its link (:meth:`key`), what the
    next step's entries link to (:meth:`next_link`) and which removed items the children
    of an updated graph must drop (:meth:`child_LS`; Alg. 15's LS). The methods are
    static: a mode is a class, shared by every structure of that mode
    (docs/internals.md#modes). :class:`ExactLinking` overrides all three.
    """

    name = "thesis"

    @staticmethod
    def key(S: Diff) -> Diff | None:
        """The key an entry carries besides its link (thesis: none; exact: its set S)."""
        return None

    @staticmethod
    def next_link(link: object, entry: StoredValue) -> object:
        """The link of the next step's entries (thesis: the initial leaf, again; exact:
        ``entry``, the entry of this step)."""
        return link

    @staticmethod
    def child_LS(LS: frozenset[object], removed: list[Entry]) -> frozenset[object]:
        """LS of an updated graph's children (Alg. 15 line 8; thesis: the leaves its tree
        removed, ``LS``; exact: the entries the graph ``removed``, their links)."""
        return LS


class ExactLinking(ThesisLinking):
    """Linking mode "exact": every entry links to its predecessor and is keyed by its whole
    difference set, so that every stored continuation is one concrete state path."""

    name = "exact"
    key = staticmethod(lambda S: S)  # its difference set
    next_link = staticmethod(lambda link, entry: entry)  # the entry of this step
    child_LS = staticmethod(lambda LS, removed: frozenset(removed))  # the removed entries


Linking = type[ThesisLinking]
#: The linking modes by name (``FactoredEST(mode=...)``).
LINKINGS: dict[str, Linking] = {"thesis": ThesisLinking, "exact": ExactLinking}


def entry_key(mode: str, S: Diff) -> Diff | None:
    """The key an entry carries besides its link: None (thesis) or its set S (exact)."""
    return LINKINGS[mode].key(S)


def next_link(mode: str, link: object, entry: StoredValue) -> object:
    """The link of the next step's entries: the initial leaf (thesis) or this entry (exact)."""
    return LINKINGS[mode].next_link(link, entry)


def children_containing(node: TreeNode | DiffNode, state: State, observed: State, link: object,
                        mode: str) -> list[tuple[int, DiffNode, StoredValue]]:
    """(action, child, entry) for every child graph containing the step to ``observed``.

    The step is the difference set from ``state`` to ``observed``; a child contains it
    when its graph has an entry for the set under ``link`` (and the set itself in mode
    "exact"). Children come in action order.
    """
    S = state_diff(state, observed)
    key = entry_key(mode, S)
    found = []
    for action, edge in sorted(node.children.items()):
        entry = edge.child.content.find(S, link, key, check=False)  # a diff of two states
        if entry is not None:
            found.append((action, edge.child, entry))
    return found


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


def graph_index(graph: DifferenceGraph) -> GraphIndex:
    """Entries of ``graph`` by link, each with the difference sets that reach it."""
    chains = graph.chains()
    index: GraphIndex = {}
    for node, entry in graph.entries():
        sets = chains[node.label] if entry.diff is None else [entry.diff]
        index.setdefault(entry.link, []).append((entry, sets))
    return index


def successors(index: GraphIndex, state: State,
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


def continuations(root: Node[TreeNode], mode: str) -> Iterator[Continuation]:
    """Every concrete state path stored below ``root`` (``FactoredEST.continuations``)."""
    indexes: dict[int, GraphIndex] = {}
    stack: list[tuple[TreeNode | DiffNode, tuple[State, ...], tuple[int, ...], object,
                      StoredValue]] = [
        (edge.child, (leaf.state,), (a1,), leaf, leaf)
        for a1, edge in sorted(root.children.items(), reverse=True)
        for leaf in reversed(list(edge.child.content.leaves()))]
    while stack:
        node, states, actions, link, stored = stack.pop()
        yield Continuation(states, actions, stored.R, stored.xi, stored)
        for action, edge in sorted(node.children.items(), reverse=True):
            graph = edge.child.content
            if id(graph) not in indexes:
                indexes[id(graph)] = graph_index(graph)
            index = indexes[id(graph)]
            for state, entry in reversed(list(successors(index, states[-1], link))):
                stack.append((edge.child, (*states, state), (*actions, action),
                              next_link(mode, link, entry), entry))


def conflation_counts(root: Node[TreeNode], mode: str) -> tuple[int, int]:
    """(entries standing for two or more state paths, all entries) below ``root``.

    Paths are counted per (state, link) and depth, capped at 2, so no path is listed.
    """
    total = conflated = 0
    for edge in root.children.values():
        start: dict[tuple[State, object], int] = {
            (leaf.state, leaf): 1 for leaf in edge.child.content.leaves()}
        stack: list[tuple[TreeNode | DiffNode, dict[tuple[State, object], int]]] = [
            (edge.child, start)]
        while stack:
            node, counts = stack.pop()
            for child in node.children.values():
                graph = child.child.content
                index = graph_index(graph)
                per_entry: dict[StoredValue, int] = {}
                nxt: dict[tuple[State, object], int] = {}
                for (state, link), c in counts.items():
                    for new, entry in successors(index, state, link):
                        per_entry[entry] = min(per_entry.get(entry, 0) + c, 2)
                        k = (new, next_link(mode, link, entry))
                        nxt[k] = min(nxt.get(k, 0) + c, 2)
                total += graph.n_entries
                conflated += sum(c >= 2 for c in per_entry.values())
                stack.append((child.child, nxt))
    return conflated, total


class FactoredCursor:
    """Follows stored sequences while Factored-EST is active (Alg. 13 lines 2-13).

    Made by :meth:`FactoredEST.activate`; :meth:`next_action` is called after every
    step with the observed state.

    Parameters
    ----------
    mode : {"thesis", "exact"}
        The structure's linking mode.
    node : TreeNode
        The decision tree node the sequence starts in.
    state : tuple of int
        The state in which the sequence starts.
    leaf : Leaf
        That state's leaf in the tree.
    """

    def __init__(self, mode: str, node: TreeNode, state: State, leaf: Leaf) -> None:
        self.mode = mode
        self._linking = LINKINGS[mode]
        self.node: TreeNode | DiffNode | None = node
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
        to the smallest action. The observed state is trusted to fit the structure's
        variables (it comes from the domain, as the states of the added histories).

        Returns
        -------
        int or None
            The next action, or None when no child contains the step (the cursor is
            then inactive and keeps returning None).
        """
        if self.node is None:
            return None
        observed = tuple(observed_state)
        found = children_containing(self.node, self.state, observed, self.link, self.mode)
        if not found:
            self.node = None
            return None
        action, self.node, entry = max(found, key=lambda f: (f[2].R, -f[0]))
        self.state = observed
        self.link = self._linking.next_link(self.link, entry)
        return action
