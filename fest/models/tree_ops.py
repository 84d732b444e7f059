"""Ordered decision trees with shared subtrees: the engine of Regress, Merge and Simplify.

Structured dynamic programming (Boutilier, Dearden & Goldszmidt, IJCAI 1995; "Stochastic
dynamic programming with factored representations", AIJ 121, 2000; thesis Sec. 2.4.2)
combines trees again and again: add two trees, take the max of several, replace each test
of a next-state variable by its CPT. This module does that on *ordered* trees: every path
tests the variables in one fixed order, each at most once, so

- a test already fixed by the path never appears again (Simplify's first rule holds by
  construction),
- a node whose children are all equal is never built (Simplify's second rule), and
- equal subtrees are one object (hash-consing), so two trees are equal as functions exactly
  when they are the same object, and every operation is memoised on subtrees.

The order puts every next-state (``"t+1"``) test above every current-state (``"t"``) test,
each layer in the model's variable order: a tree over ``s`` and ``s'`` is then regressed
by walking its ``t+1`` layer only. :class:`Forest` holds the nodes of one such order;
:mod:`fest.models.sdp` converts to and from :class:`fest.models.tree.Tree`, which is what
users see. Float leaves are rounded to ``ndigits`` decimals when they are made, so float
noise (``0.1 + 0.2``) makes no split (docs/ambiguities.md#sdp-rounding).

Examples
--------
>>> from fest.models.tree import Tree, Variable
>>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
>>> forest = Forest([A, B])
>>> f = forest.from_tree(Tree.node(B, {0: Tree.leaf(1.0), 1: Tree.leaf(2.0)}))
>>> g = forest.from_tree(Tree.node(A, {0: Tree.leaf(0.5), 1: Tree.leaf(0.5)}))
>>> g is forest.leaf(0.5)                      # equal children: no node
True
>>> total = forest.apply(lambda x, y: x + y, [f, g])
>>> forest.to_tree(total)
Tree(B? {0: Tree.leaf(1.5), 1: Tree.leaf(2.5)})
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterator, Sequence
from typing import Any

from fest.errors import InvalidModelError
from fest.models.tree import Tree, Variable

__all__ = ["LEAF_KEY", "Forest", "Node", "digits_of"]

#: The order key of a leaf: after every variable.
LEAF_KEY = 1 << 30


class Node:
    """A node of a :class:`Forest`: a leaf (``key == LEAF_KEY``) or a test of ``key``.

    Nodes are made only by their forest (:meth:`Forest.leaf`, :meth:`Forest.node`), so two
    nodes of one forest are equal as functions exactly when they are the same object.
    """

    __slots__ = ("data", "key", "kids", "uid")

    def __init__(self, key: int, kids: tuple[Node, ...], data: Any, uid: int) -> None:
        self.key, self.kids, self.data, self.uid = key, kids, data, uid

    @property
    def is_leaf(self) -> bool:
        """True for a leaf."""
        return self.key == LEAF_KEY

    def __repr__(self) -> str:
        return f"Node(leaf {self.data!r})" if self.is_leaf else f"Node(key {self.key})"


class Forest:
    """The nodes of ordered trees over ``variables``, shared and memoised.

    Key ``i`` is variable ``i`` at ``t+1``; key ``n + i`` is variable ``i`` at ``t``
    (``n = len(variables)``): next-state tests come first, each layer in the order given.

    Parameters
    ----------
    variables : sequence of Variable
        The variables a tree may test, in order.
    ndigits : int, optional
        Float leaves are rounded to this many decimals (``round(v, ndigits)``); None keeps
        them as computed.

    Raises
    ------
    InvalidModelError
        If two variables share a name.
    """

    def __init__(self, variables: Sequence[Variable], ndigits: int | None = 12) -> None:
        self.variables = tuple(variables)
        self.n = len(self.variables)
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise InvalidModelError(f"variable names repeat: {names}")
        self.position = {name: i for i, name in enumerate(names)}
        self.ndigits = ndigits
        self.sizes = [len(v) for v in self.variables] * 2
        self._floats: dict[float, Node] = {}      # float leaves, by value
        self._leaves: dict[tuple, Node] = {}      # other leaves, by typed value
        self._nodes: dict[tuple, Node] = {}       # internal nodes, by (key, *kids)
        # computed tables of the weighted sums of :meth:`expectation`, by weights
        self._sums: dict[tuple[float, ...], dict[tuple[Node, ...], Node]] = {}
        self._uid = 0

    # -- making nodes -------------------------------------------------------------------
    def leaf(self, data: Hashable) -> Node:
        """The leaf holding ``data`` (a float rounded to ``ndigits``; any hashable)."""
        if data.__class__ is float:
            if self.ndigits is not None:
                data = round(data, self.ndigits) + 0.0  # + 0.0: no -0.0
            found = self._floats.get(data)
            if found is None:
                found = self._floats[data] = Node(LEAF_KEY, (), data, self._next())
            return found
        # typed keys: 1, 1.0 and True are different leaves, and so are (0, 1) and (0.0, 1.0)
        index = (tuple, tuple((x.__class__, x) for x in data)) if data.__class__ is tuple \
            else (data.__class__, data)
        found = self._leaves.get(index)
        if found is None:
            found = self._leaves[index] = Node(LEAF_KEY, (), data, self._next())
        return found

    def node(self, key: int, kids: Sequence[Node]) -> Node:
        """The node testing ``key`` with one child per value; ``kids[0]`` if all are equal.

        Every child must test only keys after ``key`` (the caller keeps the order).
        """
        first = kids[0]
        for kid in kids:
            if kid is not first:
                break
        else:
            return first
        index = (key, *kids)      # nodes hash by identity: equal nodes are one object
        found = self._nodes.get(index)
        if found is None:
            found = self._nodes[index] = Node(key, tuple(kids), None, self._next())
        return found

    def _next(self) -> int:
        self._uid += 1
        return self._uid

    def key(self, variable: Variable, time: str) -> int:
        """The order key of ``variable`` tested at ``time``.

        Raises
        ------
        InvalidModelError
            If the variable is not one of the forest's (or differs from it).
        """
        i = self.position.get(variable.name)
        if i is None or self.variables[i] != variable:
            raise InvalidModelError(f"the tree tests {variable!r}, which is not one of "
                                    f"{[v.name for v in self.variables]}")
        return i if time == "t+1" else self.n + i

    def variable_of(self, key: int) -> tuple[Variable, str]:
        """The variable and time tested by ``key``."""
        return (self.variables[key], "t+1") if key < self.n else (self.variables[key - self.n], "t")

    # -- the operations ---------------------------------------------------------------
    def apply(self, fn: Callable[..., Hashable], nodes: Sequence[Node], *,
              cache: dict[tuple[Node, ...], Node] | None = None,
              known: Callable[[tuple[Node, ...]], Node | None] | None = None) -> Node:
        """The tree of ``fn(leaf_1, ..., leaf_m)``: the m-ary Merge of ordered trees.

        Memoised on the tuple of subtrees, so the work is at most the product of the
        sizes and usually far less.

        Parameters
        ----------
        fn : callable (leaf data, ...) -> hashable
        nodes : sequence of Node
        cache : dict, optional
            The memo, kept by the caller to share results between calls with the same
            ``fn`` (a computed table, as decision-diagram packages keep one per operator):
            it maps a tuple of subtrees to the tree of ``fn`` on them. Only ever pass one
            dict to calls whose ``fn`` computes the same function.
        known : callable (tuple of Node) -> Node or None, optional
            A terminal case: the result for these subtrees when it is known without going
            down to the leaves (such as ``x * 0 = 0``), else None. It must return the
            tree that recursion would build.
        """
        memo: dict[tuple[Node, ...], Node] = {} if cache is None else cache
        sizes, leaf, node = self.sizes, self.leaf, self.node

        def rec(ns: tuple[Node, ...]) -> Node:
            found = memo.get(ns)
            if found is not None:
                return found
            out = None if known is None else known(ns)
            if out is None:
                top = min([nd.key for nd in ns])
                if top == LEAF_KEY:
                    out = leaf(fn(*[nd.data for nd in ns]))
                else:   # the j-th child of the nodes testing top, the others as they are
                    size = sizes[top]
                    out = node(top, [rec(kids) for kids in zip(
                        *[nd.kids if nd.key == top else (nd,) * size for nd in ns], strict=True)])
            memo[ns] = out
            return out

        return rec(tuple(nodes))

    def branch(self, key: int, kids: Sequence[Node]) -> Node:
        """The tree that follows ``kids[j]`` where ``key`` has value ``j``, kept in order.

        The kids may test keys before ``key``: those tests are moved above it.
        """
        cache: dict[tuple[Node, ...], Node] = {}
        sizes, node = self.sizes, self.node

        def rec(ks: tuple[Node, ...]) -> Node:
            found = cache.get(ks)
            if found is not None:
                return found
            top = min(key, *[k.key for k in ks])
            if top == key:
                out = node(key, [k.kids[j] if k.key == key else k for j, k in enumerate(ks)])
            else:
                out = node(top, [rec(tuple([k.kids[j] if k.key == top else k for k in ks]))
                                 for j in range(sizes[top])])
            cache[ks] = out
            return out

        return rec(tuple(kids))

    def from_tree(self, tree: Tree, data: Callable[[Any], Hashable] | None = None) -> Node:
        """The ordered form of a :class:`~fest.models.tree.Tree` (default branches expanded).

        ``data`` turns each leaf's data into a hashable (default: kept; a float is rounded).
        """
        memo: dict[int, Node] = {}

        def rec(t: Tree) -> Node:
            found = memo.get(id(t))
            if found is not None:
                return found
            if t.is_leaf:
                out = self.leaf(t.data if data is None else data(t.data))
            else:
                key = self.key(t.variable, t.time)
                out = self.branch(key, [rec(t.child(v)) for v in t.variable.values])
            memo[id(t)] = out
            return out

        return rec(tree)

    def to_tree(self, root: Node, data: Callable[[Any], Any] | None = None) -> Tree:
        """The :class:`~fest.models.tree.Tree` of ``root`` (shared subtrees stay shared)."""
        memo: dict[int, Tree] = {}

        def rec(n: Node) -> Tree:
            found = memo.get(n.uid)
            if found is not None:
                return found
            if n.is_leaf:
                out = Tree.leaf(n.data if data is None else data(n.data))
            else:
                var, time = self.variable_of(n.key)
                out = Tree.node(var, dict(zip(var.values, map(rec, n.kids), strict=True)),
                                time=time)
            memo[n.uid] = out
            return out

        return rec(root)

    def prime(self, root: Node) -> Node:
        """The same function of the next state: every ``t`` test becomes a ``t+1`` test.

        Raises
        ------
        InvalidModelError
            If ``root`` already tests a next-state variable.
        """
        memo: dict[Node, Node] = {}
        n = self.n

        def rec(nd: Node) -> Node:
            if nd.is_leaf:
                return nd
            found = memo.get(nd)
            if found is None:
                if nd.key < n:
                    raise InvalidModelError("prime: the tree already tests the next state")
                found = memo[nd] = self.node(nd.key - n, [rec(k) for k in nd.kids])
            return found

        return rec(root)

    def regress(self, root: Node, cpt: Callable[[int], Node],
                cache: dict[tuple[Node, ...], Node] | None = None) -> Node:
        """Regress: ``sum_s' P(s' | s) f(s, s')`` for the tree ``f`` of ``root`` (PRegress).

        ``cpt(i)`` is the ordered CPT of variable ``i``: a tree over the current state
        whose leaves are tuples of probabilities, one per value of the variable. Without
        synchronic arcs the next values are independent given ``s``, so a test of
        ``x_i'`` with children ``f_j`` regresses to ``sum_j P(x_i' = j | s) Regress(f_j)``
        (:meth:`expectation`); the order guarantees ``f_j`` tests ``x_i'`` no more. The
        ``t`` layer is kept. ``cache`` is the computed table of :meth:`expectation`: one
        dict may serve every call on this forest (other actions, later sweeps).
        """
        memo: dict[Node, Node] = {}
        n = self.n
        table: dict[tuple[Node, ...], Node] = {} if cache is None else cache

        def rec(nd: Node) -> Node:
            if nd.key >= n:       # a leaf or the current-state layer: nothing to regress
                return nd
            found = memo.get(nd)
            if found is None:
                found = memo[nd] = self.expectation(cpt(nd.key), [rec(k) for k in nd.kids],
                                                    table)
            return found

        return rec(root)

    def expectation(self, dist: Node, kids: Sequence[Node],
                    cache: dict[tuple[Node, ...], Node] | None = None) -> Node:
        """The tree of ``sum_j p_j(s) kids[j](s)``, where ``dist`` has the leaves ``(p_j)``.

        Once the path fixes the distribution, only the outcomes of positive probability
        are merged further, and a certain outcome is its subtree itself: the same tree,
        and the same floats, as merging every child down to the leaves.
        ``cache`` is a computed table shared by calls (see :meth:`apply`).
        """
        def known(ns: tuple[Node, ...]) -> Node | None:
            first = ns[0]
            if first.key != LEAF_KEY:
                return None
            live = [(p, kid) for p, kid in zip(first.data, ns[1:], strict=True) if p]
            if not live:
                return self.leaf(0.0)
            if len(live) == 1 and live[0][0] == 1.0:
                return live[0][1]          # 0.0 + 1.0 * v is v
            weights = tuple(p for p, _ in live)
            return self.apply(lambda *values: _expect(weights, *values),
                              [kid for _, kid in live],
                              cache=self._sums.setdefault(weights, {}))

        return self.apply(_expect, [dist, *kids], cache=cache, known=known)

    # -- reading ----------------------------------------------------------------------
    def reachable(self, root: Node) -> Iterator[Node]:
        """Every distinct node under ``root`` once (the shared graph, not the tree)."""
        seen: set[int] = set()
        stack = [root]
        while stack:
            nd = stack.pop()
            if nd.uid in seen:
                continue
            seen.add(nd.uid)
            yield nd
            stack.extend(nd.kids)

    def leaf_data(self, root: Node) -> list[Any]:
        """The data of the distinct leaves under ``root``."""
        return [nd.data for nd in self.reachable(root) if nd.is_leaf]

    def max_abs(self, root: Node) -> float:
        """The largest ``|leaf|`` under ``root`` (numeric leaves)."""
        return max(abs(v) for v in self.leaf_data(root))

    def evaluate(self, root: Node, obs: Sequence[int],
                 next_obs: Sequence[int] | None = None) -> Any:
        """The leaf reached by the value indices ``obs`` (and ``next_obs`` for ``t+1``)."""
        nd, n = root, self.n
        while not nd.is_leaf:
            nd = nd.kids[obs[nd.key - n] if nd.key >= n else next_obs[nd.key]]
        return nd.data


def _expect(dist: Sequence[float], *values: float) -> float:
    """``sum_j dist[j] * values[j]`` over the outcomes of positive probability, in order."""
    total = 0.0
    for p, v in zip(dist, values, strict=True):
        if p:
            total += p * v
    return total


def digits_of(tolerance: float) -> int:
    """The decimals that round to ``tolerance``: ``ceil(-log10(tolerance))``.

    >>> digits_of(1e-12), digits_of(0.005)
    (12, 3)
    """
    return math.ceil(-math.log10(tolerance) - 1e-9)
