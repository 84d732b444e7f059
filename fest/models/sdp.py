"""Structured dynamic programming: SVI and SPI on decision trees (thesis Sec. 2.4.2).

Structured value iteration (SVI) and structured policy iteration (SPI) of Boutilier, Dearden &
Goldszmidt ("Exploiting structure in policy construction", IJCAI 1995; "Stochastic dynamic
programming with factored representations", Artificial Intelligence 121, 2000) solve a
:class:`~fest.models.factored.FactoredMDP` without listing its states: values, Q-functions
and policies are decision trees, and each Bellman backup is a few tree operations.

- **Regress** (:func:`regress`): the tree of ``sum_s' P(s' | s, a) f(s, s')`` for a tree
  ``f`` over the state and the next state. Our DBNs have no synchronic arcs, so the classic
  PRegress applies: a test of ``x'`` becomes the CPT tree of ``x`` under ``a``, its leaves
  weighting the regressed children. ``Q_a = Regress(R_a + gamma * prime(V), a)`` (a reward
  tree may test the next state, so it is regressed together with ``gamma V'``).
- **Merge** (:func:`merge`, :func:`argmax_merge`): combine two trees leaf by leaf with sum,
  max, difference, or keep the set of actions of largest value.
- **Simplify** (:func:`simplify`): drop tests fixed by the path, collapse equal children,
  round float leaves to a tolerance.
- **SVI** (:func:`structured_value_iteration`) and **SPI**
  (:func:`structured_policy_iteration`): the loops of :mod:`fest.models.dp` on trees.

The trees are built in one variable order (next-state tests above current-state tests,
each in the model's order; :mod:`fest.models.tree_ops`), which makes them reduced and
canonical for that order. Trees of different shapes can still be the same function, so
compare results by evaluating them on states. The choices are in
docs/ambiguities.md#sdp.

Examples
--------
>>> import fest
>>> coffee = fest.make("coffee")
>>> sol = structured_value_iteration(coffee.fmdp)
>>> sol.converged, sol.sizes()["value"]
(True, (39, 20))
>>> round(sol.value.evaluate((0, 0, 0, 0, 0, 1), coffee.variables), 6)
0.640098
>>> sol.policy.evaluate((0, 0, 0, 0, 0, 1), coffee.variables)   # the exact tie when it rains
('Move', 'GetUmbrella')
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fest.checks import check_int, is_real
from fest.errors import InvalidMDPError, InvalidModelError, UnknownNameError
from fest.models.factored import FactoredMDP
from fest.models.tree import Tree, Variable
from fest.models.tree_ops import LEAF_KEY, Forest, Node, digits_of

__all__ = [
    "LEAF_TOLERANCE",
    "TIE_TOLERANCE",
    "TreeSolution",
    "argmax_merge",
    "merge",
    "prime",
    "regress",
    "simplify",
    "structured_policy_iteration",
    "structured_value_iteration",
]

#: Float leaves are rounded to ``ceil(-log10(tolerance))`` decimals (here 12): float noise
#: makes no split, and the values move by far less than any ``theta`` used in practice.
LEAF_TOLERANCE = 1e-12
#: Actions whose Q is within this of the best are tied: all are kept in a policy leaf (SVI),
#: and SPI keeps the current action unless another is better by more.
TIE_TOLERANCE = 1e-9

#: The named leaf operators of :func:`merge`.
_OPERATORS: dict[str, Callable[[float, float], float]] = {
    "sum": lambda x, y: x + y,
    "max": max,
    "min": min,
    "difference": lambda x, y: x - y,
    "product": lambda x, y: x * y,
}


@dataclass(frozen=True)
class TreeSolution:
    """Result of :func:`structured_value_iteration` or :func:`structured_policy_iteration`.

    Attributes
    ----------
    value : Tree
        V as a tree over the current state (float leaves); ``value.evaluate(state,
        variables)`` reads V(s). Terminal states have value 0, and so have the combinations
        of values that are not states (room's wall cells, taxi's impossible pairs) when the
        model gives its valid states as a tree (``fmdp.valid_tree``): they are don't-care.
    policy : Tree
        Leaves are tuples of action names in action order: every action of largest Q
        within ``tie_tolerance`` (SVI), or the one action of the policy (SPI). Terminal
        states and combinations that are not states get the empty tuple.
    q : mapping {action name: Tree}
        Q_a = Regress(R_a + gamma * prime(V), a), 0 at terminal states and combinations
        that are not states: the last backup.
    iterations : int
        Sweeps (SVI) or improvement rounds (SPI), as in :mod:`fest.models.dp`.
    converged : bool
        False when ``max_iterations`` (or SPI's ``max_sweeps``) ran out first.
    deltas : tuple of float
        The largest value change of every sweep (SVI) or the first sweep of every policy
        evaluation (SPI): the Bellman residual a convergence plot shows.
    """

    value: Tree
    policy: Tree
    q: Mapping[str, Tree]
    iterations: int
    converged: bool
    deltas: tuple[float, ...] = ()
    _sizes: dict = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", types.MappingProxyType(dict(self.q)))

    def sizes(self) -> dict[str, tuple[int, int]]:
        """``{"value": (nodes, leaves), "policy": (nodes, leaves), "q[a]": ...}`` as trees.

        Nodes count internal nodes and leaves; a subtree reached by two paths counts twice.
        """
        if self._sizes is None:
            out = {"value": _size(self.value), "policy": _size(self.policy)}
            out.update({f"q[{a}]": _size(t) for a, t in self.q.items()})
            object.__setattr__(self, "_sizes", out)
        return dict(self._sizes)


def _size(tree: Tree) -> tuple[int, int]:
    return tree.n_nodes(), sum(1 for _ in tree.leaves())


# -- the operations on fest trees --------------------------------------------------------
def prime(tree: Tree) -> Tree:
    """The same tree testing every variable at ``t+1``: V(s) becomes V(s').

    Examples
    --------
    >>> A = Variable("A", (0, 1))
    >>> prime(Tree.node(A, {0: Tree.leaf(0.0), 1: Tree.leaf(1.0)}))
    Tree(A'? {0: Tree.leaf(0), 1: Tree.leaf(1)})
    """
    _check_tree(tree)
    if tree.is_leaf:
        return tree
    return Tree(variable=tree.variable, time="t+1",
                branches=tuple((v, prime(c)) for v, c in tree.branches),
                default=None if tree.default is None else prime(tree.default))


def simplify(tree: Tree, tolerance: float = LEAF_TOLERANCE) -> Tree:
    """Simplify: drop tests fixed by the path, collapse equal children, round float leaves.

    The tree keeps its own order of tests (unlike :func:`merge`, which rebuilds in one
    order). Float leaves are rounded to ``ceil(-log10(tolerance))`` decimals; other leaf
    data is kept. A test at ``t`` and a test at ``t+1`` of the same variable are different
    tests.

    Parameters
    ----------
    tree : Tree
    tolerance : float
        In (0, 1).

    Raises
    ------
    InvalidMDPError
        If ``tolerance`` is not in (0, 1).

    Examples
    --------
    >>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
    >>> t = Tree.node(A, {0: Tree.node(A, {0: Tree.leaf(0.1 + 0.2), 1: Tree.leaf(5.0)}),
    ...                   1: Tree.node(B, {0: Tree.leaf(1.0), 1: Tree.leaf(1.0)})})
    >>> simplify(t)
    Tree(A? {0: Tree.leaf(0.3), 1: Tree.leaf(1)})
    """
    _check_tree(tree)
    ndigits = digits_of(_check_tolerance(tolerance))

    def rec(t: Tree, fixed: dict[tuple[str, str], tuple]) -> Tree:
        if t.is_leaf:
            data = t.data
            if is_real(data):
                return Tree.leaf(round(float(data), ndigits) + 0.0)
            return Tree.leaf(data)
        var, where = t.variable, (t.variable.name, t.time)
        possible = fixed.get(where, var.values)
        if len(possible) == 1:
            return rec(t.child(possible[0]), fixed)
        listed = {v for v, _ in t.branches}
        kids = {v: rec(c, {**fixed, where: (v,)}) for v, c in t.branches if v in possible}
        rest = tuple(v for v in possible if v not in listed)
        default = rec(t.default, {**fixed, where: rest}) if rest else None
        options = [*kids.values(), *([default] if default is not None else [])]
        if all(o == options[0] for o in options):
            return options[0]
        if default is None and len(kids) < len(var):   # values the path excludes
            default = options[0]
        return Tree.node(var, kids, default=default, time=t.time)

    return rec(tree, {})


def merge(first: Tree, second: Tree, op: str | Callable[[Any, Any], Any] = "sum",
          tolerance: float = LEAF_TOLERANCE) -> Tree:
    """Merge two trees leaf by leaf: the tree of ``op(first(s), second(s))``.

    The result tests the variables of both trees, in the order they first appear (first
    tree, then second; next-state tests above current-state ones), each at most once per
    path; it is simplified (equal children collapsed, float leaves rounded).

    Parameters
    ----------
    first, second : Tree
    op : {"sum", "max", "min", "difference", "product"} or callable (a, b) -> hashable
        ``"difference"`` is ``first - second``.
    tolerance : float
        Float leaves are rounded as by :func:`simplify`.

    Raises
    ------
    UnknownNameError
        If ``op`` is an unknown name.
    InvalidModelError
        If an argument is not a Tree, the trees test two different variables of one name,
        or a named operator meets a leaf that is not a number.
    InvalidMDPError
        If ``tolerance`` is not in (0, 1).

    Examples
    --------
    >>> A, B = Variable("A", (0, 1)), Variable("B", (0, 1))
    >>> a = Tree.node(A, {0: Tree.leaf(0.0), 1: Tree.leaf(2.0)})
    >>> b = Tree.node(B, {0: Tree.leaf(1.0), 1: Tree.leaf(3.0)})
    >>> best = merge(a, b, "max")
    >>> [best.evaluate({"A": i, "B": j}) for i in (0, 1) for j in (0, 1)]
    [1.0, 3.0, 2.0, 3.0]
    >>> merge(a, a, "difference")
    Tree.leaf(0)
    """
    _check_tree(first)
    _check_tree(second)
    if isinstance(op, str):
        if op not in _OPERATORS:
            raise UnknownNameError(f"merge: unknown operator {op!r}; expected one of "
                                   f"{sorted(_OPERATORS)} or a callable")
        fn, leaf = _OPERATORS[op], _number
    elif callable(op):
        fn, leaf = op, _number_or_data
    else:
        raise UnknownNameError(f"merge: op must be a name or a callable, got {op!r}")
    forest = Forest(_variables_of(first, second), digits_of(_check_tolerance(tolerance)))
    nodes = [forest.from_tree(t, leaf) for t in (first, second)]
    return forest.to_tree(forest.apply(fn, nodes))


def argmax_merge(trees: Mapping[str, Tree], tolerance: float = LEAF_TOLERANCE,
                 tie_tolerance: float = TIE_TOLERANCE) -> Tree:
    """Merge Q trees into a policy tree whose leaves are the sets of best actions.

    Parameters
    ----------
    trees : mapping {action name: Tree}
        Float leaves; the order of the mapping is the order of the names in a leaf.
    tolerance : float
        Leaves are rounded first, as by :func:`simplify`.
    tie_tolerance : float
        An action is kept when its value is within this of the best (>= 0).

    Returns
    -------
    Tree
        Leaves are tuples of action names, never empty.

    Raises
    ------
    InvalidModelError
        If ``trees`` is not a non-empty mapping of Trees with number leaves.
    InvalidMDPError
        If a tolerance is out of range.

    Examples
    --------
    >>> A = Variable("A", (0, 1))
    >>> go = Tree.node(A, {0: Tree.leaf(1.0), 1: Tree.leaf(0.0)})
    >>> argmax_merge({"go": go, "stay": Tree.leaf(0.0)})
    Tree(A? {0: Tree.leaf(('go',)), 1: Tree.leaf(('go', 'stay'))})
    """
    if not isinstance(trees, Mapping):
        raise InvalidModelError(f"argmax_merge needs a mapping {{action: Tree}}, got {trees!r}")
    names = list(trees)
    if not names:
        raise InvalidModelError("argmax_merge needs at least one tree")
    for tree in trees.values():
        _check_tree(tree)
    tie = _check_tie(tie_tolerance)
    forest = Forest(_variables_of(*trees.values()), digits_of(_check_tolerance(tolerance)))
    nodes = [forest.from_tree(trees[a], _number) for a in names]
    best = forest.apply(lambda *q: _best(q, tie), nodes)
    return forest.to_tree(best, lambda acts: tuple(names[a] for a in acts))


def regress(tree: Tree, fmdp: FactoredMDP, action: int | str,
            tolerance: float = LEAF_TOLERANCE) -> Tree:
    """Regress: the tree of ``sum_s' P(s' | s, a) f(s, s')`` (PRegress, no synchronic arcs).

    ``f`` is ``tree``: float leaves, tests of the current state (``"t"``) and of the next
    state (``"t+1"``). Each ``t+1`` test of ``x`` is replaced by the CPT tree of ``x`` under
    ``action`` (a variable without a CPT persists), whose leaves weight the regressed
    children; tests at ``t`` stay. With ``tree = R_a + gamma * prime(V)`` (:func:`merge`,
    :func:`prime`) the result is Q_a(s) before terminal states are masked.

    Parameters
    ----------
    tree : Tree
    fmdp : FactoredMDP
    action : int or str
        An action index or name.
    tolerance : float
        Float leaves are rounded as by :func:`simplify`.

    Returns
    -------
    Tree
        A tree over the current state only.

    Raises
    ------
    InvalidModelError
        If ``tree`` is not a Tree with number leaves, tests a variable that is not one of
        the model's, or ``fmdp`` is not a FactoredMDP.
    InvalidMDPError
        If ``tolerance`` is out of range.
    InvalidActionError, UnknownNameError
        If ``action`` is not an action of the model.

    Examples
    --------
    A coin that ``flip`` turns over with probability 0.5; the tree pays 1 for heads next.

    >>> from fest.models.factored import ActionDBN
    >>> coin = Variable("coin", ("tails", "heads"))
    >>> flip = ActionDBN("flip", {"coin": Tree.leaf({"tails": 0.5, "heads": 0.5})})
    >>> m = FactoredMDP([coin], ["flip"], [flip], Tree.leaf(0.0), gamma=0.9,
    ...                 terminal=lambda s: False, initial=[((0,), 1.0)])
    >>> heads = Tree.node(coin, {"heads": Tree.leaf(1.0), "tails": Tree.leaf(0.0)},
    ...                   time="t+1")
    >>> regress(heads, m, "flip")
    Tree.leaf(0.5)
    """
    _check_model(fmdp)
    _check_tree(tree)
    a = _action_index(fmdp, action)
    backup = _Backup(fmdp, Tree.leaf(False), Tree.leaf(True), _check_tolerance(tolerance))
    forest = backup.forest
    node = forest.regress(forest.from_tree(tree, _number), backup.cpts(a))
    return forest.to_tree(node)


# -- SVI and SPI ------------------------------------------------------------------------
def structured_value_iteration(fmdp: FactoredMDP, theta: float | None = None,
                               max_iterations: int = 100_000, *,
                               terminal: Tree | None = None,
                               valid: Tree | None = None,
                               tolerance: float = LEAF_TOLERANCE,
                               tie_tolerance: float = TIE_TOLERANCE) -> TreeSolution:
    """Structured value iteration (SVI; Boutilier, Dearden & Goldszmidt 1995, 2000).

    ``V_0 = 0``; each sweep computes ``Q_a = Regress(R_a + gamma * prime(V), a)`` for every
    action, sets it to 0 on terminal states and on the combinations of values that are not
    states (don't-care: no state moves into one), and max-merges: ``V <- max_a Q_a``. It
    stops when the largest change of a sweep (the largest leaf of ``|V_new - V|``) is at
    most ``theta``, as :func:`fest.models.dp.value_iteration` does; the synchronous sweeps
    are the same, so the values equal those of the flat solver sweep for sweep. Without a
    tree of the valid states, the combinations that are not states are swept like states
    and the residual covers them too (docs/ambiguities.md#sdp-stopping). The policy is
    greedy in one more backup, keeping every tied action.

    Parameters
    ----------
    fmdp : FactoredMDP
    theta : float, optional
        Stopping threshold (> 0) on the largest change of one sweep. Default: SPUDD's
        rule ``fmdp.tolerance * (1 - gamma) / (2 * gamma)`` when the model has a
        tolerance (a SPUDD file, :func:`fest.models.spudd.read_spudd`; see Notes),
        else ``1e-8``.
    max_iterations : int
        Sweeps allowed (``converged`` is then False).
    terminal : Tree, optional
        Terminal states as a tree over the current state with bool leaves; default
        ``fmdp.terminal_tree`` (every fest domain has one).
    valid : Tree, optional
        The states as a tree over the current state with bool leaves; default
        ``fmdp.valid_tree`` (every fest domain has one); when that is None (the model's
        ``valid`` is a callable), every combination is swept.
    tolerance : float
        Float leaves are rounded to ``ceil(-log10(tolerance))`` decimals.
    tie_tolerance : float
        Actions within this of the best Q share a policy leaf.

    Returns
    -------
    TreeSolution

    Raises
    ------
    InvalidMDPError
        If ``theta <= 0``, ``max_iterations < 1`` or a tolerance is out of range, or
        theta is not given, the model has a tolerance and ``gamma = 1`` (SPUDD's rule
        needs ``gamma < 1``).
    InvalidModelError
        If ``fmdp`` is not a FactoredMDP, or no terminal tree is given and the model has
        none, or the terminal or valid tree tests the next state or has leaves that are
        not bool.

    See Also
    --------
    fest.models.dp.value_iteration : the same on the enumerated MDP (Alg. 2).
    structured_policy_iteration : SPI, policy iteration on trees.

    Notes
    -----
    SPUDD's stopping rule (Hoey et al. 1999) for a model with a tolerance ``epsilon``:
    stop when the Bellman error ``max_s |V_{n+1}(s) - V_n(s)|`` is at most
    ``epsilon (1 - gamma) / (2 gamma)``. Then ``|V_{n+1} - V*| <= epsilon / 2`` everywhere
    and the greedy policy is within ``epsilon`` of optimal (Puterman 1994, Thm. 6.3.1;
    Williams & Baird 1993). At ``gamma = 0`` the first sweep is exact, and the rule stops
    after it. docs/ambiguities.md#spudd-stopping.

    References
    ----------
    .. [1] C. Boutilier, R. Dearden, M. Goldszmidt, "Stochastic dynamic programming with
       factored representations", Artificial Intelligence 121, 2000 (and IJCAI 1995).
    .. [2] J. Hoey, R. St-Aubin, A. Hu, C. Boutilier, "SPUDD: Stochastic planning using
       decision diagrams", UAI 1999.
    .. [3] M. L. Puterman, *Markov Decision Processes*, Wiley 1994, Sec. 6.3.
    .. [4] The thesis, Sec. 2.4.2 (structured methods, named without a listing).

    Examples
    --------
    >>> import fest
    >>> env = fest.make("example")
    >>> sol = structured_value_iteration(env.fmdp)
    >>> [round(sol.value.evaluate((i,), env.variables), 4) for i in range(4)]
    [0.9536, 0.9291, 1.0, 0.0]
    >>> [sol.policy.evaluate((i,), env.variables) for i in range(4)]
    [('a2',), ('a4',), ('a3',), ()]
    """
    theta = _stopping_threshold(fmdp, theta)
    check_int("max_iterations", max_iterations, minimum=1, error=InvalidMDPError)
    backup = _Backup(fmdp, _terminal_of(fmdp, terminal), _valid_of(fmdp, valid),
                     _check_tolerance(tolerance))
    tie = _check_tie(tie_tolerance)
    forest = backup.forest
    V = forest.leaf(0.0)
    deltas: list[float] = []
    converged = False
    sweep = forest.compiled(lambda V: backup.best(forest.prime(V)))
    for _ in range(max_iterations):
        new = sweep(V)
        delta = backup.max_difference(new, V)
        V = new
        deltas.append(delta)
        if delta <= theta:
            converged = True
            break
    Q = backup.all_q(V)
    policy = forest.apply(lambda done, *q: () if done else _best(q, tie), [backup.mask, *Q])
    return backup.solution(V, policy, Q, len(deltas), converged, deltas)


def structured_policy_iteration(fmdp: FactoredMDP, theta: float = 1e-10,
                                max_iterations: int = 10_000, max_sweeps: int = 1_000_000, *,
                                terminal: Tree | None = None,
                                valid: Tree | None = None,
                                tolerance: float = LEAF_TOLERANCE,
                                tie_tolerance: float = TIE_TOLERANCE) -> TreeSolution:
    """Structured policy iteration (SPI; Boutilier, Dearden & Goldszmidt 1995, 2000).

    Starts from the policy tree that takes action 0 everywhere and ``V = 0``, as
    :func:`fest.models.dp.policy_iteration` does. Each round evaluates the policy tree by
    successive approximation on trees (``V <- Q_pi(s)(V)``: the Q tree of each leaf's
    action, merged along the policy tree; warm-started from the previous round) until a
    sweep changes V by at most ``theta``, then improves it: each leaf takes the best action
    of ``Q_a = Regress(R_a + gamma * prime(V), a)``, keeping the current one unless another
    is better by more than ``tie_tolerance``. It stops when the policy tree is unchanged
    (the trees are canonical, so unchanged means the same function).

    Parameters
    ----------
    fmdp : FactoredMDP
    theta : float
        Threshold (> 0) of each policy evaluation.
    max_iterations : int
        Improvement rounds allowed.
    max_sweeps : int
        Sweeps allowed in one evaluation (gamma = 1 with a policy that never ends would
        sweep forever); running out ends with ``converged=False``.
    terminal, valid, tolerance, tie_tolerance
        As in :func:`structured_value_iteration`.

    Returns
    -------
    TreeSolution
        ``policy`` leaves hold one action each (the empty tuple at terminal states and
        combinations that are not states).

    Raises
    ------
    InvalidMDPError, InvalidModelError
        As :func:`structured_value_iteration`.

    Examples
    --------
    >>> import fest
    >>> env = fest.make("example")
    >>> sol = structured_policy_iteration(env.fmdp)
    >>> [sol.policy.evaluate((i,), env.variables) for i in range(4)], sol.iterations
    ([('a2',), ('a4',), ('a3',), ()], 2)
    """
    _check_solver(fmdp, theta, max_iterations)
    check_int("max_sweeps", max_sweeps, minimum=1, error=InvalidMDPError)
    backup = _Backup(fmdp, _terminal_of(fmdp, terminal), _valid_of(fmdp, valid),
                     _check_tolerance(tolerance))
    tie = _check_tie(tie_tolerance)
    forest = backup.forest
    pi, V = forest.leaf(0), forest.leaf(0.0)
    deltas: list[float] = []
    for rounds in range(1, max_iterations + 1):
        used = sorted(set(forest.leaf_data(pi)))
        where = {a: k for k, a in enumerate(used)}

        def evaluate(V: Node, pi: Node = pi, where: dict[int, int] = where) -> Node:
            Vp = forest.prime(V)   # V <- Q_pi(s)(V): each leaf's action, along the policy
            return forest.apply(lambda a, *q: q[where[a]],
                                [pi, *(backup.q(a, Vp) for a in where)])

        sweep = forest.compiled(evaluate)
        first = None
        for _ in range(max_sweeps):
            new = sweep(V)
            delta = backup.max_difference(new, V)
            V = new
            first = delta if first is None else first
            if delta <= theta:
                break
        else:
            deltas.append(float(first))
            return backup.solution(V, _policy_sets(backup, pi), backup.all_q(V), rounds,
                                   False, deltas)
        deltas.append(float(first))
        Q = backup.all_q(V)
        improved = forest.apply(lambda done, a, *q: a if done else _improve(a, q, tie),
                                [backup.mask, pi, *Q])
        if improved is pi:
            return backup.solution(V, _policy_sets(backup, pi), Q, rounds, True, deltas)
        pi = improved
    return backup.solution(V, _policy_sets(backup, pi), backup.all_q(V), max_iterations, False,
                           deltas)


# -- helpers ----------------------------------------------------------------------------
class _Backup:
    """The Bellman backup of one model on ordered trees: CPTs, regressed rewards, the mask.

    ``mask`` is true on terminal states and on combinations that are not states: Q is 0
    there and the policy has no action.
    """

    def __init__(self, fmdp: FactoredMDP, terminal: Tree, valid: Tree, tolerance: float) -> None:
        self.fmdp = fmdp
        self.forest = forest = Forest(fmdp.variables, digits_of(tolerance))
        self.gamma = fmdp.gamma
        self.mask = forest.apply(lambda done, ok: done or not ok,
                                     [forest.from_tree(terminal, _bool),
                                      forest.from_tree(valid, _bool)])
        self._cpts: dict[tuple[int, int], Node] = {}
        self._cpt_lists: dict[int, Callable[[int], Node]] = {}
        self._rewards: dict[int, Node] = {}
        # computed tables (tree_ops.Forest.apply): one per operation, shared by every action
        # and sweep of this solve
        self._expected: dict[tuple[Node, ...], Node] = {}
        self._backed_up: dict[tuple[Node, ...], Node] = {}
        self._best_backed_up: dict[tuple[Node, ...], Node] = {}

    def cpts(self, a: int) -> Callable[[int], Node]:
        """``i -> cpt(a, i)`` for :meth:`Forest.regress`, as a lookup in a list."""
        found = self._cpt_lists.get(a)
        if found is None:
            found = self._cpt_lists[a] = [self.cpt(a, i) for i in range(self.forest.n)].__getitem__
        return found

    def cpt(self, a: int, i: int) -> Node:
        """The ordered CPT of variable ``i`` under action ``a``: leaves are probability tuples."""
        found = self._cpts.get((a, i))
        if found is None:
            var, forest = self.fmdp.variables[i], self.forest
            tree = self.fmdp.dbns[a].cpts.get(var.name)
            if tree is None:          # no CPT: the variable keeps its value
                found = forest.kept(i)
            else:
                found = forest.from_tree(tree, lambda d, var=var: tuple(
                    float(d.get(v, 0.0)) for v in var.values))
            self._cpts[(a, i)] = found
        return found

    def reward(self, a: int) -> Node:
        """``sum_s' P(s' | s, a) R_a(s, s')``: the reward tree regressed once."""
        found = self._rewards.get(a)
        if found is None:
            forest = self.forest
            tree = forest.from_tree(self.fmdp.rewards[a], _number)
            found = self._rewards[a] = forest.regress(tree, self.cpts(a))
        return found

    def q(self, a: int, Vp: Node) -> Node:
        """``Q_a = Regress(R_a + gamma V', a)``, 0 on terminal states.

        Regress is linear, so the reward is regressed once and added to the regressed
        ``gamma V'``: the same function as regressing their merge (docs/ambiguities.md#sdp).
        """
        forest = self.forest
        future = forest.regress(Vp, self.cpts(a), self._expected)
        return forest.apply(self._backup, [self.mask, self.reward(a), future],
                            cache=self._backed_up)

    def best(self, Vp: Node) -> Node:
        """``max_a Q_a`` in one merge of the mask, every ``R_a`` and every ``Regress(V', a)``.

        The Q trees are not built: ``max_a round(r_a + gamma v_a)`` is
        ``round(max_a (r_a + gamma v_a))`` (rounding is monotone), so this is the max-merge
        of the trees of :meth:`q`, leaf for leaf.
        """
        forest, actions = self.forest, range(len(self.fmdp.actions))
        futures = [forest.regress(Vp, self.cpts(a), self._expected) for a in actions]
        parts = [self.mask, *(x for a in actions for x in (self.reward(a), futures[a]))]
        return forest.apply(self._best_backup, parts, cache=self._best_backed_up)

    def _best_backup(self, done: bool, *pairs: float) -> float:
        if done:
            return 0.0
        gamma = self.gamma
        return max([pairs[k] + gamma * pairs[k + 1] for k in range(0, len(pairs), 2)])

    def _backup(self, done: bool, r: float, v: float) -> float:
        return 0.0 if done else r + self.gamma * v

    def all_q(self, V: Node) -> list[Node]:
        Vp = self.forest.prime(V)
        return [self.q(a, Vp) for a in range(len(self.fmdp.actions))]

    def max_difference(self, first: Node, second: Node) -> float:
        """The largest ``|first(s) - second(s)|``, without building the difference tree."""
        cache: dict[tuple[Node, Node], float] = {}

        def rec(x: Node, y: Node) -> float:
            if x is y:
                return 0.0
            found = cache.get((x, y))
            if found is None:
                if x.key == y.key:
                    found = abs(x.data - y.data) if x.key == LEAF_KEY else max(
                        [rec(a, b) for a, b in zip(x.kids, y.kids, strict=True)])
                elif x.key < y.key:
                    found = max([rec(a, y) for a in x.kids])
                else:
                    found = max([rec(x, b) for b in y.kids])
                cache[(x, y)] = found
            return found

        return float(rec(first, second))

    def solution(self, V: Node, policy: Node, Q: Sequence[Node], iterations: int,
                 converged: bool, deltas: Sequence[float]) -> TreeSolution:
        forest, names = self.forest, self.fmdp.actions
        return TreeSolution(
            value=forest.to_tree(V),
            policy=forest.to_tree(policy, lambda acts: tuple(names[a] for a in acts)),
            q={name: forest.to_tree(q) for name, q in zip(names, Q, strict=True)},
            iterations=iterations, converged=converged, deltas=tuple(deltas))


def _policy_sets(backup: _Backup, pi: Node) -> Node:
    return backup.forest.apply(lambda done, a: () if done else (a,), [backup.mask, pi])


def _best(q: Sequence[float], tie: float) -> tuple[int, ...]:
    top = max(q)
    return tuple(a for a, v in enumerate(q) if v >= top - tie)


def _improve(current: int, q: Sequence[float], tie: float) -> int:
    top = max(q)
    return current if q[current] >= top - tie else q.index(top)


def _number_or_data(data: Any) -> Hashable:
    return float(data) if is_real(data) else data


def _number(data: Any) -> float:
    if not is_real(data) or not math.isfinite(data):
        raise InvalidModelError(f"a leaf holds {data!r}; expected a finite number")
    return float(data)


def _bool(data: Any) -> bool:
    if not isinstance(data, (bool, np.bool_)):
        raise InvalidModelError(f"a leaf of a terminal or valid tree holds {data!r}; "
                                "expected True or False")
    return bool(data)


def _check_tree(tree: Any) -> None:
    if not isinstance(tree, Tree):
        raise InvalidModelError(f"expected a Tree, got {type(tree).__name__}: {tree!r}")


def _variables_of(*trees: Tree) -> list[Variable]:
    found: dict[str, Variable] = {}
    for tree in trees:
        for var in tree.tested_variables():
            if found.setdefault(var.name, var) != var:
                raise InvalidModelError(f"two different variables are named {var.name!r}: "
                                        f"{found[var.name]!r} and {var!r}")
    return list(found.values())


def _terminal_of(fmdp: FactoredMDP, terminal: Tree | None) -> Tree:
    if terminal is None:
        terminal = fmdp.terminal_tree
    if terminal is None:
        raise InvalidModelError(
            "the model's terminal states are a function, not a tree: give terminal= a Tree "
            "over the current state with bool leaves (Tree.leaf(False) when none is terminal)")
    return _current_state_tree(terminal, "terminal")


def _valid_of(fmdp: FactoredMDP, valid: Tree | None) -> Tree:
    if valid is None:
        valid = fmdp.valid_tree if fmdp.valid_tree is not None else Tree.leaf(True)
    return _current_state_tree(valid, "valid")


def _current_state_tree(tree: Any, what: str) -> Tree:
    if not isinstance(tree, Tree):
        raise InvalidModelError(f"{what} must be a Tree with bool leaves, got {tree!r}")
    late = [v.name for v in tree.tested_variables("t+1")]
    if late:
        raise InvalidModelError(f"the {what} tree tests {late} at t+1; it is a function of "
                                "the current state")
    return tree


def _action_index(fmdp: FactoredMDP, action: int | str) -> int:
    if isinstance(action, str):
        if action not in fmdp.actions:
            raise UnknownNameError(f"unknown action {action!r}; expected one of "
                                   f"{list(fmdp.actions)}")
        return fmdp.actions.index(action)
    return fmdp.check_action(action)


def _check_model(fmdp: Any) -> None:
    if not isinstance(fmdp, FactoredMDP):
        raise InvalidModelError(f"expected a FactoredMDP (env.fmdp), got {type(fmdp).__name__}")


def _check_solver(fmdp: Any, theta: float, max_iterations: int) -> None:
    _check_model(fmdp)
    _check_theta(theta)
    check_int("max_iterations", max_iterations, minimum=1, error=InvalidMDPError)


def _check_theta(theta: Any) -> float:
    if not is_real(theta) or not theta > 0 or not math.isfinite(theta):
        raise InvalidMDPError(f"theta must be a number > 0, got {theta!r}")
    return theta


def _stopping_threshold(fmdp: Any, theta: float | None) -> float:
    """SVI's threshold: ``theta`` if given, else SPUDD's rule on ``fmdp.tolerance``, else 1e-8.

    At ``gamma = 0`` the first sweep is exact and the rule is ``inf``: stop after it.
    """
    _check_model(fmdp)
    if theta is not None:
        return _check_theta(theta)
    if fmdp.tolerance is None:
        return 1e-8
    gamma = fmdp.gamma
    if gamma == 1:
        raise InvalidMDPError("SPUDD's stopping rule tolerance * (1 - gamma) / (2 gamma) is 0 "
                              "at gamma = 1: give theta=")
    return math.inf if gamma == 0 else fmdp.tolerance * (1 - gamma) / (2 * gamma)


def _check_tolerance(tolerance: float) -> float:
    if not is_real(tolerance) or not 0 < tolerance < 1:
        raise InvalidMDPError(f"tolerance must be a number in (0, 1), got {tolerance!r}")
    return float(tolerance)


def _check_tie(tie: float) -> float:
    if not is_real(tie) or not 0 <= tie < math.inf:
        raise InvalidMDPError(f"tie_tolerance must be a number >= 0, got {tie!r}")
    return float(tie)
