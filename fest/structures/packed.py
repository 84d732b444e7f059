"""Packed structures: a compact, read-only copy of an EST or a Factored-EST in flat arrays.

:meth:`fest.structures.est.ExtendedSequenceTree.pack` and
:meth:`fest.structures.factored_est.FactoredEST.pack` copy what the
structure stores (thesis Sec. 2.3.1 and 3.3) into numpy arrays, one column per stored field
(struct of arrays), and answer the read API of the live structure from them: ``actions_at``,
``activate`` and the cursor's ``next_action`` (Alg. 13, 14), so a learner can act from the
packed copy. The live structure keeps learning; a packed copy never changes.

Layout (docs/internals.md#packed): nodes are numbered breadth first, so the children of a
node are a contiguous range (CSR: ``first_child``), in action order; every item the unit
rule counts is one field of one row (docs/internals.md#size-units): an edge's action and
psi (its child link is the CSR offset), a tuple's ``k`` values, xi and R, a decision-tree
edge's value (its link is the offset of the tree node), a leaf's xi and R, a graph node's
label, a link (one int64 key: its two graph nodes), an entry's link, R and xi (and in mode
"exact" the graph nodes of its key but the last). Integer fields are int32 (big-endian,
so that rows searched as byte strings sort by value), values float64 as read when packed
(lazily decayed values read decayed), so every answer equals the live one exactly. Sorted
ranges are found by binary search (``numpy.searchsorted``); the offsets that delimit the
ranges of tuples, graph nodes and entries, and the hashes that find delta-coded start
records, are the index, counted in ``nbytes`` with every other array.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from fest.checks import is_int
from fest.errors import InvalidActionError, InvalidStateError
from fest.structures.history import check_lookup_path, state_diff

__all__ = ["HEADER_BYTES", "PackedCursor", "PackedEST", "PackedFactoredCursor",
           "PackedFactoredEST"]

State = tuple[int, ...]

#: The fixed overhead counted in ``nbytes``: the scalars of a packed structure (number of
#: variables, units, mode flags, array lengths) as one C struct would hold them. The
#: Python headers of the numpy arrays (about 100 bytes each) are not counted: they are the
#: handles of one buffer, not stored knowledge.
HEADER_BYTES = 64
#: Integer fields: 4 bytes; big-endian for rows compared as byte strings (their byte order
#: is then their numeric order for values >= 0).
INT = np.dtype(">i4")
VALUE = np.dtype(np.float64)
_INT_MAX = np.iinfo(INT).max


def _ints(values: Iterable[int]) -> np.ndarray:
    return _frozen(np.fromiter(values, dtype=INT))


def _values(values: Iterable[float]) -> np.ndarray:
    return _frozen(np.fromiter(values, dtype=VALUE))


def _rows(rows: Sequence[Sequence[int]], width: int) -> np.ndarray:
    """``rows`` as a read-only (n, width) array of :data:`INT`."""
    return _frozen(np.array(rows, dtype=INT).reshape(len(rows), width))


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _keys(rows: np.ndarray) -> np.ndarray:
    """The rows of a 2-D :data:`INT` array as byte strings (a view: no bytes of its own)."""
    return rows.view(f"V{rows.shape[1] * INT.itemsize}").ravel()


def _row_key(row: Sequence[int], width: int) -> np.ndarray | None:
    """``row`` as the byte string of :func:`_keys`; None if it cannot be stored (wrong
    width, a value that is not an int in [0, 2**31))."""
    if len(row) != width or any(not is_int(v) or not 0 <= v <= _INT_MAX for v in row):
        return None
    return _keys(np.array(row, dtype=INT).reshape(1, width))


def _find(keys: np.ndarray, lo: int, hi: int, key: Any) -> int | None:
    """The position of ``key`` in the sorted ``keys[lo:hi]``, or None."""
    i = lo + int(keys[lo:hi].searchsorted(key))
    return i if i < hi and keys[i] == key else None


def _breadth_first(root: Any) -> tuple[list[Any], list[int], list[int], list[float]]:
    """Nodes breadth first (the root first), children in action order: (nodes,
    first-child offsets with a closing one, actions, psi) with -1 and 0.0 for the root."""
    nodes, first, actions, psi = [root], [], [-1], [0.0]
    for node in nodes:  # grows while it is read
        first.append(len(nodes))
        for action, edge in sorted(node.children.items()):
            nodes.append(edge.child)
            actions.append(action)
            psi.append(edge.psi)
    first.append(len(nodes))
    return nodes, first, actions, psi


def _check_width(state: Sequence[int], n_variables: int | None) -> State:
    state = tuple(state)
    if n_variables is not None and len(state) != n_variables:
        raise InvalidStateError(
            f"state {state!r} has {len(state)} values, expected {n_variables}")
    return state


class _PackedTree:
    """What both packed structures share: the node arrays (``first_child``, ``action``,
    ``psi``), ``nbytes``, the units, and finding a child by its action."""

    first_child: np.ndarray
    action: np.ndarray
    psi: np.ndarray
    n_variables: int | None
    units: int

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the packed structure, by name (not the views of searched rows as
        byte strings, which have no bytes of their own)."""
        return {name: value for name, value in vars(self).items()
                if isinstance(value, np.ndarray) and not name.startswith("_")}

    @property
    def nbytes(self) -> int:
        """Bytes of every array plus :data:`HEADER_BYTES`."""
        return HEADER_BYTES + sum(a.nbytes for a in self.arrays.values())

    def size(self) -> int:
        """The units of the live structure when it was packed (``structure.size()``)."""
        return self.units

    def _children(self, node: int) -> range:
        return range(int(self.first_child[node]), int(self.first_child[node + 1]))

    def _child(self, node: int, action: int) -> int | None:
        """The child of ``node`` by the edge ``action``, or None."""
        if not is_int(action) or not 0 <= action <= _INT_MAX:
            return None
        return _find(self.action, int(self.first_child[node]), int(self.first_child[node + 1]),
                     action)

    def sequences(self) -> dict[tuple[int, ...], float]:
        """Every stored action sequence with the psi of its last edge."""
        return {path: float(self.psi[node]) for node, path in
                sorted(enumerate(self._node_paths(), start=1), key=lambda item: item[1])}

    def _node_paths(self) -> list[tuple[int, ...]]:
        """The action sequence of every node but the root, by node number."""
        paths: list[tuple[int, ...]] = [()]
        for node in range(len(self.action)):
            paths.extend((*paths[node], int(self.action[c])) for c in self._children(node))
        return paths[1:]

    @staticmethod
    def _ranked(found: list[tuple[int, float]]) -> list[tuple[int, float]]:
        """Root choices by R descending, ties by action ascending (as the live ones)."""
        return sorted(found, key=lambda pair: (-pair[1], pair[0]))


