"""The Extended Sequence Tree (thesis Sec. 2.3.1, Alg. 4 and 5).

An EST is a tree <N, E>. Each node holds a *continuation set* of tuples <s, xi, R> (state,
eligibility, expected discounted return); each edge is labelled <a, psi> (action,
eligibility). The path from the root to a node is an action sequence (an option); a node's
continuation lists the states in which that sequence's last action was taken, so action
``a`` of an edge may be applied in state ``s`` when ``s`` is in the child's continuation.
The root has an empty continuation.

Decay (Alg. 5 UPDATE-NODE) is eager by default: every psi and xi is multiplied at every
update. ``decay_mode="lazy"`` gives the same structure at O(items expiring) per update
instead of O(size) (docs/internals.md#decay).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from functools import partial
from typing import Any, ClassVar

from fest.errors import InvalidActionError
from fest.settings import Settings, check_settings
from fest.structures.decay import DecayedValue, LazyDecay, RawSlots, decay_eagerly
from fest.structures.est_io import ESTIO
from fest.structures.history import History, ProbableHistories, check_history, probable_paths
from fest.structures.packed import PackedEST
from fest.structures.sequence import EagerBook, LazyBook, Node, SequenceBase, SequenceStructure

__all__ = ["Cursor", "ESTNode", "ExtendedSequenceTree", "update_tree"]


State = tuple[int, ...]


class ESTNode(Node["ESTNode"]):
    """An EST node: continuation ``{state: <xi, R>}`` and children ``{action: Edge}``."""

    __slots__ = ("continuation",)

    def __init__(self) -> None:
        super().__init__()
        self.continuation: dict[State, _Tuple] = {}


class _Tuple:
    """A continuation tuple ``<s, xi, R>`` (its state is the key in ``continuation``)."""

    __slots__ = ("R", "xi")

    def __init__(self, R: float) -> None:
        self.xi = 1.0
        self.R = R


class _LazyTuple(RawSlots, _Tuple):
    """A tuple whose xi decays on read; it knows its node and state, for pruning."""

    __slots__ = ("_clock", "_stamp", "_value", "node", "state")
    xi = DecayedValue()

    def __init__(self, R: float, clock: LazyDecay, node: ESTNode, state: State) -> None:
        self._clock, self.node, self.state = clock, node, state
        super().__init__(R)


def _best_child(node: ESTNode, state: State) -> tuple[int, float] | None:
    """(action, R) of the child of ``node`` containing ``state`` with the largest R.

    Ties go to the lowest action index, so that the choice is reproducible.
    """
    best: tuple[int, float] | None = None
    for a, edge in node.children.items():
        entry = edge.child.continuation.get(state)
        if entry is not None and (best is None or entry.R > best[1]
                                  or (entry.R == best[1] and a < best[0])):
            best = (a, entry.R)
    return best


class Cursor:
    """The position of an active sequence in an EST (Alg. 4 ``current``; Alg. 13 lines 2-12).

    Made by :meth:`ExtendedSequenceTree.activate`; valid until the tree is next changed.
    """

    __slots__ = ("node",)

    def __init__(self, node: ESTNode) -> None:
        self.node = node

    def next_action(self, observed_state: State) -> int | None:
        """Follow the child whose continuation contains ``observed_state`` with the largest R.

        Returns
        -------
        int or None
            That child's edge action (the cursor moves there), or None when no child
            contains the state: the sequence ends and the agent deactivates (Alg. 13
            lines 9-11) and chooses by factored epsilon-greedy in the same step.
        """
        best = _best_child(self.node, tuple(observed_state))
        if best is None:
            return None
        self.node = self.node.children[best[0]].child
        return best[0]


class ESTEagerBook(EagerBook):
    """Eager decay of an EST: plain tuples, and :meth:`ExtendedSequenceTree._update_node`."""

    @staticmethod
    def new_tuple(est: ExtendedSequenceTree, node: ESTNode, state: State, R: float) -> _Tuple:
        """A tuple ``<state, 1, R>``."""
        return _Tuple(R)

    @staticmethod
    def update(est: ExtendedSequenceTree) -> None:
        """Alg. 5's UPDATE-NODE, every value at once."""
        est._update_node()


