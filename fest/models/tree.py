"""Variables and decision trees over them (thesis Sec. 2.4.1, Figs. 2.3, 2.4).

A :class:`Variable` is a named finite domain; a :class:`Tree` tests variables at its internal
nodes and holds data at its leaves: a distribution for a CPT, a number for a reward or a
value, an action for a policy. :mod:`fest.models.factored` builds factored MDPs from them.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import networkx as nx

from fest.checks import is_int, is_real
from fest.errors import InvalidModelError, InvalidStateError

__all__ = ["DISTRIBUTION_TOLERANCE", "TIMES", "Tree", "Variable"]

#: Largest allowed |sum of a CPT leaf - 1|.
DISTRIBUTION_TOLERANCE = 1e-8
#: The times a tree node can test: the state before (``"t"``) or after (``"t+1"``) the action.
TIMES = ("t", "t+1")


@dataclass(frozen=True)
class Variable:
    """A state variable with a finite domain (thesis Sec. 2.4.1: ``Dom(x)``).

    Parameters
    ----------
    name : str
    values : sequence of hashable
        The labels of the values, in order; an observation holds the *index* of a label.

    Raises
    ------
    InvalidModelError
        If the name is empty, the domain is empty, or a label repeats.

    Examples
    --------
    >>> x = Variable("x", (1, 2, 3, 4, 5))
    >>> len(x), x.index(3)
    (5, 2)
    >>> x.index(7)
    Traceback (most recent call last):
    ...
    fest.errors.InvalidStateError: 7 is not a value of variable 'x'; expected one of (1, 2, 3, 4, 5)
    """

    name: str
    values: tuple

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidModelError(f"a variable name must be a non-empty str, got {self.name!r}")
        values = tuple(self.values)
        if not values:
            raise InvalidModelError(f"variable {self.name!r} has an empty domain")
        if len(set(values)) != len(values):
            raise InvalidModelError(f"variable {self.name!r} has repeated values {values!r}")
        object.__setattr__(self, "values", values)

    def __len__(self) -> int:
        return len(self.values)

    def index(self, label: Any) -> int:
        """Index of ``label`` in the domain.

        Raises
        ------
        InvalidStateError
            If ``label`` is not a value of the variable.
        """
        try:
            return self.values.index(label)
        except ValueError:
            raise InvalidStateError(
                f"{label!r} is not a value of variable {self.name!r}; expected one of "
                f"{self.values!r}") from None


@dataclass(frozen=True, repr=False)
class Tree:
    """An immutable decision tree over variables (thesis Figs. 2.3, 2.4, 4.1; Sec. 3.1).

    An internal node tests one variable and has one child per value (``branches``) and
    optionally a ``default`` child for the values not listed. A leaf holds data: a
    distribution ``{label: probability}`` over the target variable for a CPT, a float
    for a reward, an action for a policy, a value for a value tree. Build trees with
    :meth:`leaf`, :meth:`node` or :meth:`from_function`.

    Parameters
    ----------
    data : object
        The leaf data (leaves only). A mapping is stored read-only.
    variable : Variable, optional
        The tested variable (internal nodes only).
    branches : tuple of (label, Tree)
        The children by value label.
    default : Tree, optional
        The child for every value not in ``branches``.
    time : {"t", "t+1"}
        Whether the node tests the state before (``"t"``) or after (``"t+1"``) the
        action; a reward that depends on the next state (room's +1 on reaching the goal)
        tests ``"t+1"``. CPTs test only ``"t"`` (no synchronic arcs).

    Raises
    ------
    InvalidModelError
        If a branch label is not a value of the tested variable, repeats, a child is not
        a Tree, some value has no child and there is no default, or ``time`` is unknown.

    Examples
    --------
    The CPT of A of Fig. 2.3 (A, B binary): A stays true; from A = 0 it becomes true with
    probability 0.6 when B = 1 (0.2 when B = 0 is our completion: the figure is an image).

    >>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
    >>> cpt = Tree.node(A, {1: Tree.leaf({1: 1.0}),
    ...                     0: Tree.node(B, {1: Tree.leaf({1: 0.6, 0: 0.4}),
    ...                                      0: Tree.leaf({1: 0.2, 0: 0.8})})})
    >>> dict(cpt.evaluate({"A": 0, "B": 1}))
    {1: 0.6, 0: 0.4}
    >>> [v.name for v in cpt.tested_variables()], cpt.n_nodes()
    (['A', 'B'], 5)
    """

    data: Any = None
    variable: Variable | None = None
    branches: tuple = ()
    default: Tree | None = None
    time: str = "t"
    _children: Mapping = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        _check_time(self.time)
        if self.variable is None:
            if self.branches or self.default is not None:
                raise InvalidModelError("a leaf has no branches and no default child")
            if isinstance(self.data, Mapping):
                object.__setattr__(self, "data", types.MappingProxyType(dict(self.data)))
            return
        var = self.variable
        if not isinstance(var, Variable):
            raise InvalidModelError(f"a tree node tests a Variable, got {var!r}")
        children: dict = {}
        for label, child in tuple(self.branches):
            if label not in var.values:
                raise InvalidModelError(
                    f"branch label {label!r} is not a value of variable {var.name!r}; "
                    f"expected one of {var.values!r}")
            if label in children:
                raise InvalidModelError(f"branch label {label!r} of {var.name!r} repeats")
            if not isinstance(child, Tree):
                raise InvalidModelError(f"the child for {var.name}={label!r} is not a Tree")
            children[label] = child
        if self.default is not None and not isinstance(self.default, Tree):
            raise InvalidModelError(f"the default child of {var.name!r} is not a Tree")
        missing = [v for v in var.values if v not in children]
        if missing and self.default is None:
            raise InvalidModelError(
                f"node testing {var.name!r} has no child for values {missing!r} and no default")
        # branches in the variable's value order, so equal trees compare equal
        children = {v: children[v] for v in var.values if v in children}
        object.__setattr__(self, "branches", tuple(children.items()))
        object.__setattr__(self, "_children", types.MappingProxyType(children))

    # -- construction ---------------------------------------------------------------
    @classmethod
    def leaf(cls, data: Any) -> Tree:
        """A leaf holding ``data``."""
        return cls(data=data)

    @classmethod
    def node(cls, variable: Variable, branches: Mapping[Any, Tree],
             default: Tree | None = None, time: str = "t") -> Tree:
        """An internal node testing ``variable`` (at ``time``) with children by label."""
        return cls(variable=variable, branches=tuple(dict(branches).items()), default=default,
                   time=time)

    @classmethod
    def from_function(cls, variables: Sequence[Variable],
                      fn: Callable[[dict[str, Any]], Any], time: str = "t") -> Tree:
        """The reduced tree testing ``variables`` in order, with leaves ``fn(labels)``.

        ``fn`` receives a dict ``{name: label}`` of the tested variables. A node whose
        children are all equal is replaced by that child, so the tree tests a variable
        only where it matters (the merging of Fig. 2.3).

        Examples
        --------
        >>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
        >>> t = Tree.from_function([A, B], lambda s: 1.0 if s["A"] else 0.0)
        >>> [v.name for v in t.tested_variables()], t.n_nodes()
        (['A'], 3)
        """
        def build(depth: int, labels: dict[str, Any]) -> Tree:
            if depth == len(variables):
                return cls.leaf(fn(dict(labels)))
            var = variables[depth]
            children = {v: build(depth + 1, {**labels, var.name: v}) for v in var.values}
            first = next(iter(children.values()))
            if all(child == first for child in children.values()):
                return first
            return cls.node(var, children, time=time)

        return build(0, {})

    # -- queries --------------------------------------------------------------------
    @property
    def is_leaf(self) -> bool:
        """True for a leaf."""
        return self.variable is None

    def child(self, label: Any) -> Tree:
        """The child followed when the tested variable has value ``label``."""
        found = self._children.get(label, self.default)
        if found is None:
            raise InvalidStateError(
                f"{label!r} is not a value of variable {self.variable.name!r}; expected one of "
                f"{self.variable.values!r}")
        return found

    def evaluate(self, state: Mapping[str, Any] | Sequence[int],
                 variables: Sequence[Variable] | None = None,
                 next_state: Mapping[str, Any] | Sequence[int] | None = None) -> Any:
        """The leaf data reached by ``state`` (and ``next_state`` for ``"t+1"`` tests).

        Parameters
        ----------
        state, next_state : mapping {name: label}, or observation (tuple of value indices)
            An observation needs ``variables`` to name its entries.
        variables : sequence of Variable, optional

        Raises
        ------
        InvalidStateError
            If a tested variable is missing from the state or has a value outside its
            domain, or a ``"t+1"`` node is reached without ``next_state``.
        """
        now = _labels_of(state, variables)
        after = None if next_state is None else _labels_of(next_state, variables)
        node = self
        while node.variable is not None:
            name = node.variable.name
            source = now if node.time == "t" else after
            if source is None:
                raise InvalidStateError(f"the tree tests {name!r} at t+1: give next_state")
            if name not in source:
                raise InvalidStateError(f"the tree tests variable {name!r}, missing from the state")
            node = node.child(source[name])
        return node.data

    def tested_variables(self, time: str | None = None) -> tuple[Variable, ...]:
        """The variables tested anywhere (each once), in depth-first order.

        Parameters
        ----------
        time : {"t", "t+1"}, optional
            Only those tested at ``time`` (for a CPT at ``"t"``: the DBN parents); default
            any time.

        Raises
        ------
        InvalidModelError
            If ``time`` is not None, ``"t"`` or ``"t+1"``.
        """
        if time is not None:
            _check_time(time)
        seen: dict[Variable, None] = {}
        for node in self._nodes():
            if node.variable is not None and time in (None, node.time):
                seen.setdefault(node.variable, None)
        return tuple(seen)

    def n_nodes(self) -> int:
        """Number of nodes, internal and leaves."""
        return sum(1 for _ in self._nodes())

    def n_distinct_subtrees(self) -> int:
        """Number of distinct subtrees: equal subtrees counted once.

        What a decision diagram that shares equal subtrees (an ADD, as SPUDD uses) stores.

        Examples
        --------
        >>> a = Variable("a", (0, 1))
        >>> b = Variable("b", (0, 1))
        >>> inner = Tree.node(b, {0: Tree.leaf(1.0), 1: Tree.leaf(2.0)})
        >>> t = Tree.node(a, {0: inner, 1: inner})
        >>> t.n_nodes(), t.n_distinct_subtrees()
        (7, 4)
        """
        seen: set[Tree] = set()
        stack = [self]
        while stack:
            node = stack.pop()
            if node not in seen:
                seen.add(node)
                stack.extend(child for _, child in node.branches)
                if node.default is not None:
                    stack.append(node.default)
        return len(seen)

    def leaves(self) -> Iterator[tuple[tuple[tuple[str, Any], ...], Any]]:
        """Yield ``(path, data)`` per leaf; a path is ``((name, label or "other"), ...)``."""
        def walk(node: Tree, path: tuple) -> Iterator:
            if node.variable is None:
                yield path, node.data
                return
            for label, child in node.branches:
                yield from walk(child, (*path, (node.variable.name, label)))
            if node.default is not None:
                yield from walk(node.default, (*path, (node.variable.name, "other")))

        return walk(self, ())

    def map_leaves(self, fn: Callable[[Any], Any]) -> Tree:
        """A tree of the same shape with every leaf's data replaced by ``fn(data)``."""
        if self.variable is None:
            return Tree.leaf(fn(self.data))
        return Tree(variable=self.variable, time=self.time,
                    branches=tuple((v, c.map_leaves(fn)) for v, c in self.branches),
                    default=None if self.default is None else self.default.map_leaves(fn))

    def check_distribution(self, target: Variable) -> None:
        """Check that every leaf is a distribution over ``target``'s values.

        Raises
        ------
        InvalidModelError
            If a leaf is not a mapping, has a label outside ``target``, a negative or
            non-finite probability, or does not sum to 1 within 1e-8; the message names
            the leaf's path.
        """
        for path, data in self.leaves():
            where = f"CPT of {target.name!r} at {path_text(path)}"
            if not isinstance(data, Mapping):
                raise InvalidModelError(f"{where}: leaf {data!r} is not a {{label: prob}} mapping")
            for label, p in data.items():
                if label not in target.values:
                    raise InvalidModelError(
                        f"{where}: {label!r} is not a value of {target.name!r}; expected one "
                        f"of {target.values!r}")
                if not is_real(p) or not math.isfinite(p) or p < 0:
                    raise InvalidModelError(f"{where}: probability {p!r} of {label!r} is not "
                                            "a finite non-negative number")
            total = math.fsum(data.values())
            if abs(total - 1.0) > DISTRIBUTION_TOLERANCE:
                raise InvalidModelError(f"{where}: probabilities sum to {total:.12g}, expected 1")

    def to_networkx(self) -> Any:
        """A ``networkx.DiGraph`` for drawing.

        Node attributes: ``label`` (the variable name, primed for ``"t+1"``, or the leaf
        data as text), ``leaf`` (bool), and for a leaf ``data`` (the data itself). Edge
        attribute ``label``: the branch value (``"other"`` for the default branch). Node 0
        is the root.
        """
        graph = nx.DiGraph()

        def add(node: Tree) -> int:
            me = graph.number_of_nodes()
            if node.variable is None:
                graph.add_node(me, label=_data_text(node.data), leaf=True, data=node.data)
                return me
            prime = "'" if node.time == "t+1" else ""
            graph.add_node(me, label=node.variable.name + prime, leaf=False)
            for label, child in node.branches:
                graph.add_edge(me, add(child), label=str(label))
            if node.default is not None:
                graph.add_edge(me, add(node.default), label="other")
            return me

        add(self)
        return graph

    def _nodes(self) -> Iterator[Tree]:
        yield self
        for _, child in self.branches:
            yield from child._nodes()
        if self.default is not None:
            yield from self.default._nodes()

    def __repr__(self) -> str:
        if self.variable is None:
            return f"Tree.leaf({_data_text(self.data)})"
        prime = "'" if self.time == "t+1" else ""
        parts = [f"{label!r}: {child!r}" for label, child in self.branches]
        if self.default is not None:
            parts.append(f"other: {self.default!r}")
        return f"Tree({self.variable.name}{prime}? {{{', '.join(parts)}}})"


def _labels_of(state: Mapping[str, Any] | Sequence[int],
               variables: Sequence[Variable] | None) -> Mapping[str, Any]:
    if isinstance(state, Mapping):
        return state
    if variables is None:
        raise InvalidStateError("an observation (tuple of indices) needs the variables to name it")
    state = tuple(state)
    if len(state) != len(variables):
        raise InvalidStateError(f"state {state!r} has {len(state)} entries, expected "
                                f"{len(variables)}")
    out = {}
    for var, i in zip(variables, state, strict=True):
        if not is_int(i) or not 0 <= i < len(var):
            raise InvalidStateError(f"{var.name} = {i!r} is not an index in 0..{len(var) - 1}")
        out[var.name] = var.values[i]
    return out


def _check_time(time: str) -> None:
    if time not in TIMES:
        raise InvalidModelError(f"a tree node tests time 't' or 't+1', got {time!r}")


def path_text(path: tuple) -> str:
    return "root" if not path else ", ".join(f"{n}={v!r}" for n, v in path)


def _data_text(data: Any) -> str:
    if isinstance(data, Mapping):
        return ", ".join(f"{k}: {v:g}" if isinstance(v, float) else f"{k}: {v}"
                         for k, v in data.items())
    if isinstance(data, float):
        return f"{data:g}"
    return str(data)