class PackedEST(_PackedTree):
    """A packed Extended Sequence Tree: the read API of
    :class:`~fest.structures.est.ExtendedSequenceTree` from flat arrays.

    Made by :meth:`fest.structures.est.ExtendedSequenceTree.pack`.
    Node 0 is the root; node ``i`` has the edge ``action[i]`` (psi ``psi[i]``) from its
    parent and the children ``first_child[i] .. first_child[i + 1] - 1``; its continuation
    is the rows ``tuple_start[i - 1] .. tuple_start[i] - 1`` of ``states``, ``xi`` and ``R``,
    sorted by state.

    Parameters
    ----------
    structure : ExtendedSequenceTree

    Examples
    --------
    >>> from fest.settings import Settings
    >>> from fest.structures.est import ExtendedSequenceTree
    >>> from fest.structures.history import History
    >>> est = ExtendedSequenceTree(Settings(alpha=0.5, gamma=0.9))
    >>> est.add_history(History([(0, 0), (1, 0), (1, 1)], [3, 1], [0.0, 1.0]))
    >>> packed = est.pack()
    >>> packed.actions_at((0, 0)) == est.actions_at((0, 0)), packed.actions_at((0, 0))
    (True, [(3, 0.9)])
    >>> cursor = packed.activate((0, 0), 3)
    >>> cursor.next_action((1, 0)), cursor.next_action((1, 1))
    (1, None)
    >>> packed.nbytes, packed.units
    (176, 14)
    """

    def __init__(self, structure: Any) -> None:
        nodes, first, actions, psi = _breadth_first(structure.root)
        k = structure.n_variables
        self.n_variables: int | None = k
        self.units = int(structure.size())
        width = k or 0
        starts, rows, xi, R = [0], [], [], []
        for node in nodes[1:]:
            for state, entry in sorted(node.continuation.items(),
                                       key=lambda item: _row_key(item[0], width).tobytes()):
                rows.append(state)
                xi.append(entry.xi)
                R.append(entry.R)
            starts.append(len(rows))
        self.first_child, self.action, self.psi = _ints(first), _ints(actions), _values(psi)
        self.tuple_start = _ints(starts)
        self.states = _rows(rows, width)
        self.xi, self.R = _values(xi), _values(R)
        self._keys = _keys(self.states) if width else self.states  # a view: no bytes

    def _tuple(self, node: int, key: np.ndarray | None) -> int | None:
        """The row of the state ``key`` in the continuation of ``node``, or None."""
        if key is None:
            return None
        return _find(self._keys, int(self.tuple_start[node - 1]), int(self.tuple_start[node]),
                     key[0])

    def _key(self, state: Sequence[int]) -> np.ndarray | None:
        return None if self.n_variables is None else _row_key(tuple(state), self.n_variables)

    def actions_at(self, state: Sequence[int]) -> list[tuple[int, float]]:
        """Root choices usable in ``state``, as
        :meth:`fest.structures.est.ExtendedSequenceTree.actions_at`.

        Raises
        ------
        InvalidStateError
            If ``state`` does not have the length of the stored states (the live tree
            answers ``[]`` then).
        """
        key = self._key(_check_width(state, self.n_variables))
        found = []
        for child in self._children(0):
            row = self._tuple(child, key)
            if row is not None:
                found.append((int(self.action[child]), float(self.R[row])))
        return self._ranked(found)

    def activate(self, state: Sequence[int], action: int) -> PackedCursor:
        """Start following the root child reached by ``action``, as
        :meth:`fest.structures.est.ExtendedSequenceTree.activate`.

        Raises
        ------
        InvalidStateError
            If ``state`` does not have the length of the stored states.
        InvalidActionError
            If the root has no edge ``action`` whose continuation contains ``state``.
        """
        state = _check_width(state, self.n_variables)
        child = self._child(0, action)
        if child is None or self._tuple(child, self._key(state)) is None:
            usable = [a for a, _ in self.actions_at(state)]
            raise InvalidActionError(
                f"no root sequence starts with action {action!r} in state {state}; "
                f"usable there: {usable}")
        return PackedCursor(self, child)

    def paths(self) -> dict[tuple[int, ...], tuple[float, dict[State, tuple[float, float]]]]:
        """Every stored option: action sequence -> (psi, {state: (xi, R)}), as
        :meth:`fest.structures.est.ExtendedSequenceTree.paths`."""
        out = {}
        for node, path in sorted(enumerate(self._node_paths(), start=1),
                                 key=lambda item: item[1]):
            rows = range(int(self.tuple_start[node - 1]), int(self.tuple_start[node]))
            out[path] = (float(self.psi[node]), {
                tuple(int(v) for v in self.states[r]): (float(self.xi[r]), float(self.R[r]))
                for r in rows})
        return out


