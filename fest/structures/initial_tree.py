"""Decision trees of initial states (thesis Sec. 3.1, Fig. 3.4).

Every child of the Factored-EST root is an :class:`InitialStateTree`: the initial
states of the histories whose first action labels the root edge. Internal node
``d`` tests variable ``d`` (the variables in the history order, so the variable is
implicit by depth); its edges are that variable's values; a path of length ``k``
(the number of variables) ends at a :class:`Leaf` holding the discounted return
``R`` and the eligibility ``xi`` of that state. Leaves are the *links* that the
difference-graph entries point to (Sec. 3.2), so they are compared by identity.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import networkx as nx

from fest.checks import check_int, is_int
from fest.errors import InvalidStateError
from fest.structures.decay import check_decay, decay_eagerly

__all__ = ["InitialStateTree", "Leaf", "StartStore", "StoredValue", "value_label"]

State = tuple[int, ...]


def value_label(variables: Sequence[Any] | None, var: int, value: int) -> tuple[str, object]:
    """(variable name, value label) of a value index, for people.

    Without ``variables`` the variable is called ``x<var>`` and the value is its index.

    Examples
    --------
    >>> from fest.models.factored import Variable
    >>> value_label([Variable("Pass", ("R", "G", "B", "Y", "T"))], 0, 4), value_label(None, 2, 3)
    (('Pass', 'T'), ('x2', 3))
    """
    if variables is None:
        return f"x{var}", value
    return variables[var].name, variables[var].values[value]


class StoredValue:
    """A stored pair (R, xi): a decision-tree leaf or a difference-graph entry.

    Compared and hashed by identity: two leaves or entries with equal numbers are
    still different links.
    """

    __slots__ = ("R", "xi")

    def __init__(self, R: float, xi: float = 1.0) -> None:
        self.R = float(R)
        self.xi = float(xi)

    def visit(self, R: float, alpha: float) -> None:
        """Increment xi and move R towards a new return (Alg. 12 lines 11-12 and 27-28).

        Examples
        --------
        >>> v = StoredValue(10.0)
        >>> v.visit(20.0, alpha=0.5); (v.R, v.xi)
        (15.0, 2.0)
        """
        self.xi += 1.0
        self.R += alpha * (R - self.R)


class Leaf(StoredValue):
    """A leaf of an :class:`InitialStateTree`: one initial state with its (R, xi).

    ``state`` is the path from the tree root to this leaf, kept for reading; it is
    not a stored item of the unit rule (the path already encodes it).
    """

    __slots__ = ("state",)

    def __init__(self, state: State, R: float, xi: float = 1.0) -> None:
        super().__init__(R, xi)
        self.state = state

    def __repr__(self) -> str:
        return f"Leaf(state={self.state}, R={self.R:g}, xi={self.xi:g})"


class StartStore:
    """What a store of initial states offers besides its storage: drawing and decay.

    :class:`InitialStateTree` (the thesis, Sec. 3.1) and
    :class:`fest.structures.delta_starts.DeltaStarts` (delta-coded states) store the same
    leaves; both read as the same tree of value-index prefixes, built from the leaves' states.
    A store has ``n_variables``, :meth:`leaves` in state order and :meth:`prune`.
    """

    __slots__ = ()
    n_variables: int
    n_edges: int
    #: Units of a leaf (xi, R) by the unit rule (docs/internals.md#size-units).
    LEAF_UNITS = 2

    def __len__(self) -> int:
        raise NotImplementedError

    def leaves(self) -> Iterator[Leaf]:
        raise NotImplementedError

    def prune(self, leaf: Leaf) -> None:
        raise NotImplementedError

    def insert(self, state: Sequence[int], R: float, alpha: float, *,
               check: bool = True) -> Leaf:
        raise NotImplementedError

    @property
    def units(self) -> int:
        """Units of the store's own items: 2 per tree edge, :attr:`LEAF_UNITS` per leaf
        (counters: O(1))."""
        return 2 * self.n_edges + self.LEAF_UNITS * len(self)

    def add_start(self, states: Sequence[State], diffs: Sequence[Any], first: int, R: float,
                  alpha: float) -> Leaf:
        """Add or visit the start ``states[first]`` of a path (Alg. 12 lines 10-14).

        ``diffs[i]`` is the difference set from ``states[i]`` to ``states[i + 1]``: a store
        that codes a state by its episode's previous one reads it; the states are checked.
        """
        return self.insert(states[first], R, alpha, check=False)

    def release(self) -> None:
        """Give back what the store shares with other stores, when its node is removed
        (nothing: a decision tree shares nothing)."""

    def to_networkx(self, variables: Sequence[Any] | None = None,
                    names: Mapping[StoredValue, str] | None = None) -> nx.DiGraph:
        """The tree as a DiGraph (for drawing): nodes are value-index prefixes, ``()`` the root.

        Internal nodes have ``kind="dt"`` and ``variable`` (the name tested there); leaves
        ``kind="leaf"``, ``state``, ``labels`` (name -> value label), ``R``, ``xi`` and
        ``name`` (from ``names``, else ""); edges ``kind="value"`` and ``value`` (the label).

        Parameters
        ----------
        variables : sequence of Variable, optional
            Names and value labels (:func:`value_label`).
        names : mapping of Leaf to str, optional
            Names shown for leaves (e.g. ``node1``: the links of Figs. 3.5, 3.6).

        Examples
        --------
        >>> t = InitialStateTree(2)
        >>> _ = t.insert((0, 1), R=5.0, alpha=0.1)
        >>> G = t.to_networkx()
        >>> sorted(G.edges(data="value")), G.nodes[(0, 1)]["labels"]
        ([((), (0,), 0), ((0,), (0, 1), 1)], {'x0': 0, 'x1': 1})
        """
        names = names or {}
        G = nx.DiGraph()
        G.add_node((), kind="dt", variable=value_label(variables, 0, 0)[0])
        for leaf in self.leaves():
            for d in range(self.n_variables):
                prefix, child = leaf.state[:d], leaf.state[:d + 1]
                if d + 1 < self.n_variables:
                    G.add_node(child, kind="dt", variable=value_label(variables, d + 1, 0)[0])
                else:
                    G.add_node(child, kind="leaf", state=leaf.state,
                               labels=dict(value_label(variables, i, v)
                                           for i, v in enumerate(leaf.state)),
                               R=leaf.R, xi=leaf.xi, name=names.get(leaf, ""))
                G.add_edge(prefix, child, kind="value",
                           value=value_label(variables, d, leaf.state[d])[1])
        return G

    def decay_leaves(self, xi_decay: float, threshold: float, *, check: bool = True) -> list[Leaf]:
        """Decay every xi and delete the leaves that fall below ``threshold`` (Alg. 15 17-22).

        The rule is :func:`~fest.structures.decay.decay_eagerly`'s, as for graph entries.

        Parameters
        ----------
        xi_decay, threshold : float
            Decay in (0, 1], and the xi a leaf must reach after the decay to stay.

        Returns
        -------
        list of Leaf
            LS: the deleted leaves, in state order; difference graphs drop the entries
            linked to them (Alg. 10).

        Raises
        ------
        InvalidSettingsError
            If ``xi_decay`` is outside (0, 1] or ``threshold`` is negative (unless
            ``check=False``).
        """
        if check:
            check_decay(xi_decay, threshold, "xi_decay")
        LS = decay_eagerly({leaf: leaf for leaf in self.leaves()}, xi_decay, threshold)
        for leaf in LS:
            self.prune(leaf)
        return LS


class InitialStateTree(StartStore):
    """A decision tree of initial states (Sec. 3.1).

    Parameters
    ----------
    n_variables : int
        Number of state variables ``k`` (>= 1); every state has ``k`` value indices.
    new_leaf : callable, optional
        Makes a new leaf as ``new_leaf(state, R)``; default :class:`Leaf` (Factored-EST's
        lazy decay passes a leaf type whose xi decays on read).

    Notes
    -----
    :meth:`lookup`, :meth:`insert` and :meth:`decay_leaves` check their arguments unless called
    with ``check=False``, as Factored-EST does at every step with states and settings it
    has validated already.

    Raises
    ------
    InvalidStateError
        If ``n_variables`` is not a positive integer.

    Examples
    --------
    >>> t = InitialStateTree(2)
    >>> leaf = t.insert((0, 1), R=5.0, alpha=0.1)
    >>> t.lookup((0, 1)) is leaf, t.lookup((1, 1))
    (True, None)
    >>> _ = t.insert((0, 2), R=1.0, alpha=0.1)
    >>> t.n_edges, len(t)          # the value 0 of variable 0 is shared
    (3, 2)
    >>> [l.state for l in t.decay_leaves(0.5, threshold=0.6)]   # both decay to xi 0.5
    [(0, 1), (0, 2)]
    >>> len(t), t.n_edges
    (0, 0)
    """

    __slots__ = ("_n_edges", "_n_leaves", "_root", "n_variables", "new_leaf")

    def __init__(self, n_variables: int,
                 new_leaf: Callable[[State, float], Leaf] = Leaf) -> None:
        self.n_variables = check_int("n_variables", n_variables, minimum=1,
                                     error=InvalidStateError)
        self.new_leaf = new_leaf
        # Internal node: dict value -> child; the child at depth k is a Leaf.
        self._root: dict[int, Any] = {}
        self._n_leaves = 0
        self._n_edges = 0

    def __len__(self) -> int:
        """Number of leaves (stored initial states)."""
        return self._n_leaves

    @property
    def n_edges(self) -> int:
        """Number of tree edges (each is one (value, link) pair of the unit rule)."""
        return self._n_edges

    def _check(self, state: Sequence[int]) -> State:
        state = tuple(state)
        if len(state) != self.n_variables:
            raise InvalidStateError(
                f"state {state!r} has {len(state)} values, expected {self.n_variables}")
        for value in state:
            if not is_int(value) or value < 0:
                raise InvalidStateError(
                    f"state {state!r} holds {value!r}, expected value indices (ints >= 0)")
        return state

    def lookup(self, state: Sequence[int], *, check: bool = True) -> Leaf | None:
        """The leaf of ``state``, or None when the tree does not contain it.

        Raises
        ------
        InvalidStateError
            If ``state`` is not ``n_variables`` value indices (unless ``check=False``).
        """
        node: Any = self._root
        for value in self._check(state) if check else state:
            node = node.get(value)
            if node is None:
                return None
        return node

    def insert(self, state: Sequence[int], R: float, alpha: float, *,
               check: bool = True) -> Leaf:
        """Add an initial state, or visit it when present (Sec. 3.1; Alg. 12 lines 10-14).

        The tree is walked variable by variable; a missing edge creates a new node.
        A new leaf gets ``(R, 1.0)``; an existing one has xi incremented and
        ``R <- R + alpha (R_new - R)``.

        Returns
        -------
        Leaf
            The leaf of ``state`` (the link that difference-graph entries use).

        Raises
        ------
        InvalidStateError
            If ``state`` is not ``n_variables`` value indices (unless ``check=False``).
        """
        state = self._check(state) if check else tuple(state)
        node = self._root
        for value in state[:-1]:
            child = node.get(value)
            if child is None:
                child = node[value] = {}
                self._n_edges += 1
            node = child
        leaf = node.get(state[-1])
        if leaf is None:
            leaf = node[state[-1]] = self.new_leaf(state, R)
            self._n_edges += 1
            self._n_leaves += 1
        else:
            leaf.visit(R, alpha)
        return leaf

    def prune(self, leaf: Leaf) -> None:
        """Delete a leaf and its ancestors up to the first one with another child.

        This is the classical deletion of Sec. 3.1.

        Raises
        ------
        InvalidStateError
            If ``leaf`` is not a leaf of this tree.
        """
        path = [self._root]
        for value in leaf.state[:-1]:
            child = path[-1].get(value)
            if not isinstance(child, dict):
                raise InvalidStateError(f"{leaf!r} is not a leaf of this tree")
            path.append(child)
        if path[-1].get(leaf.state[-1]) is not leaf:
            raise InvalidStateError(f"{leaf!r} is not a leaf of this tree")
        self._n_leaves -= 1
        for depth in range(self.n_variables - 1, -1, -1):
            del path[depth][leaf.state[depth]]
            self._n_edges -= 1
            if path[depth] or depth == 0:
                break

    def count_edges(self) -> int:
        """Number of tree edges counted edge by edge (:attr:`n_edges` is the counter)."""
        count, stack = 0, [self._root]
        while stack:
            node = stack.pop()
            count += len(node)
            stack.extend(child for child in node.values() if isinstance(child, dict))
        return count

    def leaves(self) -> Iterator[Leaf]:
        """The leaves, in order of their states (lexicographic value indices)."""
        stack: list[Any] = [self._root]
        while stack:
            node = stack.pop()
            if isinstance(node, Leaf):
                yield node
                continue
            for value in sorted(node, reverse=True):
                stack.append(node[value])
