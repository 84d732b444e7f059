"""What EST and Factored-EST share: nodes with action edges, psi, lazy clocks, the protocol.

Both structures are trees whose edges are labelled ``<a, psi>`` (thesis Sec. 2.3.1 and
3.3); they differ in what a node stores (a continuation set, a decision tree or a state
difference graph). :class:`Node` and :class:`Edge` are that common skeleton,
:class:`LazyEdge` its edge whose psi decays on read (:mod:`fest.structures.decay`), and
:class:`SequenceBase` the bookkeeping of settings, decay mode and clocks.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from typing import Any, Generic, Protocol, TypeVar

from fest.errors import InvalidModelError, InvalidSettingsError
from fest.settings import Settings, check_settings
from fest.structures.decay import DECAYS, DecayedValue, LazyDecay, RawSlots
from fest.structures.history import History

__all__ = ["Edge", "LazyEdge", "Node", "SequenceBase", "SequenceStructure", "deep_sizeof"]

State = tuple[int, ...]
C = TypeVar("C", bound="Node[Any]")


class SequenceStructure(Protocol):
    """What the learning loop needs from EST and Factored-EST (docs/internals.md)."""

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


class SequenceBase:
    """Settings, decay mode and lazy clocks of a sequence structure, and its edges.

    Parameters
    ----------
    settings : Settings
        Its ``psi_decay``, ``xi_decay``, ``psi_threshold`` and ``xi_threshold`` set the
        clocks of lazy decay.
    decay : {"eager", "lazy"}

    Raises
    ------
    InvalidSettingsError
        If ``settings`` is not a Settings or ``decay`` not one of :data:`DECAYS`.
    """

    def __init__(self, settings: Settings, decay: str) -> None:
        if decay not in DECAYS:
            raise InvalidSettingsError(f"decay must be one of {DECAYS}, got {decay!r}")
        self.settings = check_settings(settings)
        self.decay = decay
        self._units = 0  # size() by the unit rule, kept up to date by every change
        if decay == "lazy":
            self._psi = LazyDecay(settings.psi_decay, settings.psi_threshold)
            self._xi = LazyDecay(settings.xi_decay, settings.xi_threshold)

    @property
    def clock(self) -> dict[str, int] | None:
        """The update counts ``{"psi": ..., "xi": ...}`` of the lazy clocks; None if eager."""
        if self.decay != "lazy":
            return None
        return {"psi": self._psi.now, "xi": self._xi.now}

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
        if self.decay != "lazy":
            if clock is not None:
                raise InvalidModelError(f"an eager structure has no clock, got {clock!r}")
            return
        if clock is None or set(clock) != {"psi", "xi"}:
            raise InvalidModelError(f"a lazy structure's clock needs counts 'psi' and 'xi', "
                                    f"got {clock!r}")
        self._psi.restore(clock["psi"])
        self._xi.restore(clock["xi"])

    def _link(self, parent: Node[C], action: int, child: C) -> Edge[C]:
        """A new edge ``<action, 1>`` from ``parent`` to ``child``."""
        edge = LazyEdge(child, self._psi, parent, action) if self.decay == "lazy" \
            else Edge(child)
        parent.children[action] = edge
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

    def _with_bytes(self, parts: dict[str, int]) -> dict[str, int]:
        """``parts`` with ``"bytes"``: the deep bytes of the structure (:func:`deep_sizeof`).

        The settings are shared descriptions, not stored items, and are not counted.
        """
        return {**parts, "bytes": deep_sizeof(self, skip=(Settings,))}


def deep_sizeof(obj: object, skip: tuple[type, ...] = ()) -> int:
    """Bytes of ``obj`` and of everything it references, each object counted once.

    Follows containers (dict keys and values, list, tuple, set, frozenset), instance
    ``__dict__`` and ``__slots__``. Classes, modules, functions and instances of ``skip``
    (shared descriptions such as Settings or Variables) are not counted.

    Examples
    --------
    >>> import sys
    >>> inner = (1.5, 2.5)
    >>> deep_sizeof([inner, inner]) == (sys.getsizeof([inner, inner]) + sys.getsizeof(inner)
    ...                                 + 2 * sys.getsizeof(1.5))
    True
    """
    ignored = (type, type(sys), type(deep_sizeof), type(len), *skip)
    seen: set[int] = set()
    stack = [obj]
    total = 0
    while stack:
        o = stack.pop()
        if id(o) in seen or isinstance(o, ignored):
            continue
        seen.add(id(o))
        total += sys.getsizeof(o)
        if isinstance(o, dict):
            stack.extend(o.keys())
            stack.extend(o.values())
        elif isinstance(o, (list, tuple, set, frozenset)):
            stack.extend(o)
        if hasattr(o, "__dict__"):
            stack.append(vars(o))
        for klass in type(o).__mro__:
            for slot in getattr(klass, "__slots__", ()):
                if hasattr(o, slot):
                    stack.append(getattr(o, slot))
    return total