class PackedCursor:
    """The position of an active sequence in a :class:`PackedEST`, as
    :class:`fest.structures.est.Cursor`."""

    __slots__ = ("node", "packed")

    def __init__(self, packed: PackedEST, node: int) -> None:
        self.packed, self.node = packed, node

    def next_action(self, observed_state: Sequence[int]) -> int | None:
        """Follow the child whose continuation contains ``observed_state`` with the largest
        R (ties: the lowest action); None when no child contains it."""
        packed = self.packed
        key = packed._key(observed_state)
        best: tuple[int, float] | None = None
        for child in packed._children(self.node):  # in action order: ties keep the first
            row = packed._tuple(child, key)
            if row is not None and (best is None or packed.R[row] > best[1]):
                best = (child, float(packed.R[row]))
        if best is None:
            return None
        self.node = best[0]
        return int(packed.action[best[0]])


#: A graph-node label in a packed graph: ``(variable, value)``; the EMPTY node is (-1, -1).
_EMPTY_ROW = (-1, -1)


def _label_row(label: tuple[int, ...]) -> tuple[int, int]:
    return (label[0], label[1]) if label else _EMPTY_ROW


def _byte_order(rows: Sequence[Sequence[int]], width: int) -> list[int]:
    """Positions of ``rows`` sorted by their :func:`_keys` byte strings."""
    keys = _keys(np.array(rows, dtype=INT).reshape(len(rows), width)) if rows else []
    return sorted(range(len(rows)), key=lambda i: keys[i].tobytes())


