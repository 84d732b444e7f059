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

__all__ = ["LEAF_KEY", "TABLE_LIMIT", "Forest", "Node", "digits_of"]

#: The order key of a leaf: after every variable.
LEAF_KEY = 1 << 30
#: A computed table given to :meth:`Forest.apply` is emptied when a call finds it this
#: full, so that memory stays bounded; results are the same nodes either way.
TABLE_LIMIT = 1 << 18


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
        # the weighted sums of :meth:`expectation`, by weights: their function and table
        self._sums: dict[tuple[float, ...], tuple[Callable[..., float], dict]] = {}
        self._lazies: dict[tuple, _Lazy] = {}     # leaf computations of :meth:`compiled`
        self._kept: dict[int, Node] = {}           # the CPTs of :meth:`kept`, by variable
        self._recording = False
        self._uid = 0

    # -- making nodes -------------------------------------------------------------------
    def rounded(self, data: Hashable) -> Hashable:
        """``data`` as a leaf holds it: a float rounded to ``ndigits``, never -0.0."""
        if data.__class__ is float and self.ndigits is not None:
            return round(data, self.ndigits) + 0.0
        return data

    def leaf(self, data: Hashable) -> Node:
        """The leaf holding ``data`` (a float rounded to ``ndigits``; any hashable)."""
        data = self.rounded(data)
        if data.__class__ is float:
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
            dict to calls whose ``fn`` computes the same function. A call that finds it
            holding :data:`TABLE_LIMIT` entries empties it first.
        known : callable (tuple of Node) -> Node or None, optional
            A terminal case: the result for these subtrees when it is known without going
            down to the leaves (such as ``x * 0 = 0``), else None. It must return the
            tree that recursion would build.
        """
        if cache is None:
            memo: dict[tuple[Node, ...], Node] = {}
        else:
            memo = cache
            if len(memo) >= TABLE_LIMIT:     # a cache: clearing it changes no result
                memo.clear()
        sizes, leaf, node = self.sizes, self.leaf, self.node
        recording = self._recording

        def rec(ns: tuple[Node, ...]) -> Node:
            found = memo.get(ns)
            if found is not None:
                return found
            out = None if known is None else known(ns)
            if out is None:
                top = min([nd.key for nd in ns])
                if top == LEAF_KEY:
                    data = [nd.data for nd in ns]
                    if recording and any(x.__class__ is _Lazy for x in data):
                        out = leaf(self._defer(fn, data))
                    else:
                        out = leaf(fn(*data))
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
        are merged further, and a certain outcome is its subtree itself; the distribution
        of a variable that keeps its value (:meth:`kept`) is a :meth:`branch` on it: the
        same tree, and the same floats, as merging every child down to the leaves.
        ``cache`` is a computed table shared by calls (see :meth:`apply`).
        """
        args = (dist, *kids)
        if cache is not None:
            found = cache.get(args)
            if found is not None:
                return found
        if dist.key == LEAF_KEY:       # the distribution is known at the root already
            out = self._weighted(args)
        elif dist.key >= self.n and dist is self.kept(dist.key - self.n):   # kids[j] at x_i = j
            out = self.branch(dist.key, kids)
        else:
            return self.apply(_expect, args, cache=cache, known=self._weighted)
        if cache is not None:
            cache[args] = out
        return out

    def kept(self, i: int) -> Node:
        """The CPT of variable ``i`` when it keeps its value: ``P(x_i' = j | s) = [x_i = j]``.

        :meth:`expectation` with this distribution is :meth:`branch` on ``x_i``.
        """
        found = self._kept.get(i)
        if found is None:
            size = self.sizes[i]
            found = self._kept[i] = self.node(self.n + i, [
                self.leaf(tuple(float(j == k) for k in range(size))) for j in range(size)])
        return found

    def _weighted(self, ns: tuple[Node, ...]) -> Node | None:
        """The terminal case of :meth:`expectation`: ``ns[0]`` a leaf ``(p_j)``, ``ns[1:]``
        the children; None while ``ns[0]`` still tests a variable."""
        first = ns[0]
        if first.key != LEAF_KEY:
            return None
        live = [(p, kid) for p, kid in zip(first.data, ns[1:], strict=True) if p]
        if not live:
            return self.leaf(0.0)
        if len(live) == 1 and live[0][0] == 1.0:
            return live[0][1]          # 0.0 + 1.0 * v is v
        weights = tuple(p for p, _ in live)
        found = self._sums.get(weights)
        if found is None:
            found = self._sums[weights] = (lambda *values: _expect(weights, *values), {})
        return self.apply(found[0], [kid for _, kid in live], cache=found[1])

    # -- replaying the leaf arithmetic -----------------------------------------------
    def compiled(self, fn: Callable[[Node], Node]) -> Callable[[Node], Node]:
        """``fn``, replayed from a recording when its argument has a shape seen before.

        ``fn`` is a computation on trees of this forest (Merges, Regresses, ... with fixed
        other operands) whose result depends only on its argument, and which reads the
        argument's leaves only through the leaf functions it merges with (a terminal case
        of :meth:`apply` may read the fixed operands only). Two trees have the same
        *shape* when they differ only by the data of their leaves: then ``fn`` makes the
        same leaf computations on both, from the same operands, in the same places. The
        first argument of a shape is computed by ``fn``; at the second, ``fn`` runs once on
        a copy whose leaves are symbols, which records each leaf computation (its function
        and operands) and the result's tree over them; every later argument of that shape
        costs one pass over the recorded computations (each rounded as :meth:`leaf` does)
        and one over the result's nodes. The answer is the same node as ``fn``'s: the same
        floats in the same places, and equal trees of a forest are one node.
        """
        programs: dict[tuple, _Program | None] = {}

        def run(root: Node) -> Node:
            structure, leaves = _shape(root)
            program = programs.get(structure)
            if program is None:
                if structure not in programs:       # first seen: computed as it is
                    programs[structure] = None
                    return fn(root)
                program = programs[structure] = self._record(fn, structure, len(leaves))
            return program.replay(self, [nd.data for nd in leaves])

        return run

    def _record(self, fn: Callable[[Node], Node], structure: tuple, n_leaves: int) -> _Program:
        symbols = [self.leaf(_Lazy(None, (i,))) for i in range(n_leaves)]
        made: list[Node] = []
        for key, refs in structure:
            made.append(self.node(key, [symbols[~r] if r < 0 else made[r] for r in refs]))
        self._recording = True
        try:
            out = fn(made[-1] if made else symbols[0])
        finally:
            self._recording = False
        return _Program(out, n_leaves)

    def _defer(self, fn: Callable[..., Hashable], data: Sequence[Any]) -> _Lazy:
        """The leaf computation ``fn(*data)``, one object per function and typed operands."""
        index = (fn, *((x.__class__, x) for x in data))
        found = self._lazies.get(index)
        if found is None:
            found = self._lazies[index] = _Lazy(fn, tuple(data))
        return found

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


