"""Lazy decay of eligibilities: decay on read, expire from a priority queue.

The sequence structures multiply every stored eligibility (psi of edges, xi of states) by a
decay factor at each tree update and prune what falls below a threshold (Alg. 5, Alg. 15);
done eagerly, an update costs O(size). :class:`LazyDecay` is the lazy way, one clock per
decayed quantity: it keeps each value with the update count of its last write, reads it
decayed, and pops from an expiry queue what falls below the threshold, so an update costs
O(items expiring). How it works, and why it gives the eager structure and numbers, is
told once, in docs/internals.md#decay.

:class:`DecayedValue` is the descriptor a stored item uses to read and write such a value as
a plain attribute (``leaf.xi += 1.0``). Both are independent of the structure, so
ExtendedSequenceTree can reuse them. :class:`Saved` is such a value as a saved structure holds
it; :func:`saved` and :func:`restore` read and write it, the stamp included.
"""

from __future__ import annotations

import heapq
import math
from array import array
from collections.abc import Hashable, MutableMapping
from typing import Any, NamedTuple, TypeVar

from fest.checks import check_int, is_int, is_real
from fest.errors import InvalidModelError, InvalidSettingsError

__all__ = ["DECAY_MODES", "DecayedValue", "LazyDecay", "RawSlots", "Saved", "check_decay",
           "decay_eagerly", "restore", "saved"]

K = TypeVar("K")

#: How a structure decays psi and xi: every value at every update, or on read.
DECAY_MODES = ("eager", "lazy")


def check_decay(decay: float, threshold: float, name: str = "decay") -> None:
    """Refuse a decay factor outside (0, 1] or a negative pruning threshold.

    Raises
    ------
    InvalidSettingsError
        Naming the bad value (``name`` is the decay's name in the message, e.g. "xi_decay").
    """
    if not is_real(decay) or not 0.0 < decay <= 1.0:
        raise InvalidSettingsError(f"{name} must be in (0, 1], got {decay!r}")
    if not is_real(threshold) or not threshold >= 0.0:
        raise InvalidSettingsError(f"threshold must be >= 0, got {threshold!r}")


def decay_eagerly(items: MutableMapping[K, Any], decay: float, threshold: float) -> list[Any]:
    """The eager decay rule: multiply every xi by ``decay``, delete those now below.

    Alg. 5 (UPDATE-NODE of an EST continuation), Alg. 10 lines 9-12 (graph entries) and
    Alg. 15 lines 17-21 (decision-tree leaves) all read ``xi = xi * xi_decay`` and delete
    below ``xi_threshold`` (strictly); this is that rule, written once.

    Parameters
    ----------
    items : mutable mapping
        The items (with a writable ``xi``) by the keys they are deleted by.
    decay : float
    threshold : float

    Returns
    -------
    list
        The deleted items, in ``items`` order.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> items = {"a": SimpleNamespace(xi=1.0), "b": SimpleNamespace(xi=0.5)}
    >>> decay_eagerly(items, 0.5, threshold=0.3), items
    ([namespace(xi=0.25)], {'a': namespace(xi=0.5)})
    """
    expired = []
    for key, item in items.items():
        item.xi *= decay
        if item.xi < threshold:
            expired.append(key)
    return [items.pop(key) for key in expired] if expired else expired