class PackedFactoredEST(_PackedTree):
    """A packed Factored-EST: the read API of :class:`~fest.structures.factored_est.FactoredEST`
    from flat arrays (both linking modes, both decays, both start stores).

    Made by :meth:`fest.structures.factored_est.FactoredEST.pack`. The
    nodes are numbered as in :class:`PackedEST`; nodes ``1 .. n_trees`` are the root
    children (stores of initial states), every later node ``j`` a difference graph (graph
    ``j - n_trees - 1``).

    - Decision trees (``starts="tree"``): one forest of tree nodes, breadth first, the
      roots ``0 .. n_trees - 1`` first; tree node ``u`` has the value ``tree_value[u]`` of
      the edge into it and, at depth < k, the children ``tree_first[u] ..
      tree_first[u + 1] - 1`` in value order; the nodes at depth k are the leaves, leaf
      ``u - len(tree_first) + 1`` with ``leaf_xi`` and ``leaf_R``.
    - Delta-coded starts (``starts="delta"``): records ``rec_parent`` (-1 for a keyframe)
      with ``rec_items[rec_start[r]:rec_start[r + 1]]`` (a keyframe's values, or the label
      ids of a delta), numbered by ``rec_hash`` (the hash of the record's state: the index
      that finds a state's record); root child ``t`` has the leaves ``leaf_start[t] ..
      leaf_start[t + 1] - 1``, sorted by their record ``leaf_record``. The interned labels
      are the rows of ``labels``, sorted, and graph nodes refer to them by number.
    - Difference graphs: graph ``g`` has the graph nodes ``graph_start[g] ..
      graph_start[g + 1] - 1`` sorted by label (``graph_label``: rows ``(variable,
      value)``, or label numbers with delta-coded starts); a link from graph node ``n`` to
      ``m`` is ``n * 2**32 + m`` in the sorted ``link_keys``; graph node ``n`` holds the entries
      ``entry_start[n] .. entry_start[n + 1] - 1``, sorted by link: ``entry_link`` (a leaf
      number; in mode "exact" below depth 2 the number of the parent graph's entry),
      ``entry_R``, ``entry_xi`` and, in mode "exact", the graph nodes of its key but the
      last, ``key_nodes[key_start[e]:key_start[e + 1]]``.

    Parameters
    ----------
    structure : FactoredEST

    Examples
    --------
    >>> from fest.settings import Settings
    >>> from fest.structures.factored_est import FactoredEST
    >>> from fest.structures.history import History
    >>> f = FactoredEST(Settings(gamma=0.5))
    >>> f.add_history(History([(0, 0), (1, 0), (1, 1), (0, 0)], [2, 0, 1], [0.0, 0.0, 8.0]))
    >>> packed = f.pack()
    >>> packed.actions_at((0, 0))
    [(2, 2.0)]
    >>> cursor = packed.activate((0, 0), 2)
    >>> cursor.next_action((1, 0)), cursor.next_action((1, 1)), cursor.next_action((0, 0))
    (0, 1, None)
    """

    def __init__(self, structure: Any) -> None:
        nodes, first, actions, psi = _breadth_first(structure.root)
        self.mode, self.starts = structure.mode, structure.starts
        self.n_variables: int | None = structure.n_variables
        self.units = int(structure.size())
        self.first_child, self.action, self.psi = _ints(first), _ints(actions), _values(psi)
        self.value_counts = _ints(() if structure.variables is None else
                                  (len(v.values) for v in structure.variables))
        self.n_trees = first[1] - first[0]
        trees = nodes[1:1 + self.n_trees]
        leaves = (self._pack_trees if self.starts == "tree" else self._pack_records)(
            structure, trees)
        self._pack_graphs(nodes[1 + self.n_trees:], leaves)

    # -- packing ----------------------------------------------------------------------------
    def _pack_trees(self, structure: Any, trees: list[Any]) -> dict[int, int]:
        """The decision trees as one forest; returns leaf number by id of the live leaf."""
        k = self.n_variables or 0
        level: list[tuple[int, State]] = [(t, ()) for t in range(len(trees))]
        all_leaves = sorted(((t, leaf) for t, tree in enumerate(trees)
                             for leaf in tree.content.leaves()),
                            key=lambda item: (item[0], item[1].state))
        values, first = [-1] * len(level), []
        for depth in range(1, k + 1):
            below = list(dict.fromkeys((t, leaf.state[:depth]) for t, leaf in all_leaves))
            counts = dict.fromkeys(level, 0)
            for t, prefix in below:
                counts[(t, prefix[:-1])] += 1
            offset = len(values)
            for parent in level:
                first.append(offset)
                offset += counts[parent]
            values.extend(prefix[-1] for _, prefix in below)
            level = below
        first.append(len(values))
        by_prefix = {item: i for i, item in enumerate(level)}
        self.tree_value, self.tree_first = _ints(values), _ints(first)
        self.leaf_xi = _values(leaf.xi for _, leaf in all_leaves)
        self.leaf_R = _values(leaf.R for _, leaf in all_leaves)
        return {id(leaf): by_prefix[(t, leaf.state)] for t, leaf in all_leaves}

    def _pack_records(self, structure: Any, trees: list[Any]) -> dict[int, int]:
        """Delta-coded starts: labels, records and leaves; returns leaf number by id."""
        labels, records = structure.saved_starts()
        label_rows = [_label_row(label) for label in labels]
        order = _byte_order(label_rows, 2)
        label_id = {labels[i]: n for n, i in enumerate(order)}
        self.labels = _rows([label_rows[i] for i in order], 2)
        states: list[State] = []
        for parent, delta in records:  # parents first: decode each from its parent
            if parent < 0:
                states.append(tuple(delta))
                continue
            state = list(states[parent])
            for var, value in delta:
                state[var] = value
            states.append(tuple(state))
        order = sorted(range(len(records)), key=lambda i: (hash(states[i]), states[i]))
        number = {i: n for n, i in enumerate(order)}
        record_of = {states[i]: number[i] for i in order}
        starts, items = [0], []
        for i in order:
            parent, delta = records[i]
            items.extend(delta if parent < 0 else (label_id[pair] for pair in delta))
            starts.append(len(items))
        self.rec_parent = _ints(number[records[i][0]] if records[i][0] >= 0 else -1
                                for i in order)
        self.rec_start, self.rec_items = _ints(starts), _ints(items)
        self.rec_hash = _frozen(np.fromiter((hash(states[i]) for i in order), dtype=np.int64))
        leaf_rows = [(t, record_of[leaf.state], leaf) for t, tree in enumerate(trees)
                     for leaf in tree.content.leaves()]
        leaf_rows.sort(key=lambda row: row[:2])
        self.leaf_start = _ints(np.searchsorted([t for t, _, _ in leaf_rows],
                                                np.arange(len(trees) + 1)))
        self.leaf_record = _ints(r for _, r, _ in leaf_rows)
        self.leaf_xi = _values(leaf.xi for _, _, leaf in leaf_rows)
        self.leaf_R = _values(leaf.R for _, _, leaf in leaf_rows)
        return {id(leaf): n for n, (_, _, leaf) in enumerate(leaf_rows)}

    def _pack_graphs(self, graphs: list[Any], leaves: dict[int, int]) -> None:
        """The difference graphs, parents before children (entry links are numbered)."""
        exact = self.mode == "exact"
        links = leaves  # what an entry's link is numbered by: leaves, then entries (exact)
        entries: dict[int, int] = {}
        graph_start, labels, links_made, entry_start = [0], [], [], [0]
        entry_link, entry_R, entry_xi, key_start, key_nodes = [], [], [], [0], []
        depth_of = self._depths()
        label_id = {} if self.starts == "tree" else {
            (tuple(row) if row != list(_EMPTY_ROW) else ()): n
            for n, row in enumerate(self.labels.tolist())}
        for g, node in enumerate(graphs):
            if exact and depth_of[g] > 2:
                links = entries
            graph = node.content
            rows = [_label_row(label) for label in graph.nodes]
            if self.starts == "delta":
                rows = [(label_id[label], 0) for label in graph.nodes]
            order = _byte_order(rows, 2)
            present = list(graph.nodes)
            base = len(labels)
            number = {present[i]: base + n for n, i in enumerate(order)}
            for i in order:
                labels.append(rows[i] if self.starts == "tree" else rows[i][:1])
                gnode = graph.nodes[present[i]]
                links_made.extend((number[present[i]] << 32) | number[target]
                                  for target in gnode.out)
                held = []
                for entry in gnode.D.values():
                    key = () if entry.diff is None else tuple(
                        number[label] for label in entry.diff[:-1])
                    held.append((links[id(entry.link)], key, entry))
                held.sort(key=lambda row: row[:2])
                for link, key, entry in held:
                    entries[id(entry)] = len(entry_link)
                    entry_link.append(link)
                    entry_R.append(entry.R)
                    entry_xi.append(entry.xi)
                    key_nodes.extend(key)
                    key_start.append(len(key_nodes))
                entry_start.append(len(entry_link))
            graph_start.append(len(labels))
        self.graph_start = _ints(graph_start)
        self.graph_label = _rows(labels, 2 if self.starts == "tree" else 1)
        self.link_keys = _frozen(np.array(sorted(links_made), dtype=np.int64))
        self.entry_start = _ints(entry_start)
        self.entry_link, self.entry_R, self.entry_xi = _ints(entry_link), _values(entry_R), \
            _values(entry_xi)
        if exact:
            self.key_start, self.key_nodes = _ints(key_start), _ints(key_nodes)
        # views of the searched rows as byte strings (no bytes of their own)
        self._label_keys = _keys(self.graph_label) if self.starts == "tree" else \
            self.graph_label.ravel()
        if self.starts == "delta":
            self._labels_keys = _keys(self.labels)

    def _depths(self) -> list[int]:
        """The depth of every graph (node ``n_trees + 1 + g`` is graph ``g``)."""
        depth = [0] * len(self.action)
        for node in range(len(self.action)):
            for child in self._children(node):
                depth[child] = depth[node] + 1
        return depth[1 + self.n_trees:]

    # -- reading ----------------------------------------------------------------------------
    def _check_state(self, state: Sequence[int]) -> State:
        """``state`` as a tuple, checked as the live structure checks it."""
        state = _check_width(state, self.n_variables)
        sizes = self.value_counts.tolist() or None
        for i, value in enumerate(state):
            size = sizes[i] if sizes is not None else None
            if not is_int(value) or value < 0 or (size is not None and value >= size):
                expected = f"an index in [0, {size})" if size is not None else "an index >= 0"
                raise InvalidStateError(
                    f"state {state!r}: value {value!r} of variable {i} is not {expected}")
        return state

    def _starts(self, state: State) -> dict[int, int]:
        """Leaf number by root child (0 .. n_trees - 1) of every store holding ``state``."""
        found = {}
        if self.starts == "tree":
            n_inner = len(self.tree_first) - 1
            for t in range(self.n_trees):
                u: int | None = t
                for value in state:
                    u = _find(self.tree_value, int(self.tree_first[u]),
                              int(self.tree_first[u + 1]), value)
                    if u is None:
                        break
                if u is not None:
                    found[t] = u - n_inner
            return found
        record = self._record(state)
        if record is not None:
            for t in range(self.n_trees):
                leaf = _find(self.leaf_record, int(self.leaf_start[t]),
                             int(self.leaf_start[t + 1]), record)
                if leaf is not None:
                    found[t] = leaf
        return found

    def _record(self, state: State) -> int | None:
        """The number of the record of ``state`` (delta-coded starts), or None."""
        h = hash(state)
        lo, hi = int(self.rec_hash.searchsorted(h)), int(self.rec_hash.searchsorted(h, "right"))
        for r in range(lo, hi):
            if self._decode(r) == state:
                return r
        return None

    def _decode(self, record: int) -> State:
        """The state of a record: its keyframe with the deltas of its chain applied."""
        chain = []
        while self.rec_parent[record] >= 0:
            chain.append(record)
            record = int(self.rec_parent[record])
        state = self.rec_items[self.rec_start[record]:self.rec_start[record + 1]].tolist()
        for r in reversed(chain):
            for label in self.rec_items[self.rec_start[r]:self.rec_start[r + 1]].tolist():
                var, value = self.labels[label].tolist()
                state[var] = value
        return tuple(state)

    def _graph_node(self, graph: int, label: tuple[int, ...]) -> int | None:
        """The number of the graph node ``label`` of graph ``graph``, or None."""
        row = _label_row(label)
        if not all(-1 <= v <= _INT_MAX for v in row):
            return None
        key: Any = _keys(np.array([row], dtype=INT))[0]
        if self.starts == "delta":
            key = _find(self._labels_keys, 0, len(self._labels_keys), key)
            if key is None:
                return None
        return _find(self._label_keys, int(self.graph_start[graph]),
                     int(self.graph_start[graph + 1]), key)

    def _entry(self, node: int, S: tuple[tuple[int, int], ...], link: int) -> int | None:
        """The entry of the graph of F-EST node ``node`` for the step ``S`` from ``link``."""
        graph = node - self.n_trees - 1
        path: list[int] = []
        for label in S or ((),):
            n = self._graph_node(graph, label)
            if n is None or (path and _find(self.link_keys, 0, len(self.link_keys),
                                            (path[-1] << 32) | n) is None):
                return None
            path.append(n)
        last = path[-1]
        lo, hi = int(self.entry_start[last]), int(self.entry_start[last + 1])
        links = self.entry_link[lo:hi]
        lo, hi = lo + int(links.searchsorted(link)), lo + int(links.searchsorted(link, "right"))
        if self.mode == "thesis":
            return lo if lo < hi else None
        key = path[:-1] if S else []
        for e in range(lo, hi):
            if self.key_nodes[self.key_start[e]:self.key_start[e + 1]].tolist() == key:
                return e
        return None

    def actions_at(self, state: Sequence[int]) -> list[tuple[int, float]]:
        """Root choices whose store of initial states contains ``state``, as
        :meth:`fest.structures.factored_est.FactoredEST.actions_at`.

        Raises
        ------
        InvalidStateError
            If ``state`` does not fit the structure's variables.
        """
        found = self._starts(self._check_state(state))
        return self._ranked([(int(self.action[1 + t]), float(self.leaf_R[leaf]))
                             for t, leaf in found.items()])

    def activate(self, state: Sequence[int], action: int) -> PackedFactoredCursor:
        """Start following the store reached by ``action`` from ``state``, as
        :meth:`fest.structures.factored_est.FactoredEST.activate`.

        Raises
        ------
        InvalidStateError, InvalidActionError
            As the structure's ``activate``: a state that does not fit, or no root edge
            ``action`` to a store containing ``state``.
        """
        state = self._check_state(state)
        child = self._child(0, action)
        leaf = self._starts(state).get(child - 1) if child is not None else None
        if child is None or leaf is None:
            usable = [a for a, _ in self.actions_at(state)]
            raise InvalidActionError(
                f"no root edge for action {action!r} whose decision tree contains state "
                f"{state}; usable there: {usable}")
        return PackedFactoredCursor(self, child, state, leaf)

    def lookup(self, states: Sequence[Sequence[int]],
               actions: Sequence[int]) -> tuple[float, float] | None:
        """(R, xi) stored for a concrete state path under an action sequence, or None, as
        :meth:`fest.structures.factored_est.FactoredEST.lookup` (which says what it raises).
        """
        check_lookup_path(states, actions)
        path = [self._check_state(s) for s in states]
        node = self._child(0, actions[0])
        leaf = self._starts(path[0]).get(node - 1) if node is not None else None
        if node is None or leaf is None:
            return None
        cursor = PackedFactoredCursor(self, node, path[0], leaf)
        stored = (float(self.leaf_R[leaf]), float(self.leaf_xi[leaf]))
        for i in range(1, len(path)):
            step = cursor.step(path[i], actions[i])
            if step is None:
                return None
            stored = step
        return stored


