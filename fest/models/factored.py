"""Factored MDPs: variables, decision trees, action DBNs (thesis Sec. 2.4.1).

A state is a vector of variables ``s = <x_1, ..., x_n>``; for each action a dynamic
Bayesian network (DBN) gives, for each variable, a conditional probability table (CPT)
represented as a decision tree (Fig. 2.3). Rewards, policies and values are decision
trees too (Fig. 2.4). There are no synchronic arcs: next values are independent given
the current state, so ``T(s, a, s') = prod_i P(x_i' | s, a)``.

:class:`FactoredMDP` is both the simulator (``sample``) and the exact model
(``transition``, ``to_mdp``): both read the same trees.
"""

from __future__ import annotations

import itertools
import math
import numbers
import operator
import types
from bisect import bisect_right
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidStateError,
    StateSpaceTooLargeError,
    UnknownNameError,
)
from fest.models.mdp import MDP

__all__ = [
    "DISTRIBUTION_TOLERANCE",
    "MAX_BYTES",
    "MAX_STATES",
    "ActionDBN",
    "FactoredMDP",
    "Tree",
    "Variable",
]

#: Largest allowed |sum of a CPT leaf - 1|.
DISTRIBUTION_TOLERANCE = 1e-8
#: Default largest number of variable-value combinations ``to_mdp`` enumerates.
MAX_STATES = 10**6
#: Default largest size in bytes of the dense ``P`` and ``R`` arrays ``to_mdp`` builds.
MAX_BYTES = 2**30