class _Lazy:
    """A leaf computation recorded by :meth:`Forest.compiled`: ``fn(*args)``, or the
    argument's leaf ``args[0]`` when ``fn`` is None. Operands may be lazy themselves."""

    __slots__ = ("args", "fn")

    def __init__(self, fn: Callable[..., Hashable] | None, args: tuple) -> None:
        self.fn, self.args = fn, args


class _Program:
    """The recording of :meth:`Forest.compiled` for one shape of argument.

    ``steps`` are the leaf computations in an order that puts operands first, each as
    ``(fn, operands, [(position, slot), ...])`` where a slot indexes the values (the
    argument's leaves, then the steps' results); ``build`` rebuilds the result's nodes
    children first: ``(None, slot)`` for a computed leaf, ``(LEAF_KEY, leaf)`` for a
    constant one, ``(key, [index in build])`` for a test of ``key``.
    """

    def __init__(self, out: Node, n_leaves: int) -> None:
        slot: dict[_Lazy, int] = {}
        self.steps: list[tuple[Callable[..., Hashable], list, list[tuple[int, int]]]] = []

        def value(x: Any) -> int | None:     # the slot of a lazy operand, after its own
            if x.__class__ is not _Lazy:
                return None
            if x.fn is None:
                return x.args[0]
            found = slot.get(x)
            if found is None:
                operands = list(x.args)
                where = [(k, s) for k, a in enumerate(operands)
                         if (s := value(a)) is not None]
                self.steps.append((x.fn, operands, where))
                found = slot[x] = n_leaves + len(self.steps) - 1
            return found

        self.build: list[tuple[int | None, Any]] = []
        index: dict[Node, int] = {}

        def visit(nd: Node) -> int:
            found = index.get(nd)
            if found is None:
                if nd.key == LEAF_KEY:
                    s = value(nd.data)
                    self.build.append((LEAF_KEY, nd) if s is None else (None, s))
                else:
                    self.build.append((nd.key, [visit(k) for k in nd.kids]))
                found = index[nd] = len(self.build) - 1
            return found

        visit(out)

    def replay(self, forest: Forest, leaves: list[Any]) -> Node:
        """The result for an argument whose leaves hold ``leaves`` (in shape order)."""
        values, rounded, leaf, node = list(leaves), forest.rounded, forest.leaf, forest.node
        for fn, operands, where in self.steps:
            args = operands.copy()
            for k, s in where:
                args[k] = values[s]
            values.append(rounded(fn(*args)))
        made: list[Node] = []
        for key, what in self.build:
            if key is None:
                made.append(leaf(values[what]))
            elif key == LEAF_KEY:
                made.append(what)
            else:
                made.append(node(key, [made[k] for k in what]))
        return made[-1]


def _shape(root: Node) -> tuple[tuple, list[Node]]:
    """The shape of ``root`` and its distinct leaves in shape order.

    The shape is the list, children first, of the internal nodes as ``(key, refs)``: a ref
    ``r >= 0`` is the ``r``-th internal node, ``r < 0`` the ``~r``-th leaf.
    """
    leaves: list[Node] = []
    structure: list[tuple[int, tuple[int, ...]]] = []
    ref: dict[Node, int] = {}

    def rec(nd: Node) -> int:
        found = ref.get(nd)
        if found is None:
            if nd.key == LEAF_KEY:
                leaves.append(nd)
                found = ~(len(leaves) - 1)
            else:
                structure.append((nd.key, tuple([rec(k) for k in nd.kids])))
                found = len(structure) - 1
            ref[nd] = found
        return found

    rec(root)
    return tuple(structure), leaves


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