class ESTLazyBook(LazyBook):
    """Lazy decay of an EST: tuples whose xi decays on read, updates from the queues."""

    @staticmethod
    def new_tuple(est: ExtendedSequenceTree, node: ESTNode, state: State, R: float) -> _Tuple:
        """A tuple ``<state, 1, R>`` whose xi decays on read; it knows its node and state."""
        return _LazyTuple(R, est._xi, node, state)

    @classmethod
    def update(cls, est: ExtendedSequenceTree) -> None:
        """UPDATE-NODE from the expiry queues: remove what the eager update removes.

        Eager removes, in one update, every edge whose psi falls below its threshold (with
        its subtree), every tuple whose xi does, and every node left with an empty
        continuation (with its edge and subtree). That set does not depend on the order of
        the removals, so it is built here from what expires at this update.
        """
        forget = partial(cls.forget, est)
        for edge in est._psi.advance():
            if edge.parent is not None:  # not gone with an ancestor
                est._remove(edge, forget)
        for entry in est._xi.advance():
            node = entry.node
            if node.continuation.get(entry.state) is entry:  # not gone with a subtree
                del node.continuation[entry.state]
                est._units -= len(entry.state) + 2
                if not node.continuation:
                    est._remove(node.up, forget)

    @staticmethod
    def forget(est: ExtendedSequenceTree, node: ESTNode) -> None:
        """Take the tuples of a removed node out of the queue."""
        for state, entry in node.continuation.items():
            est._xi.forget(entry)
            est._units -= len(state) + 2
        node.continuation = {}  # marks its tuples as removed