Obs = tuple[int, ...]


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
    >>> cpt.variables_tested(), cpt.n_nodes()
    (('A', 'B'), 5)
    """

    data: Any = None
    variable: Variable | None = None
    branches: tuple = ()
    default: Tree | None = None
    time: str = "t"
    _children: Mapping = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if self.time not in ("t", "t+1"):
            raise InvalidModelError(f"a tree node tests time 't' or 't+1', got {self.time!r}")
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
        >>> t.variables_tested(), t.n_nodes()
        (('A',), 3)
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

    def tested(self) -> tuple[tuple[str, str], ...]:
        """The ``(variable name, time)`` pairs tested anywhere, in depth-first order."""
        seen: dict[tuple[str, str], None] = {}
        for node in self._nodes():
            if node.variable is not None:
                seen.setdefault((node.variable.name, node.time), None)
        return tuple(seen)

    def variables_tested(self, time: str = "t") -> tuple[str, ...]:
        """Names of the variables tested at ``time`` (for a CPT: the DBN parents)."""
        return tuple(name for name, t in self.tested() if t == time)

    def tested_variables(self) -> tuple[Variable, ...]:
        """The tested Variable objects (each once, any time), in depth-first order."""
        seen: dict[Variable, None] = {}
        for node in self._nodes():
            if node.variable is not None:
                seen.setdefault(node.variable, None)
        return tuple(seen)

    def n_nodes(self) -> int:
        """Number of nodes, internal and leaves."""
        return sum(1 for _ in self._nodes())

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
            where = f"CPT of {target.name!r} at {_path_text(path)}"
            if not isinstance(data, Mapping):
                raise InvalidModelError(f"{where}: leaf {data!r} is not a {{label: prob}} mapping")
            for label, p in data.items():
                if label not in target.values:
                    raise InvalidModelError(
                        f"{where}: {label!r} is not a value of {target.name!r}; expected one "
                        f"of {target.values!r}")
                if not isinstance(p, numbers.Real) or not math.isfinite(p) or p < 0:
                    raise InvalidModelError(f"{where}: probability {p!r} of {label!r} is not "
                                            "a finite non-negative number")
            total = math.fsum(data.values())
            if abs(total - 1.0) > DISTRIBUTION_TOLERANCE:
                raise InvalidModelError(f"{where}: probabilities sum to {total:.12g}, expected 1")

    def to_networkx(self) -> Any:
        """A ``networkx.DiGraph`` for drawing.

        Node attributes: ``label`` (the variable name, primed for ``"t+1"``, or the leaf
        data as text), ``leaf`` (bool). Edge attribute ``label``: the branch value
        (``"other"`` for the default branch). Node 0 is the root.
        """
        import networkx as nx

        graph = nx.DiGraph()

        def add(node: Tree) -> int:
            me = graph.number_of_nodes()
            if node.variable is None:
                graph.add_node(me, label=_data_text(node.data), leaf=True)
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


@dataclass(frozen=True)
class ActionDBN:
    """The DBN of one action: a CPT tree per variable (thesis Sec. 2.4.1, Fig. 2.3).

    Variables without a CPT persist (keep their value). CPTs test only the current state
    (time ``"t"``): the thesis assumes no synchronic arcs, so next values are
    independent given the current state.

    Parameters
    ----------
    action : str
    cpts : mapping {variable name: Tree}
        Leaves are distributions ``{label: probability}`` over that variable (checked by
        :class:`FactoredMDP`, which knows the variables).

    Raises
    ------
    InvalidModelError
        If a CPT is not a Tree or tests a variable at ``"t+1"`` (a synchronic arc).

    Examples
    --------
    >>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
    >>> dbn = ActionDBN("a", {"A": Tree.node(B, {0: Tree.leaf({0: 1.0}),
    ...                                          1: Tree.leaf({1: 1.0})})})
    >>> dbn.parents("A"), dbn.parents("B")
    (('B',), ('B',))
    """

    action: str
    cpts: Mapping[str, Tree]

    def __post_init__(self) -> None:
        cpts = dict(self.cpts)
        for name, tree in cpts.items():
            if not isinstance(tree, Tree):
                raise InvalidModelError(
                    f"action {self.action!r}: the CPT of {name!r} is not a Tree: {tree!r}")
            late = tree.variables_tested("t+1")
            if late:
                raise InvalidModelError(
                    f"action {self.action!r}: the CPT of {name!r} tests {late!r} at t+1 "
                    "(synchronic arcs are not allowed)")
        object.__setattr__(self, "cpts", types.MappingProxyType(cpts))

    def parents(self, var: str) -> tuple[str, ...]:
        """Variables at time t that the next value of ``var`` depends on (itself if it persists)."""
        tree = self.cpts.get(var)
        return (var,) if tree is None else tree.variables_tested()


class FactoredMDP:
    """A factored MDP: variables, per-action DBNs and reward trees (thesis Sec. 2.4.1).

    Parameters
    ----------
    variables : sequence of Variable
        In the thesis order; an observation holds one value index per variable.
    actions : sequence of str
    dbns : sequence of ActionDBN, or mapping {action: ActionDBN}
        One per action.
    rewards : Tree, or mapping {action: Tree}
        Reward trees (float leaves), one for all actions or one per action; they may test
        the next state (time ``"t+1"``). The reward of a transition is
        ``rewards[a].evaluate(s, next_state=s')`` (R^a_{ss'} of Eq. 2.1).
    gamma : float
        Discount factor in [0, 1].
    terminal : callable obs -> bool, or Tree with bool leaves
        Terminal (goal) states: an episode ends on entering one.
    initial : sequence of (obs, probability), or callable () -> such a sequence
        The start distribution over valid, non-terminal states. A callable is called (and
        its result checked) on the first read of :attr:`initial`: a model whose start
        distribution is too large to list (many distractors) can still be built, and
        the callable raises ``StateSpaceTooLargeError`` when it is read.
    valid : callable obs -> bool, optional
        Excludes documented invalid combinations of values (default: all are valid).
    metadata : mapping, optional
        Facts about the model that are not part of it (e.g. the ``tolerance`` of a SPUDD
        file), kept read-only as :attr:`metadata`.

    Raises
    ------
    InvalidModelError
        If a variable or action repeats, an action lacks a DBN or reward tree, a tree
        tests a variable that is not one of ``variables``, a CPT leaf is not a
        distribution, a reward leaf is not a number, gamma is outside [0, 1], or the
        initial distribution is not a distribution over valid non-terminal states.
    UnknownNameError
        If a DBN or reward names an unknown action or variable.

    Examples
    --------
    A coin that the action ``flip`` turns over with probability 0.5; heads is terminal.

    >>> coin = Variable("coin", ("tails", "heads"))
    >>> flip = ActionDBN("flip", {"coin": Tree.leaf({"tails": 0.5, "heads": 0.5})})
    >>> win = Tree.node(coin, {"heads": Tree.leaf(1.0), "tails": Tree.leaf(0.0)}, time="t+1")
    >>> m = FactoredMDP([coin], ["flip"], [flip], win, gamma=0.9,
    ...                 terminal=lambda s: s[0] == 1, initial=[((0,), 1.0)])
    >>> m.transition((0,), 0)
    [((0,), 0.5), ((1,), 0.5)]
    >>> m.reward((0,), 0, (1,))
    1.0
    >>> m.to_mdp().P[0].tolist()
    [[0.5, 0.5], [0.0, 1.0]]
    """

    def __init__(self, variables: Sequence[Variable], actions: Sequence[str],
                 dbns: Sequence[ActionDBN] | Mapping[str, ActionDBN],
                 rewards: Tree | Mapping[str, Tree], gamma: float,
                 terminal: Callable[[Obs], bool] | Tree,
                 initial: Sequence[tuple[Sequence[int], float]]
                 | Callable[[], Sequence[tuple[Sequence[int], float]]],
                 valid: Callable[[Obs], bool] | None = None,
                 metadata: Mapping[str, Any] | None = None) -> None:
        self.metadata = types.MappingProxyType(dict(metadata or {}))
        self.variables = tuple(variables)
        for var in self.variables:
            if not isinstance(var, Variable):
                raise InvalidModelError(f"variables must be Variable objects, got {var!r}")
        names = [v.name for v in self.variables]
        if not names or len(set(names)) != len(names):
            raise InvalidModelError(f"variable names must be non-empty and unique, got {names}")
        self._position = {name: i for i, name in enumerate(names)}
        self.actions = tuple(actions)
        if not self.actions or len(set(self.actions)) != len(self.actions) \
                or not all(isinstance(a, str) for a in self.actions):
            raise InvalidModelError(f"actions must be unique str names, got {self.actions!r}")
        if isinstance(gamma, bool) or not isinstance(gamma, numbers.Real) \
                or not 0.0 <= gamma <= 1.0:
            raise InvalidModelError(f"gamma must be a number in [0, 1], got {gamma!r}")
        self.gamma = float(gamma)
        self.dbns = self._per_action(dbns, "DBN", by_attr=True)
        self.rewards = self._per_action(rewards, "reward tree")
        for dbn in self.dbns:
            for name, tree in dbn.cpts.items():
                if name not in self._position:
                    raise UnknownNameError(
                        f"action {dbn.action!r} has a CPT for unknown variable {name!r}; "
                        f"expected one of {names}")
                self._check_tree_variables(tree, f"the CPT of {name!r} under {dbn.action!r}")
                tree.check_distribution(self.variables[self._position[name]])
        for action, tree in zip(self.actions, self.rewards, strict=True):
            self._check_tree_variables(tree, f"the reward tree of {action!r}")
            for path, data in tree.leaves():
                if isinstance(data, bool) or not isinstance(data, numbers.Real) \
                        or not math.isfinite(data):
                    raise InvalidModelError(f"reward tree of {action!r} at {_path_text(path)}: "
                                            f"leaf {data!r} is not a finite number")
        if isinstance(terminal, Tree):
            self._check_tree_variables(terminal, "the terminal tree")
            tree = terminal
            terminal = lambda s: bool(tree.evaluate(s, self.variables))  # noqa: E731
        if not callable(terminal):
            raise InvalidModelError(f"terminal must be a callable or a Tree, got {terminal!r}")
        if valid is not None and not callable(valid):
            raise InvalidModelError(f"valid must be a callable or None, got {valid!r}")
        self._terminal_fn = terminal
        self._valid_fn = valid
        self._terminal_memo: dict[Obs, bool] = {}
        self._compile()
        self._initial_given = initial
        self._initial = None if callable(initial) else self._check_initial(initial)
        self._valid_states: tuple[Obs, ...] | None = None
        self._index: dict[Obs, int] | None = None

    # -- validation helpers -----------------------------------------------------------
    def _per_action(self, given: Any, what: str, by_attr: bool = False) -> tuple:
        if isinstance(given, Tree):
            return (given,) * len(self.actions)
        if isinstance(given, Mapping):
            table = dict(given)
        elif by_attr:
            table = {}
            for dbn in given:
                if not isinstance(dbn, ActionDBN):
                    raise InvalidModelError(f"expected ActionDBN objects, got {dbn!r}")
                if dbn.action in table:
                    raise InvalidModelError(f"action {dbn.action!r} has two DBNs")
                table[dbn.action] = dbn
        else:
            raise InvalidModelError(f"a {what} must be a Tree or a mapping {{action: Tree}}")
        unknown = [a for a in table if a not in self.actions]
        if unknown:
            raise UnknownNameError(
                f"{what} given for unknown action {unknown[0]!r}; expected one of {self.actions}")
        missing = [a for a in self.actions if a not in table]
        if missing:
            raise InvalidModelError(f"action {missing[0]!r} has no {what}")
        return tuple(table[a] for a in self.actions)

    def _check_tree_variables(self, tree: Tree, where: str) -> None:
        for var in tree.tested_variables():
            i = self._position.get(var.name)
            if i is None:
                raise UnknownNameError(f"{where} tests unknown variable {var.name!r}; expected "
                                       f"one of {[v.name for v in self.variables]}")
            if self.variables[i] != var:
                raise InvalidModelError(f"{where} tests {var!r}, which differs from the "
                                        f"model's {self.variables[i]!r}")

    @property
    def initial(self) -> tuple[tuple[Obs, float], ...]:
        """The start distribution ``((obs, probability), ...)``, probabilities > 0."""
        if self._initial is None:
            self._initial = self._check_initial(self._initial_given())
        return self._initial

    def _check_initial(self, initial: Any) -> tuple[tuple[Obs, float], ...]:
        pairs = []
        for item in initial:
            state, p = item
            state = self.check_state(state)
            if self.is_terminal(state):
                raise InvalidModelError(f"initial state {state} is terminal")
            if not isinstance(p, numbers.Real) or not math.isfinite(p) or p < 0:
                raise InvalidModelError(f"initial probability {p!r} of {state} is not >= 0")
            if p > 0:
                pairs.append((state, float(p)))
        total = math.fsum(p for _, p in pairs)
        if not pairs or abs(total - 1.0) > DISTRIBUTION_TOLERANCE:
            raise InvalidModelError(f"initial probabilities sum to {total:.12g}, expected 1")
        return tuple(pairs)

    def check_state(self, obs: Any) -> Obs:
        """Return ``obs`` as a tuple of ints, or raise.

        Raises
        ------
        InvalidStateError
            If ``obs`` has the wrong length, an entry is not an integer index of its
            variable's values, or the combination is excluded by ``valid``; the message
            names the bad value.
        """
        try:
            items = tuple(obs)
        except TypeError:
            raise InvalidStateError(f"a state is a tuple of {len(self.variables)} value "
                                    f"indices, got {obs!r}") from None
        if len(items) != len(self.variables):
            raise InvalidStateError(f"state {obs!r} has {len(items)} entries, expected "
                                    f"{len(self.variables)} ({[v.name for v in self.variables]})")
        out = []
        for var, value in zip(self.variables, items, strict=True):
            try:
                if isinstance(value, bool):
                    raise TypeError
                value = operator.index(value)
            except TypeError:
                raise InvalidStateError(f"state {obs!r}: {var.name} = {value!r} is not an "
                                        f"integer index in 0..{len(var) - 1}") from None
            if not 0 <= value < len(var):
                raise InvalidStateError(f"state {obs!r}: {var.name} = {value} is outside "
                                        f"0..{len(var) - 1} (values {var.values!r})")
            out.append(value)
        state = tuple(out)
        if self._valid_fn is not None and not self._valid_fn(state):
            raise InvalidStateError(f"state {state} ({self.describe(state)}) is not a valid "
                                    "combination of values in this domain")
        return state

    def check_action(self, a: Any) -> int:
        """Return ``a`` as an action index, or raise InvalidActionError naming it."""
        if isinstance(a, bool):
            raise InvalidActionError(f"action {a!r} is not an index in 0..{len(self.actions) - 1}")
        try:
            index = operator.index(a)
        except TypeError:
            raise InvalidActionError(f"action {a!r} is not an index in 0..{len(self.actions) - 1}"
                                     f" ({list(self.actions)})") from None
        if not 0 <= index < len(self.actions):
            raise InvalidActionError(f"action {a!r} is outside 0..{len(self.actions) - 1} "
                                     f"({list(self.actions)})")
        return index

    def describe(self, obs: Obs) -> str:
        """``obs`` as ``<label, label, ...>`` (the thesis notation)."""
        return "<" + ", ".join(str(v.values[i]) for v, i in zip(self.variables, obs,
                                                                 strict=True)) + ">"

    # -- the model ----------------------------------------------------------------------
    def _compile(self) -> None:
        # Per (action, variable): a key function over the CPT's parents and a memo from
        # parent values to the leaf (an int when certain, else (values, probs, cumulative)).
        # The simulator and the enumerated model both read these memos of the same trees.
        self._cpt: list[tuple[tuple[Callable, dict, Tree | None, int], ...]] = []
        for dbn in self.dbns:
            per_var = []
            for i, var in enumerate(self.variables):
                tree = dbn.cpts.get(var.name)
                parents = (var.name,) if tree is None else tree.variables_tested()
                per_var.append((_key_function([self._position[p] for p in parents]), {},
                                tree, i))
            self._cpt.append(tuple(per_var))
        n = len(self.variables)
        self._reward_key = []
        for tree in self.rewards:
            positions = [self._position[name] + (n if time == "t+1" else 0)
                         for name, time in tree.tested()]
            self._reward_key.append((_key_function(positions), {}, tree))

    def _leaf(self, cpt: tuple, obs: Obs) -> Any:
        key, memo, tree, i = cpt
        k = key(obs)
        entry = memo.get(k)
        if entry is None:
            if tree is None:
                entry = obs[i]
            else:
                var = self.variables[i]
                dist = tree.evaluate(obs, self.variables)
                pairs = [(var.index(label), float(p)) for label, p in dist.items() if p > 0]
                pairs.sort()
                if len(pairs) == 1:
                    entry = pairs[0][0]
                else:
                    cum = list(itertools.accumulate(p for _, p in pairs))
                    cum[-1] = 1.0  # u < 1 always falls inside
                    entry = (tuple(v for v, _ in pairs), tuple(p for _, p in pairs), cum)
            memo[k] = entry
        return entry

    def _sample(self, obs: Obs, a: int, rng: np.random.Generator) -> Obs:
        out = []
        for cpt in self._cpt[a]:
            entry = cpt[1].get(cpt[0](obs))
            if entry is None:
                entry = self._leaf(cpt, obs)
            if entry.__class__ is int:
                out.append(entry)
            else:
                out.append(entry[0][bisect_right(entry[2], rng.random())])
        return tuple(out)

    def _reward(self, obs: Obs, a: int, next_obs: Obs) -> float:
        key, memo, tree = self._reward_key[a]
        both = obs + next_obs
        k = key(both)
        r = memo.get(k)
        if r is None:
            r = memo[k] = float(tree.evaluate(obs, self.variables, next_obs))
        return r

    def is_terminal(self, obs: Obs) -> bool:
        """True if ``obs`` (a checked state) is terminal."""
        done = self._terminal_memo.get(obs)
        if done is None:
            done = self._terminal_memo[obs] = bool(self._terminal_fn(obs))
        return done

    def is_valid(self, obs: Obs) -> bool:
        """True if ``obs`` is a valid state of the domain."""
        try:
            self.check_state(obs)
        except InvalidStateError:
            return False
        return True

    def transition(self, obs: Sequence[int], a: int) -> list[tuple[Obs, float]]:
        """``[(next_obs, T(s, a, s')), ...]`` with T > 0, the product of the CPT leaves.

        The next states come in ravel order (the order of :meth:`valid_states`).
        """
        obs, a = self.check_state(obs), self.check_action(a)
        factors = []
        for cpt in self._cpt[a]:
            entry = self._leaf(cpt, obs)
            factors.append([(entry, 1.0)] if entry.__class__ is int
                           else list(zip(entry[0], entry[1], strict=True)))
        out = []
        for combo in itertools.product(*factors):
            out.append((tuple(v for v, _ in combo), math.prod(p for _, p in combo)))
        return out

    def sample(self, obs: Sequence[int], a: int, rng: np.random.Generator) -> Obs:
        """Draw a next state: each variable from its own CPT leaf (no synchronic arcs)."""
        return self._sample(self.check_state(obs), self.check_action(a), rng)

    def reward(self, obs: Sequence[int], a: int, next_obs: Sequence[int]) -> float:
        """R^a_{ss'}: the reward tree of ``a`` evaluated on ``obs`` and ``next_obs``."""
        return self._reward(self.check_state(obs), self.check_action(a),
                            self.check_state(next_obs))

    def valid_states(self, max_states: int = MAX_STATES) -> tuple[Obs, ...]:
        """All valid states in ravel order (``np.ravel_multi_index`` order), invalid skipped.

        Raises
        ------
        StateSpaceTooLargeError
            If there are more than ``max_states`` combinations of values to go through.
        """
        if self._valid_states is None:
            combos = self.n_combinations()
            if combos > max_states:
                raise StateSpaceTooLargeError(
                    f"the state space has {combos} combinations of variable values, above the "
                    f"limit of {max_states} states to enumerate")
            every = itertools.product(*(range(len(v)) for v in self.variables))
            self._valid_states = tuple(s for s in every
                                       if self._valid_fn is None or self._valid_fn(s))
            self._index = {s: i for i, s in enumerate(self._valid_states)}
        return self._valid_states

    def state_index(self, obs: Sequence[int]) -> int:
        """Position of ``obs`` in :meth:`valid_states` (its index in ``to_mdp()``)."""
        obs = self.check_state(obs)
        self.valid_states()
        return self._index[obs]

    def n_combinations(self) -> int:
        """Number of combinations of variable values (valid or not)."""
        return math.prod(len(v) for v in self.variables)

    def to_mdp(self, max_states: int = MAX_STATES, max_bytes: int = MAX_BYTES) -> MDP:
        """The enumerated tabular model over :meth:`valid_states`.

        Terminal states are absorbing with reward 0. ``P`` and ``R`` have shape
        ``(A, S, S)``.

        Raises
        ------
        StateSpaceTooLargeError
            If there are more than ``max_states`` combinations of values, or the dense
            arrays would take more than ``max_bytes``.
        InvalidModelError
            If a valid state can reach an invalid one (a bug in the domain).
        """
        combos = self.n_combinations()
        if combos > max_states:
            raise StateSpaceTooLargeError(
                f"the state space has {combos} combinations of variable values, above the "
                f"limit of {max_states} states")
        states = self.valid_states(max_states)
        S, A = len(states), len(self.actions)
        size = 2 * A * S * S * 8
        if size > max_bytes:
            raise StateSpaceTooLargeError(
                f"{S} states x {A} actions need {size} bytes of dense P and R, above the limit "
                f"of {max_bytes} bytes")
        P = np.zeros((A, S, S))
        R = np.zeros((A, S, S))
        for i, s in enumerate(states):
            if self.is_terminal(s):
                P[:, i, i] = 1.0
                continue
            for a in range(A):
                for s2, p in self.transition(s, a):
                    j = self._index.get(s2)
                    if j is None:
                        raise InvalidModelError(
                            f"{self.describe(s)} under {self.actions[a]!r} reaches the invalid "
                            f"state {self.describe(s2)}")
                    P[a, i, j] += p
                    R[a, i, j] = self._reward(s, a, s2)
        terminal = np.array([self.is_terminal(s) for s in states], dtype=bool)
        return MDP(P, R, self.gamma, terminal=terminal,
                   states=[self.describe(s) for s in states], actions=list(self.actions))


def _key_function(positions: Sequence[int]) -> Callable[[Obs], Any]:
    if not positions:
        return lambda obs: ()
    return operator.itemgetter(*positions)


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
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < len(var):
            raise InvalidStateError(f"{var.name} = {i!r} is not an index in 0..{len(var) - 1}")
        out[var.name] = var.values[i]
    return out


def _path_text(path: tuple) -> str:
    return "root" if not path else ", ".join(f"{n}={v!r}" for n, v in path)


def _data_text(data: Any) -> str:
    if isinstance(data, Mapping):
        return ", ".join(f"{k}: {v:g}" if isinstance(v, float) else f"{k}: {v}"
                         for k, v in data.items())
    if isinstance(data, float):
        return f"{data:g}"
    return str(data)