class LazyDecay:
    """One decay schedule (factor, threshold) of lazily decayed values, with expiry queue.

    Parameters
    ----------
    decay : float
        Multiplier in (0, 1] applied once per update (:meth:`advance`).
    threshold : float
        A value is pruned at the first update after which it is below ``threshold`` (>= 0);
        with ``threshold == 0`` or ``decay == 1`` only a value written below it expires.

    Raises
    ------
    InvalidSettingsError
        If ``decay`` is outside (0, 1] or ``threshold`` is negative.

    Examples
    --------
    >>> clock = LazyDecay(0.5, threshold=0.3)
    >>> stamp = clock.touch("a", 1.0)      # 1.0 now; 0.5 after one update, 0.25 after two
    >>> clock.expiry(1.0, stamp)
    2
    >>> clock.advance(), clock.read(1.0, stamp)
    ([], 0.5)
    >>> clock.advance()                    # "a" expires at update 2
    ['a']
    """

    def __init__(self, decay: float, threshold: float) -> None:
        check_decay(decay, threshold)
        self.decay = float(decay)
        self.threshold = float(threshold)
        #: Number of updates so far; a value written now has stamp ``now``.
        self.now = 0
        self._powers = array("d", [1.0])  # 8 bytes a power: the table runs to ~log(threshold)
        # A record is [expiry, sequence number, key, value as last written, stamp of that
        # write], and it is its own heap entry (a list orders by expiry, then by the unique
        # sequence number, and never compares keys); one live record per key.
        self._heap: list[list[Any]] = []
        self._live: dict[Hashable, list[Any]] = {}
        self._seq = 0
        self._one: tuple[int | None] | None = None  # (expiry of 1.0 written at update 0,)

    def __len__(self) -> int:
        """Number of keys with a live record (written and neither forgotten nor expired)."""
        return len(self._live)

    @property
    def records(self) -> int:
        """Records in the expiry queue, stale ones (of forgotten keys) included: what the
        queue holds in memory, between compactions."""
        return len(self._heap)

    def power(self, k: int) -> float:
        """``decay`` multiplied into 1.0 ``k`` times (the cached table)."""
        powers = self._powers
        while len(powers) <= k and powers[-1] > 0.0:
            powers.append(powers[-1] * self.decay)
        return powers[k] if k < len(powers) else 0.0

    def read(self, value: float, stamp: int) -> float:
        """A value written at update ``stamp``, decayed to now: ``value * P[now - stamp]``."""
        if self.decay == 1.0:
            return value
        k, powers = self.now - stamp, self._powers
        return value * (powers[k] if k < len(powers) else self.power(k))

    def _below(self, value: float, k: int) -> bool:
        return value * self.power(k) < self.threshold

    def expiry(self, value: float, stamp: int) -> int | None:
        """The update count at which a value written at ``stamp`` is pruned, or None (never).

        The smallest ``u > stamp`` with ``value * P[u - stamp] < threshold``: the closed form
        ``ceil(log(threshold / value) / log(decay))``, corrected by a step or two against the
        table so that it agrees with :meth:`read`.
        """
        if self._below(value, 1):
            return stamp + 1
        if self.threshold == 0.0 or self.decay == 1.0:
            return None  # a value that is not below now never gets below
        k = max(2, math.ceil(math.log(self.threshold / value) / math.log(self.decay)))
        while k > 2 and self._below(value, k - 1):
            k -= 1
        while not self._below(value, k):
            k += 1
        return stamp + k

    def restore(self, now: int) -> None:
        """Set the update count of a clock that holds no value yet (loading a saved structure).

        Raises
        ------
        InvalidModelError
            If the clock holds values already or ``now`` is not an integer >= 0.
        """
        if self._live:
            raise InvalidModelError("only a clock that holds no value can be restored")
        self.now = check_int("update count", now, minimum=0, error=InvalidModelError)

    def touch(self, key: Hashable, value: float) -> int:
        """Record that ``key`` now holds ``value``; return the stamp (``now``) to store with it.

        A key keeps one heap record. When the new value stays at or above the threshold
        until that record's expiry (the common case: psi and xi only grow at a write) the
        record is kept as it is, and :meth:`advance` recomputes the expiry when it pops;
        otherwise a new record replaces it (the old one becomes stale, and the queue is
        compacted when stale records reach a quarter of the live ones).
        """
        live = self._live.get(key)
        now = self.now
        if live is not None:
            last = live[0] - 1 - now  # updates from now to just before the recorded expiry
            powers = self._powers
            if last <= 0 or value * (powers[last] if last < len(powers) else self.power(last)) \
                    >= self.threshold:
                live[3], live[4] = value, now
                return now
        return self._record(key, value, now)

    def rewrite(self, key: Hashable, value: float, stamp: int) -> int:
        """Record that ``key`` holds ``value`` as written at update ``stamp`` (a saved value).

        Returns
        -------
        int
            ``stamp``, to store with the value.

        Raises
        ------
        InvalidModelError
            If ``stamp`` is not an update count in ``[0, now]``, or the value would have
            been pruned by now.
        """
        if not is_int(stamp) or not 0 <= stamp <= self.now:
            raise InvalidModelError(f"stamp {stamp!r} is not an update count in [0, {self.now}]")
        when = self.expiry(value, stamp)
        if when is not None and when <= self.now:
            raise InvalidModelError(f"{value!r} written at update {stamp} would have been "
                                    f"pruned by update {when}")
        return self._record(key, value, stamp)

    def _record(self, key: Hashable, value: float, stamp: int) -> int:
        """A new heap record for ``key`` (the only live one), or none if it never expires."""
        if value == 1.0:  # every new item: its lifetime is one number per clock
            if self._one is None:
                self._one = (self.expiry(1.0, 0),)
            life = self._one[0]
            when = None if life is None else stamp + life
        else:
            when = self.expiry(value, stamp)
        if when is None:
            self._live.pop(key, None)
            return stamp
        self._seq += 1
        record = self._live[key] = [when, self._seq, key, value, stamp]
        heapq.heappush(self._heap, record)
        # compacting when stale records reach a quarter of the live ones: amortised O(1)
        if len(self._heap) > len(self._live) + len(self._live) // 4 + 64:
            live = self._live
            self._heap = [r for r in self._heap if live.get(r[2]) is r]
            heapq.heapify(self._heap)
            self._live = dict(live)  # a dict keeps the table of its largest size; a copy fits
        return stamp

    def forget(self, key: Hashable) -> None:
        """Drop ``key`` (its item was removed); unknown keys are ignored.

        Its record stays in the heap until it pops or the heap is compacted, but without
        the key, so that a removed item (and whatever it references) is not kept alive.
        """
        record = self._live.pop(key, None)
        if record is not None:
            record[2] = None

    def advance(self) -> list[Hashable]:
        """One update: ``now += 1``; return the keys that expire at it, in queue order.

        A popped record whose key was written again since is pushed back at the expiry of
        its last write (computed now, by :meth:`expiry`), so that a key has one record
        however often it is written. Expired keys are forgotten. Queue order is (expiry,
        first write of the record); callers whose result must not depend on it process the
        whole list as one set.
        """
        self.now += 1
        now = self.now
        expired = []
        heap, live = self._heap, self._live
        while heap and heap[0][0] <= now:
            record = heapq.heappop(heap)
            key = record[2]
            if key is None or live.get(key) is not record:
                continue  # stale: forgotten, or replaced by a newer record
            when = self.expiry(record[3], record[4])
            if when is None:
                del live[key]
            elif when <= now:
                del live[key]
                expired.append(key)
            else:
                record[0] = when  # out of the heap: its order may change
                heapq.heappush(heap, record)
        return expired