class ExtendedSequenceTree(SequenceBase, ESTIO):
    """Extended Sequence Tree (Sec. 2.3.1): ADD-HISTORY and UPDATE-NODE of Alg. 5.

    Parameters
    ----------
    settings : Settings
        ``gamma`` (returns R_i of added histories), ``alpha`` (R update), ``psi_decay``,
        ``xi_decay``, ``psi_threshold``, ``xi_threshold``.
    decay_mode : {"eager", "lazy"}
        "eager" (the reference, default): :meth:`update` multiplies every stored psi and xi.
        "lazy": each value decays on read and :meth:`update` removes only what expires
        (O(items expiring), not O(size)); the same structure (docs/internals.md#decay).

    Raises
    ------
    InvalidSettingsError
        If ``settings`` is not a Settings or ``decay_mode`` not one of :data:`DECAY_MODES`.

    See Also
    --------
    fest.structures.factored_est.FactoredEST : the factored form (initial states in decision
        trees, differences in graphs).
    fest.structures.est_io.ESTIO : its :meth:`restore_child` and :meth:`to_networkx`.

    Examples
    --------
    >>> est = ExtendedSequenceTree(Settings(alpha=0.5, gamma=0.9))
    >>> est.add_history(History([(0, 0), (1, 0), (1, 1)], [3, 1], [0.0, 1.0]))
    >>> est.add_history(History([(1, 0), (1, 1)], [1], [1.0]))
    >>> est.actions_at((0, 0)), est.actions_at((1, 0))
    ([(3, 0.9)], [(1, 1.0)])
    >>> est.size(), est.size(detail=True)
    (21, {'edges': 9, 'continuations': 12})
    >>> cursor = est.activate((0, 0), 3)
    >>> cursor.next_action((1, 0)), cursor.next_action((1, 1))
    (1, None)
    >>> lazy = ExtendedSequenceTree(Settings(alpha=0.5, gamma=0.9, psi_decay=0.5),
    ...                             decay_mode="lazy")
    >>> lazy.add_history(History([(0, 0), (1, 0)], [3], [1.0]))
    >>> lazy.update(); lazy.paths()
    {(3,): (0.5, {(0, 0): (0.99, 1.0)})}
    """

    BOOKS: ClassVar[Mapping[str, Any]] = {"eager": ESTEagerBook, "lazy": ESTLazyBook}

    def __init__(self, settings: Settings, decay_mode: str = "eager") -> None:
        super().__init__(settings, decay_mode)
        self.root = ESTNode()

    def add_history(self, history: History) -> None:
        """ADD-HISTORY (Sec. 2.3.1): insert one probable history along its action sequence.

        From the root, for each step i: if the active node has an edge <a_i, psi>, psi is
        incremented (+1) and in its child the tuple of s_i gets xi += 1 and
        ``R += alpha (R_i - R)``, or a new tuple <s_i, 1, R_i> if s_i is not there;
        otherwise a new edge <a_i, 1> to a new node holding <s_i, 1, R_i> is made. The
        child becomes the active node. R_i is the discounted return of ``history`` from
        position i (:meth:`History.returns` with ``settings.gamma``).

        Raises
        ------
        InvalidHistoryError
            If ``history`` is not a History.
        """
        check_history(history)
        self._add_path(history.states, history.actions, history.returns(self.settings.gamma),
                       range(len(history)))

    def add_probable(self, batch: ProbableHistories, k: int) -> None:
        """ADD-HISTORY of ``batch.history(k)``, reading the returns the batch computed once.

        The same structure as ``add_history(batch.history(k))``, without rebuilding the
        history or its returns (the probable histories of an episode share most positions).

        Raises
        ------
        InvalidHistoryError
            If ``batch`` is not a ProbableHistories or ``k`` not one of its indices.
        InvalidSettingsError
            If the batch's gamma is not ``settings.gamma``.
        """
        self._check_batch(batch, k)
        episode = batch.episode
        self._add_path(episode.states, episode.actions, batch.returns, batch.paths[k])

    def _add_path(self, S: Sequence[State], A: Sequence[int], G: Sequence[float],
                  path: Iterable[int]) -> None:
        """Insert the steps at positions ``path``: ``A[p]`` taken in ``S[p]``, return ``G[p]``."""
        alpha = self.settings.alpha
        node = self.root
        for p in path:
            s, a, R_i = S[p], A[p], G[p]
            edge = node.children.get(a)
            if edge is None:
                child = self._new_child(node, a)
                child.continuation[s] = self._new_tuple(child, s, R_i)
                self._units += 5 + len(s)  # an edge 3, a tuple k + 2
            else:
                edge.psi += 1.0
                child = edge.child
                entry = child.continuation.get(s)
                if entry is None:
                    child.continuation[s] = self._new_tuple(child, s, R_i)
                    self._units += 2 + len(s)
                else:
                    entry.xi += 1.0
                    entry.R += alpha * (R_i - entry.R)
            node = child

    def _new_child(self, parent: ESTNode, action: int) -> ESTNode:
        """A new node under ``parent`` by a new edge ``<action, 1>``."""
        child = ESTNode()
        self._link(parent, action, child)
        return child

    def _new_tuple(self, node: ESTNode, state: State, R: float) -> _Tuple:
        """A new tuple ``<state, 1, R>`` for ``node``'s continuation."""
        return self._book.new_tuple(self, node, state, R)

    def update(self) -> None:
        """UPDATE-NODE of the root (Alg. 5 line 6): decay every value and prune.

        Every edge's psi is multiplied by ``psi_decay`` and every tuple's xi by ``xi_decay``.
        An edge with psi below ``psi_threshold`` is deleted with its subtree; a tuple with xi
        below ``xi_threshold`` is deleted, and a node whose continuation becomes empty is
        deleted with its subtree and its parent edge. "Below" is strict (< threshold).

        With ``decay_mode="lazy"`` the same items are removed from the expiry queues
        (:class:`ESTLazyBook`).
        """
        self._book.update(self)

    def _update_node(self) -> None:
        """UPDATE-NODE as Alg. 5 reads it: every value decays now (eager decay)."""
        st = self.settings
        stack = [self.root]
        while stack:  # iterative: paths can be longer than Python's recursion limit
            node = stack.pop()
            for a in list(node.children):
                edge = node.children[a]
                edge.psi *= st.psi_decay
                if edge.psi < st.psi_threshold:
                    del node.children[a]
                    continue
                child = edge.child
                decay_eagerly(child.continuation, st.xi_decay, st.xi_threshold)
                if not child.continuation:
                    del node.children[a]
                    continue
                stack.append(child)
        self._units = self._count()["total"]  # eager decay visits everything anyway

    def actions_at(self, state: State) -> list[tuple[int, float]]:
        """Root choices usable in ``state``: (edge action, stored R of ``state`` there).

        One pair per root child whose continuation contains ``state``, sorted by R
        descending, ties by action ascending. The first is Alg. 14's meta-action a_M.
        """
        state = tuple(state)
        found = [(a, edge.child.continuation[state].R)
                 for a, edge in self.root.children.items() if state in edge.child.continuation]
        # most states start one sequence or none: nothing to sort (this runs every step)
        return sorted(found, key=lambda pair: (-pair[1], pair[0])) if len(found) > 1 else found

    def activate(self, state: State, action: int) -> Cursor:
        """Start following the root child reached by ``action`` (the agent then takes it).

        Raises
        ------
        InvalidActionError
            If the root has no edge ``action`` whose continuation contains ``state``.
        """
        state = tuple(state)
        edge = self.root.children.get(action)
        if edge is None or state not in edge.child.continuation:
            usable = [a for a, _ in self.actions_at(state)]
            raise InvalidActionError(
                f"no root sequence starts with action {action!r} in state {state}; "
                f"usable there: {usable}")
        return Cursor(edge.child)

    def pack(self) -> PackedEST:
        """A compact, read-only copy in flat arrays, with the same read API.

        The copy answers ``actions_at``, ``activate`` and the cursor's ``next_action``
        exactly as the tree does now (values read now, lazily decayed ones decayed);
        ``nbytes`` is its size in bytes (docs/internals.md#packed).

        Returns
        -------
        fest.structures.packed.PackedEST
            The copy, independent of the tree's later changes.

        Examples
        --------
        >>> est = ExtendedSequenceTree(Settings())
        >>> est.add_history(History([(0,), (1,)], [2], [1.0]))
        >>> est.pack().paths() == est.paths()
        True
        """
        return PackedEST(self)

    def _walk(self) -> Iterator[tuple[tuple[int, ...], float, ESTNode]]:
        """(action sequence, psi of its last edge, node) for every node below the root."""
        stack: list[tuple[tuple[int, ...], ESTNode]] = [((), self.root)]
        while stack:
            path, node = stack.pop()
            for a, edge in node.children.items():
                stack.append(((*path, a), edge.child))
                yield (*path, a), edge.psi, edge.child

    def paths(self) -> dict[tuple[int, ...], tuple[float, dict[State, tuple[float, float]]]]:
        """Every stored option: action sequence -> (psi, {state: (xi, R)}).

        Examples
        --------
        >>> est = ExtendedSequenceTree(Settings())
        >>> est.add_history(History([(0,), (1,)], [2], [1.0]))
        >>> est.paths()
        {(2,): (1.0, {(0,): (1.0, 1.0)})}
        """
        return {path: (psi, {s: (e.xi, e.R) for s, e in node.continuation.items()})
                for path, psi, node in sorted(self._walk(), key=lambda item: item[0])}

    def size(self, detail: bool = False, memory: bool = False) -> int | dict[str, int]:
        """Stored units: an edge 3 (action, psi, child link), a tuple k + 2.

        The unit rule is docs/internals.md#size-units. The total is kept by a counter that
        every insertion and removal updates (O(1)); the detail is counted by walking the
        tree.

        Parameters
        ----------
        detail : bool
            False: the total. True: ``{"edges": ..., "continuations": ...}`` (units).
        memory : bool
            With ``detail``: add ``"bytes"``, the deep bytes of the structure
            (:func:`fest.structures.sequence.deep_sizeof`; docs/ambiguities.md#size-bytes).
        """
        if not detail:
            return self._units
        parts = self._count()
        del parts["total"]
        return self._with_bytes(parts) if memory else parts

    def item_counts(self) -> dict[str, int]:
        """The stored items: ``nodes`` (one per edge, below the root) and ``tuples`` (the
        states of the continuation sets), counted by walking the tree.

        See Also
        --------
        size : the same items in units.

        Examples
        --------
        >>> est = ExtendedSequenceTree(Settings())
        >>> est.add_history(History([(0,), (1,), (2,)], [2, 0], [0.0, 1.0]))
        >>> est.item_counts()  # the sequences (2,) and (2, 0), one state in each
        {'nodes': 2, 'tuples': 2}
        """
        nodes = tuples = 0
        for _, _, node in self._walk():
            nodes += 1
            tuples += len(node.continuation)
        return {"nodes": nodes, "tuples": tuples}

    @property
    def n_variables(self) -> int | None:
        """The length of the stored states (None while nothing is stored)."""
        for _, _, node in self._walk():
            for state in node.continuation:
                return len(state)
        return None

    def _count(self) -> dict[str, int]:
        """The units by part and in total, counted by walking the tree."""
        edges = continuations = 0
        for _, _, node in self._walk():
            edges += 3
            continuations += sum(len(s) + 2 for s in node.continuation)
        return {"edges": edges, "continuations": continuations,
                "total": edges + continuations}


