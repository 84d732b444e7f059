"""What EST and Factored-EST share: nodes with action edges, psi, lazy clocks, the protocol.

Both structures are trees whose edges are labelled ``<a, psi>`` (thesis Sec. 2.3.1 and
3.3); they differ in what a node stores (a continuation set, a decision tree or a state
difference graph). :class:`Node` and :class:`Edge` are that common skeleton,
:class:`LazyEdge` its edge whose psi decays on read (:mod:`fest.structures.decay`), and
:class:`SequenceBase` the bookkeeping of settings, decay mode and clocks.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any, ClassVar, Generic, Protocol, TypeVar

from fest.checks import is_int
from fest.errors import InvalidHistoryError, InvalidModelError, InvalidSettingsError
from fest.settings import Settings, check_settings
from fest.structures.decay import DECAY_MODES, DecayedValue, LazyDecay, RawSlots
from fest.structures.history import History, ProbableHistories

__all__ = ["EagerBook", "Edge", "LazyBook", "LazyEdge", "Node", "SequenceBase",
           "SequenceStructure", "deep_sizeof"]

State = tuple[int, ...]
C = TypeVar("C", bound="Node[Any]")


class SequenceStructure(Protocol):
    """What the learning loop needs from EST and Factored-EST (docs/internals.md).

    Both also have ``add_probable(batch, k)``, which :func:`fest.structures.est.update_tree`
    uses when a structure has it: the history ``batch.history(k)`` of a
    :class:`fest.structures.history.ProbableHistories`, added as ``add_history`` would.
    """

    def add_history(self, history: History) -> None: ...
    def update(self) -> None: ...
    def size(self, detail: bool = False) -> Any: ...
    def actions_at(self, state: State) -> list[tuple[int, float]]: ...
    def activate(self, state: State, action: int) -> Any: ...


class Node(Generic[C]):
    """A node: its children ``{action: Edge}`` and, under lazy decay, the edge into it.

    The type parameter is the type of the children.
    """

    __slots__ = ("children", "up")

    def __init__(self) -> None:
        self.children: dict[int, Edge[C]] = {}
        self.up: LazyEdge[Any] | None = None

    @property
    def removed(self) -> bool:
        """True once a lazily decayed structure has removed this node (with its edge)."""
        return self.up is not None and self.up.parent is None


class Edge(Generic[C]):
    """An edge ``<a, psi>`` to ``child`` (its action is the key in the parent's children)."""

    __slots__ = ("child", "psi")

    def __init__(self, child: C) -> None:
        self.psi = 1.0
        self.child = child


class LazyEdge(RawSlots, Edge[C]):
    """An edge whose psi decays on read; it knows its place, for pruning from the queue.

    ``parent`` is None once the edge is removed.
    """

    __slots__ = ("_clock", "_stamp", "_value", "action", "parent")
    psi = DecayedValue()

    def __init__(self, child: C, clock: LazyDecay, parent: Node[C], action: int) -> None:
        self._clock, self.action = clock, action
        self.parent: Node[C] | None = parent
        super().__init__(child)
        child.up = self


class EagerBook:
    """Eager decay bookkeeping (the thesis): every psi and xi is multiplied at each update.

    A decay book is what a structure asks wherever eager and lazy decay differ: which
    edge (and stored item) to make, what to note when an item is stored, how to run an
    update and what the clocks hold. Books are classes with class methods that take the
    structure (one per decay mode, shared by every structure: a structure stores none of
    it); EST and Factored-EST extend them with their own items (docs/internals.md#decay).
    """

    name = "eager"

    @staticmethod
    def new_edge(structure: SequenceBase, parent: Node[C], action: int, child: C) -> Edge[C]:
        """A new edge ``<action, 1>`` to ``child`` (the parent stores it)."""
        return Edge(child)

    @staticmethod
    def clock(structure: SequenceBase) -> dict[str, int] | None:
        """No clocks: None."""
        return None

    @staticmethod
    def clock_records(structure: SequenceBase) -> dict[str, int]:
        """Nothing queued."""
        return {"queued": 0, "live": 0}

    @staticmethod
    def restore_clock(structure: SequenceBase, clock: Mapping[str, int] | None) -> None:
        """Accept only None (an eager structure has no clock)."""
        if clock is not None:
            raise InvalidModelError(f"an eager structure has no clock, got {clock!r}")


class LazyBook:
    """Lazy decay bookkeeping: values decay on read through the structure's clocks ``_psi``
    and ``_xi`` (:class:`~fest.structures.decay.LazyDecay`), updates pop what expires."""

    name = "lazy"

    @staticmethod
    def new_edge(structure: SequenceBase, parent: Node[C], action: int, child: C) -> Edge[C]:
        """A new edge whose psi decays on read and that knows its place, for pruning."""
        return LazyEdge(child, structure._psi, parent, action)

    @staticmethod
    def clock(structure: SequenceBase) -> dict[str, int] | None:
        """The update counts of the two clocks."""
        return {"psi": structure._psi.now, "xi": structure._xi.now}

    @staticmethod
    def clock_records(structure: SequenceBase) -> dict[str, int]:
        """Records of both expiry queues and live keys."""
        return {"queued": structure._psi.records + structure._xi.records,
                "live": len(structure._psi) + len(structure._xi)}

    @staticmethod
    def restore_clock(structure: SequenceBase, clock: Mapping[str, int] | None) -> None:
        """Set both update counts from ``clock`` (which must name both)."""
        if clock is None or set(clock) != {"psi", "xi"}:
            raise InvalidModelError(f"a lazy structure's clock needs counts 'psi' and 'xi', "
                                    f"got {clock!r}")
        structure._psi.restore(clock["psi"])
        structure._xi.restore(clock["xi"])


class SequenceBase:
    """Settings, decay mode and lazy clocks of a sequence structure, and its edges.

    Parameters
    ----------
    settings : Settings
        Its ``psi_decay``, ``xi_decay``, ``psi_threshold`` and ``xi_threshold`` set the
        clocks of lazy decay.
    decay_mode : {"eager", "lazy"}

    Raises
    ------
    InvalidSettingsError
        If ``settings`` is not a Settings or ``decay_mode`` not one of :data:`DECAY_MODES`.
    """

    #: The decay books by decay mode; a structure extends them with its own items.
    BOOKS: ClassVar[Mapping[str, Any]] = {"eager": EagerBook, "lazy": LazyBook}

    def __init__(self, settings: Settings, decay_mode: str) -> None:
        if decay_mode not in DECAY_MODES:
            raise InvalidSettingsError(
                f"decay_mode must be one of {DECAY_MODES}, got {decay_mode!r}")
        self.settings = check_settings(settings)
        self.decay_mode = decay_mode
        self._units = 0  # size() by the unit rule, kept up to date by every change
        if decay_mode == "lazy":
            self._psi = LazyDecay(settings.psi_decay, settings.psi_threshold)
            self._xi = LazyDecay(settings.xi_decay, settings.xi_threshold)

    def _check_batch(self, batch: ProbableHistories, k: int) -> None:
        """``add_probable``'s arguments: a batch of this structure's discount, an index in it."""
        if not isinstance(batch, ProbableHistories):
            raise InvalidHistoryError(
                f"expected a fest.structures.history.ProbableHistories, got {batch!r}")
        if batch.gamma != self.settings.gamma:
            raise InvalidSettingsError(
                f"the batch's returns are discounted by gamma={batch.gamma}, the structure's "
                f"settings say gamma={self.settings.gamma}")
        if not is_int(k) or not 0 <= k < len(batch):
            raise InvalidHistoryError(
                f"k must be an index of the batch's {len(batch)} histories, got {k!r}")

    @property
    def _book(self) -> Any:
        """The decay book of the structure's decay mode (:class:`EagerBook`, :class:`LazyBook`
        or the structure's extension of them)."""
        return self.BOOKS[self.decay_mode]

    @property
    def clock(self) -> dict[str, int] | None:
        """The update counts ``{"psi": ..., "xi": ...}`` of the lazy clocks; None if eager."""
        return self._book.clock(self)

    def clock_records(self) -> dict[str, int]:
        """What the lazy clocks hold, psi and xi together: ``queued`` records of the expiry
        queues (stale ones included) and ``live`` keys; both 0 under eager decay.

        Examples
        --------
        >>> from fest.structures.est import ExtendedSequenceTree
        >>> est = ExtendedSequenceTree(Settings(), decay_mode="lazy")
        >>> est.add_history(History([(0,), (1,)], [2], [1.0]))
        >>> est.clock_records()  # the edge's psi and the tuple's xi
        {'queued': 2, 'live': 2}
        """
        return self._book.clock_records(self)

    def restore_clock(self, clock: Mapping[str, int] | None) -> None:
        """Set the update counts of an empty structure's clocks (loading a saved structure).

        Parameters
        ----------
        clock : mapping or None
            :attr:`clock` of the saved structure: None when eager.

        Raises
        ------
        InvalidModelError
            If ``clock`` does not fit the decay mode, lacks a count or a value is stored.
        """
        self._book.restore_clock(self, clock)

    def _link(self, parent: Node[C], action: int, child: C) -> Edge[C]:
        """A new edge ``<action, 1>`` from ``parent`` to ``child``."""
        edge = parent.children[action] = self._book.new_edge(self, parent, action, child)
        return edge

    def _remove(self, edge: LazyEdge[Any], forget: Callable[[Any], None]) -> None:
        """Delete ``edge`` and its subtree: psi out of the queue, ``forget(node)`` per node."""
        parent = edge.parent
        assert parent is not None, "a removed edge is not removed again"
        del parent.children[edge.action]
        stack: list[Any] = [edge]  # lazy edges all
        while stack:
            e = stack.pop()
            self._psi.forget(e)
            self._units -= 3
            e.parent = None  # marks the edge, and so its node, as removed
            forget(e.child)
            stack.extend(e.child.children.values())

    def memory_bytes(self) -> int:
        """The deep bytes of the structure, without counting its parts.

        What ``size(detail=True, memory=True)["bytes"]`` reports (:func:`deep_sizeof` of the
        structure; the settings are shared descriptions, not stored items, and are not
        counted), for a caller that wants the bytes alone, e.g. after every episode.

        Returns
        -------
        int

        Examples
        --------
        >>> from fest.structures.est import ExtendedSequenceTree
        >>> est = ExtendedSequenceTree(Settings())
        >>> est.add_history(History([(0,), (1,)], [2], [1.0]))
        >>> est.memory_bytes() == est.size(detail=True, memory=True)["bytes"]
        True
        """
        return deep_sizeof(self, skip=(Settings,))

    def _with_bytes(self, parts: dict[str, int]) -> dict[str, int]:
        """``parts`` with ``"bytes"``: :meth:`memory_bytes`."""
        return {**parts, "bytes": self.memory_bytes()}


def deep_sizeof(obj: object, skip: tuple[type, ...] = (),
                by_type: dict[str, list[int]] | None = None) -> int:
    """Bytes of ``obj`` and of everything it references, each object counted once.

    Follows containers (dict keys and values, list, tuple, set, frozenset), instance
    ``__dict__`` and ``__slots__``. Classes, modules, functions and instances of ``skip``
    (shared descriptions such as Settings or Variables) are not counted.

    Parameters
    ----------
    obj : object
    skip : tuple of type
        Types whose instances (and what only they reference) are not counted.
    by_type : dict, optional
        Receives, per type name, ``[objects, bytes, items]`` of what was counted (added to
        what it holds already; items: the entries of dicts, lists, tuples and sets): where
        the bytes go.

    Returns
    -------
    int

    Examples
    --------
    >>> import sys
    >>> inner = (1.5, 2.5)
    >>> deep_sizeof([inner, inner]) == (sys.getsizeof([inner, inner]) + sys.getsizeof(inner)
    ...                                 + 2 * sys.getsizeof(1.5))
    True
    """
    ignored = (type, type(sys), type(deep_sizeof), type(len), *skip)
    # what to follow in an object, found once per type: a walk meets ~10^5 objects of a
    # dozen types, and the class attributes are the same for all of one type
    plans: dict[type, tuple[bool, tuple[Any, ...]] | None] = {}
    seen: set[int] = set()
    stack = [obj]
    total = 0
    while stack:
        o = stack.pop()
        if id(o) in seen:
            continue
        kind = type(o)
        if kind not in plans:
            plans[kind] = None if issubclass(kind, ignored) else (
                hasattr(o, "__dict__"), _slots(kind))
        plan = plans[kind]
        if plan is None:
            continue
        seen.add(id(o))
        size = sys.getsizeof(o)
        total += size
        if by_type is not None:
            row = by_type.setdefault(kind.__name__, [0, 0, 0])
            row[0] += 1
            row[1] += size
            if isinstance(o, (dict, list, tuple, set, frozenset)):
                row[2] += len(o)
        if isinstance(o, dict):
            stack.extend(o.keys())
            stack.extend(o.values())
        elif isinstance(o, (list, tuple, set, frozenset)):
            stack.extend(o)
        has_dict, slots = plan
        if has_dict:
            stack.append(vars(o))
        for slot in slots:
            try:
                stack.append(slot.__get__(o, kind))
            except AttributeError:  # a slot never set
                pass
    return total


def _slots(kind: type) -> tuple[Any, ...]:
    """The slot descriptors of ``kind`` and of its bases.

    Each is read through its own descriptor, not ``getattr``: a subclass may shadow a slot
    by a computed attribute (a lazily decayed psi), whose every read makes a new object that
    the structure does not hold.
    """
    return tuple(klass.__dict__[name] for klass in kind.__mro__
                 for name in _names(getattr(klass, "__slots__", ()))
                 if name not in ("__dict__", "__weakref__"))


def _names(slots: str | Iterable[str]) -> tuple[str, ...]:
    return (slots,) if isinstance(slots, str) else tuple(slots)
