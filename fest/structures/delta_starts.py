"""Delta-coded initial states: a factored start-state store (beyond the thesis).

The thesis stores the initial states of a root child of Factored-EST in a decision tree
(Sec. 3.1): a new state costs a path of up to ``k`` edges, ``k`` the number of variables,
so with many irrelevant variables (distractors) most of the structure is tree edges. The
start state of a probable history is a position of an episode, and the state of the
position before it is usually stored already; :class:`StartRecords` stores a state as a
*record*: a link to the record of that previous state plus the step's difference set (Alg. 8),
or, at the first position of an episode, after :data:`KEYFRAME_EVERY` links in a row, or when
the previous state is not stored, the whole state (a *keyframe*). The records are shared by
the root children of one structure; each root child keeps a :class:`DeltaStarts`: its leaves
``(R, xi)``, each linked to a record. The labels of difference sets are interned (one shared
tuple per (variable, value) pair), so a delta costs one reference per changed variable.

Units (docs/internals.md#delta-starts): a leaf 2 (xi, R) plus 1 (its record link); a
keyframe ``k`` (its values); a delta record 1 (its link) plus 1 per changed variable; an
interned label 2 (variable, value). A record's reference count and chain depth and the
index from a state's hash to its records are bookkeeping derived from the records (they can
be rebuilt from them) and are not counted, as the dicts that find children are not.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

from fest.errors import InvalidModelError
from fest.structures.initial_tree import Leaf, StartStore

__all__ = ["KEYFRAME_EVERY", "DeltaStarts", "StartRecords"]

State = tuple[int, ...]
Diff = tuple[tuple[int, int], ...]

#: A record chain reaches a keyframe within this many links (decoding a state is O(it)).
KEYFRAME_EVERY = 16


class StartRecords:
    """The delta-coded states of one structure, shared by its :class:`DeltaStarts`.

    Records are integer ids into parallel lists (``parent`` -1 for a keyframe, ``delta``:
    the difference set, or the whole state for a keyframe); ``refs`` counts the leaves and
    records linked to a record, which is deleted when it reaches 0.

    Examples
    --------
    >>> records = StartRecords()
    >>> a = records.add((0, 0, 0), None)                       # a keyframe
    >>> b = records.add((0, 1, 0), ((0, 0, 0), ((1, 1),)))     # linked to it, plus {x1: 1}
    >>> records.find((0, 1, 0)) == b, records.decode(b), records.units()
    (True, (0, 1, 0), 5)
    """

    __slots__ = ("_free", "_index", "_labels", "_last", "_units", "delta", "depth", "parent",
                 "refs")

    def __init__(self, labels: dict[tuple[int, int], tuple[int, int]] | None = None) -> None:
        self.parent: list[int] = []
        self.delta: list[tuple] = []
        self.depth: list[int] = []
        self.refs: list[int] = []
        self._free: list[int] = []
        self._index: dict[int, list[int]] = {}  # hash of a state -> its record (a list of one)
        self._last: tuple[State, int | None] | None = None  # the last find, until a change
        self._labels = {} if labels is None else labels
        self._units = 0  # units() kept by every change

    def __len__(self) -> int:
        """Number of live records."""
        return len(self.parent) - len(self._free)

    def decode(self, rid: int) -> State:
        """The state of record ``rid``: its keyframe with the deltas of the chain applied."""
        chain = []
        while self.parent[rid] >= 0:
            chain.append(self.delta[rid])
            rid = self.parent[rid]
        state = list(self.delta[rid])
        for diff in reversed(chain):
            for var, value in diff:
                state[var] = value
        return tuple(state)

    def find(self, state: State) -> int | None:
        """The record of ``state``, or None."""
        last = self._last
        if last is not None and last[0] == state:
            return last[1]
        found = None
        for rid in self._index.get(hash(state), ()):
            if self.decode(rid) == state:
                found = rid
                break
        self._last = (state, found)
        return found

    def add(self, state: State, after: tuple[State, Diff] | None) -> int:
        """The record of ``state``, made if missing (its reference count is not changed).

        ``after`` is ``(previous state, difference set from it to state)``: the new record
        links to the previous state's record when there is one whose chain is shorter than
        :data:`KEYFRAME_EVERY`; otherwise (or with ``after`` None) it is a keyframe.
        """
        rid = self.find(state)
        if rid is not None:
            return rid
        before = self.find(after[0]) if after is not None else None
        if before is not None and self.depth[before] + 1 < KEYFRAME_EVERY:
            labels = self._labels
            record = (before, tuple(labels.setdefault(pair, pair) for pair in after[1]),
                      self.depth[before] + 1)
            self.refs[before] += 1
        else:
            record = (-1, state, 0)
        if self._free:
            rid = self._free.pop()
            self.parent[rid], self.delta[rid], self.depth[rid] = record
            self.refs[rid] = 0
        else:
            rid = len(self.parent)
            self.parent.append(record[0])
            self.delta.append(record[1])
            self.depth.append(record[2])
            self.refs.append(0)
        self._index.setdefault(hash(state), []).append(rid)
        self._last = (state, rid)
        self._units += len(record[1]) + (record[0] >= 0)
        return rid

    def release(self, rid: int) -> None:
        """One link to record ``rid`` is gone; delete the records nobody links to any more."""
        self._last = None
        while rid >= 0:
            self.refs[rid] -= 1
            if self.refs[rid] > 0:
                return
            key = hash(self.decode(rid))
            bucket = self._index[key]
            bucket.remove(rid)
            if not bucket:
                del self._index[key]
            parent = self.parent[rid]
            self._units -= len(self.delta[rid]) + (parent >= 0)
            self.delta[rid] = ()
            self._free.append(rid)
            rid = parent

    def restore(self, records: Sequence[tuple[int, tuple]]) -> None:
        """Rebuild the records of an empty store (loading a saved structure).

        Parameters
        ----------
        records : sequence of (int, tuple)
            ``(parent, delta)`` per record, each parent before its children: ``parent``
            the position in ``records`` of the record it links to, or -1 for a keyframe;
            ``delta`` the keyframe's state, or the difference set (its labels are
            interned). Record ``i`` gets id ``i``; the leaves add their links when they are
            inserted (:meth:`DeltaStarts.insert` finds their records).

        Raises
        ------
        InvalidModelError
            If the store holds records, a parent is not an earlier record, a chain is
            :data:`KEYFRAME_EVERY` links long, or two records hold one state.
        """
        if self.parent:
            raise InvalidModelError("only an empty store of records can be restored")
        labels = self._labels
        for i, (parent, delta) in enumerate(records):
            if not -1 <= parent < i:
                raise InvalidModelError(f"record {i} links to {parent}, not an earlier record")
            depth = 0 if parent < 0 else self.depth[parent] + 1
            if depth >= KEYFRAME_EVERY:
                raise InvalidModelError(f"record {i} is {depth} links from its keyframe, "
                                        f"more than {KEYFRAME_EVERY - 1}")
            if parent >= 0:
                delta = tuple(labels.setdefault(pair, pair) for pair in delta)
                self.refs[parent] += 1
            self.parent.append(parent)
            self.delta.append(tuple(delta))
            self.depth.append(depth)
            self.refs.append(0)
            state = self.decode(i)
            if self.find(state) is not None:
                raise InvalidModelError(f"records {self.find(state)} and {i} both hold {state}")
            self._index.setdefault(hash(state), []).append(i)
            self._last = None
            self._units += len(delta) + (parent >= 0)

    def unlinked(self) -> list[int]:
        """The ids of live records that no leaf or record links to (none after any change
        but a :meth:`restore` whose leaves are not all inserted)."""
        return [rid for rid in self.records() if self.refs[rid] == 0]

    def records(self) -> Iterator[int]:
        """The ids of the live records."""
        free = set(self._free)
        return (rid for rid in range(len(self.parent)) if rid not in free)

    @property
    def n_units(self) -> int:
        """Units of the records (a counter; O(1)): see :meth:`units`."""
        return self._units

    def units(self) -> int:
        """Units of the records counted one by one: a keyframe its values, a delta record
        1 + its pairs."""
        return sum(len(self.delta[rid]) + (self.parent[rid] >= 0) for rid in self.records())


class DeltaStarts(StartStore):
    """The initial states of one root child as leaves linked to shared delta-coded records.

    It answers as :class:`fest.structures.initial_tree.InitialStateTree` does (``lookup``,
    ``insert``, ``prune``, ``leaves``, ``decay``, ``to_networkx``); ``n_edges`` is 0, and
    ``insert`` takes the previous state of the episode and the step's difference set.

    Parameters
    ----------
    n_variables : int
    records : StartRecords
        The records shared by the structure's root children.
    new_leaf : callable, optional
        Makes a new leaf as ``new_leaf(state, R)``; default :class:`Leaf`.

    Examples
    --------
    >>> records = StartRecords()
    >>> starts = DeltaStarts(2, records)
    >>> leaf = starts.insert((0, 1), R=5.0, alpha=0.1)
    >>> other = starts.insert((1, 1), R=2.0, alpha=0.1, after=((0, 1), ((0, 1),)))
    >>> starts.lookup((1, 1)) is other, len(starts), records.units()
    (True, 2, 4)
    >>> starts.prune(leaf); len(records)         # the keyframe stays: the delta links to it
    2
    """

    __slots__ = ("_leaves", "n_variables", "new_leaf", "records")

    n_edges = 0  # no tree edges
    LEAF_UNITS = 3  # xi, R and the link to its record

    def __init__(self, n_variables: int, records: StartRecords,
                 new_leaf: Callable[[State, float], Leaf] = Leaf) -> None:
        self.n_variables = n_variables
        self.records = records
        self.new_leaf = new_leaf
        self._leaves: dict[int, Leaf] = {}  # record id -> leaf

    def __len__(self) -> int:
        """Number of leaves (stored initial states)."""
        return len(self._leaves)

    def count_edges(self) -> int:
        """Number of tree edges: none."""
        return 0

    def lookup(self, state: Sequence[int], *, check: bool = False) -> Leaf | None:
        """The leaf of ``state``, or None (``check`` is accepted for the tree's signature:
        the structure checks states before they get here)."""
        rid = self.records.find(tuple(state))
        return None if rid is None else self._leaves.get(rid)

    def insert(self, state: Sequence[int], R: float, alpha: float, *, check: bool = False,
               after: tuple[State, Diff] | None = None) -> Leaf:
        """Add an initial state, or visit it when present (Alg. 12 lines 10-14).

        A new leaf gets ``(R, 1.0)`` and a link to the record of ``state`` (made from
        ``after`` if missing: :meth:`StartRecords.add`); an existing one has xi incremented
        and ``R <- R + alpha (R_new - R)``.
        """
        state = tuple(state)
        rid = self.records.add(state, after)
        leaf = self._leaves.get(rid)
        if leaf is None:
            leaf = self._leaves[rid] = self.new_leaf(state, R)
            self.records.refs[rid] += 1
        else:
            leaf.visit(R, alpha)
        return leaf

    def add_start(self, states: Sequence[State], diffs: Sequence[Diff], first: int, R: float,
                  alpha: float) -> Leaf:
        """Add or visit ``states[first]`` as a delta from the episode's previous state."""
        after = (states[first - 1], diffs[first - 1]) if first > 0 else None
        return self.insert(states[first], R, alpha, after=after)

    def release(self) -> None:
        """Release the records of every leaf (the store's node is removed)."""
        for leaf in self.leaves():
            self.prune(leaf)

    def prune(self, leaf: Leaf) -> None:
        """Delete a leaf; its record goes when nothing else links to it."""
        rid = self.records.find(leaf.state)
        del self._leaves[rid]
        self.records.release(rid)

    def leaves(self) -> Iterator[Leaf]:
        """The leaves, in order of their states (lexicographic value indices)."""
        return iter(sorted(self._leaves.values(), key=lambda leaf: leaf.state))