class PackedFactoredCursor:
    """Follows stored sequences of a :class:`PackedFactoredEST`, as
    :class:`fest.structures.factored_parts.FactoredCursor`."""

    __slots__ = ("link", "node", "packed", "state")

    def __init__(self, packed: PackedFactoredEST, node: int, state: State, leaf: int) -> None:
        self.packed = packed
        self.node: int | None = node
        self.state = state
        self.link = leaf

    @property
    def active(self) -> bool:
        """False once :meth:`next_action` has returned None."""
        return self.node is not None

    def _found(self, observed: State) -> list[tuple[int, int, int]]:
        """(child, action, entry) of every child graph containing the step to ``observed``."""
        packed, S = self.packed, state_diff(self.state, observed)
        found = []
        for child in packed._children(self.node):
            entry = packed._entry(child, S, self.link)
            if entry is not None:
                found.append((child, int(packed.action[child]), entry))
        return found

    def _move(self, child: int, entry: int, observed: State) -> None:
        self.node, self.state = child, observed
        if self.packed.mode == "exact":
            self.link = entry

    def next_action(self, observed_state: Sequence[int]) -> int | None:
        """The action of the child graph that contains the observed step, largest R first
        (ties: the smallest action); None when none does (the cursor is then inactive)."""
        if self.node is None:
            return None
        observed = tuple(observed_state)
        found = self._found(observed)
        if not found:
            self.node = None
            return None
        R = self.packed.entry_R
        child, action, entry = max(found, key=lambda f: (R[f[2]], -f[1]))
        self._move(child, entry, observed)
        return action

    def step(self, observed: State, action: int) -> tuple[float, float] | None:
        """Move by ``action`` to ``observed``: (R, xi) of the entry reached, or None."""
        for child, a, entry in self._found(observed):
            if a == action:
                self._move(child, entry, observed)
                return float(self.packed.entry_R[entry]), float(self.packed.entry_xi[entry])
        return None