def update_tree(structure: SequenceStructure, episode_history: History,
                settings: Settings) -> list[History]:
    """UPDATE-TREE (Alg. 5): add the probable histories of an episode, then decay and prune.

    Works for any structure with the protocol (EST and Factored-EST). The probable
    histories (Alg. 11, ``settings.gamma``) are added in the order of
    :func:`fest.structures.history.probable_histories`, handed to the structure as one batch
    (:func:`fest.structures.history.probable_paths`) when it has ``add_probable`` (EST and
    Factored-EST: the same structure as ``add_history`` of each history), else one by one.
    ``settings.decay_every`` says when ``structure.update()`` runs: "episode" once after all
    are added (Alg. 5 line 6 as written); "history" after each added one
    (docs/ambiguities.md#decay-frequency).

    Parameters
    ----------
    structure : ExtendedSequenceTree or FactoredEST
    episode_history : History
        The whole episode (Alg. 4's h).
    settings : Settings

    Returns
    -------
    list of History
        The probable histories that were added.

    Raises
    ------
    InvalidHistoryError
        If ``episode_history`` is not a History.
    """
    check_settings(settings)
    batch = probable_paths(episode_history, settings.gamma)  # checks the history
    add_probable = getattr(structure, "add_probable", None)
    for k in range(len(batch)):
        if add_probable is not None:
            add_probable(batch, k)
        else:
            structure.add_history(batch.history(k))
        if settings.decay_every == "history":
            structure.update()
    if settings.decay_every == "episode":
        structure.update()
    return batch.histories()