class DecayedValue:
    """Descriptor: an attribute whose value decays lazily through the owner's LazyDecay.

    The owning class defines the slots ``_clock`` (a :class:`LazyDecay`), ``_value`` and
    ``_stamp``; setting the attribute records the value (and its expiry) at the current
    update, reading it returns the decayed value. The object itself is the queue key.

    Examples
    --------
    >>> class Item:
    ...     __slots__ = ("_clock", "_stamp", "_value")
    ...     xi = DecayedValue()
    ...     def __init__(self, clock):
    ...         self._clock = clock
    ...         self.xi = 1.0
    >>> clock = LazyDecay(0.5, threshold=0.1)
    >>> item = Item(clock)
    >>> _ = clock.advance(); item.xi
    0.5
    >>> item.xi += 1.0; item.xi, len(clock)
    (1.5, 1)
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return obj._clock.read(obj._value, obj._stamp)

    def __set__(self, obj: Any, value: float) -> None:
        obj._value = float(value)
        obj._stamp = obj._clock.touch(obj, obj._value)


class RawSlots:
    """Mixin: copy and pickle a lazily decayed item by its raw slots.

    The default copies each slot through ``getattr``/``setattr``, so a :class:`DecayedValue`
    attribute would be read decayed and written back through the clock, which may not be
    restored yet; its state is in ``_value`` and ``_stamp`` already.
    """

    __slots__ = ()

    def __getstate__(self) -> dict[str, Any]:
        cls = type(self)
        names = {n for c in cls.__mro__ for n in getattr(c, "__slots__", ())}
        return {n: getattr(self, n) for n in names
                if not isinstance(getattr(cls, n), DecayedValue) and hasattr(self, n)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            setattr(self, name, value)


class Saved(NamedTuple):
    """A psi or xi as a saved structure holds it.

    Under eager decay ``value`` is the value and ``stamp`` None; under lazy decay ``value``
    is the value as last written and ``stamp`` the update count of that write.
    """

    value: float
    stamp: int | None = None


def _decays_lazily(item: Any, name: str) -> bool:
    return isinstance(getattr(type(item), name, None), DecayedValue)


def saved(item: Any, name: str) -> Saved:
    """The attribute ``name`` (psi or xi) of ``item`` as :class:`Saved`.

    Examples
    --------
    An edge of a lazily decayed structure, written at update 1 and read at update 2:

    >>> from fest.structures.sequence import LazyEdge, Node
    >>> clock = LazyDecay(0.5, threshold=0.1)
    >>> _ = clock.advance(); edge = LazyEdge(Node(), clock, Node(), 0); _ = clock.advance()
    >>> edge.psi, saved(edge, "psi")
    (0.5, Saved(value=1.0, stamp=1))
    """
    if _decays_lazily(item, name):
        return Saved(item._value, item._stamp)
    return Saved(getattr(item, name))


def restore(item: Any, name: str, value: Saved) -> None:
    """Write a :class:`Saved` value into ``item.<name>``, at its stamp if it decays lazily.

    Raises
    ------
    InvalidModelError
        If the value is not a number, has a stamp where the attribute decays eagerly or
        none where it decays lazily, or (:meth:`LazyDecay.rewrite`) its stamp does not fit
        the clock.
    """
    if not is_real(value.value):
        raise InvalidModelError(f"{name} {value.value!r} is not a number")
    lazy = _decays_lazily(item, name)
    if (value.stamp is not None) != lazy:
        raise InvalidModelError(f"{name} {tuple(value)!r} needs "
                                f"{'a stamp' if lazy else 'no stamp'} under "
                                f"{'lazy' if lazy else 'eager'} decay")
    if value.stamp is None:
        setattr(item, name, float(value.value))
        return
    item._stamp = item._clock.rewrite(item, float(value.value), value.stamp)
    item._value = float(value.value)
