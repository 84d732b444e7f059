"""Incremental tree induction of a factored model from observations (thesis Sec. 2.4.2).

SDYNA's learning phase (Degris, Sigaud & Wuillemin, "Learning the structure of factored Markov
decision processes in reinforcement learning problems", ICML 2006) grows, for every action
``a``, one decision tree per variable (the CPT ``T[a][X]`` of ``P(X' | s, a)``) and one reward
tree ``T_R[a]``, each by Incremental Tree Induction (ITI; Utgoff, Berkman & Clouse, "Decision
tree induction based on efficient tree restructuring", Machine Learning 29, 1997) from the
observed transitions ``(s, a, r, s')``:

- each sample goes down the tree along the path of ``s`` and is counted at every node of the
  path: the class counts ``n_y`` and, per candidate variable ``x`` (not tested above), the
  contingency table ``n[x = v, y]``;
- a leaf splits on the candidate with the smallest p-value of the chi-square test of
  independence between ``x`` and the class (:func:`chi_square`, :func:`chi_square_pvalue`)
  when that p-value is at most ``significance``;
- re-structuring, a simpler rule than ITI's transpositions: each time the number of samples
  at an internal node doubles, its test is checked again; if no candidate passes any more the
  node collapses into a leaf, and if another candidate now has a smaller p-value the subtree
  is rebuilt from its stored samples, best test first (docs/ambiguities.md#iti);
- a leaf predicts ``n_y / N``; a leaf without samples gets the prior of
  :class:`ModelLearner` (a CPT leaf: the variable keeps its value).

:class:`ModelLearner` holds the trees of one domain and turns them into a
:class:`~fest.models.factored.FactoredMDP` that structured value iteration can plan on.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from fest.checks import check_int, check_real, is_int
from fest.errors import InvalidModelError, InvalidSettingsError, InvalidStateError
from fest.models.factored import ActionDBN, FactoredMDP
from fest.models.tree import Tree, Variable

__all__ = [
    "MIN_SAMPLES",
    "SIGNIFICANCE",
    "Change",
    "ITITree",
    "ModelLearner",
    "chi_square",
    "chi_square_pvalue",
    "log_chi_square_pvalue",
]

#: Default significance level of a split (SPITI's, as in aGrUM's implementation).
SIGNIFICANCE = 0.01
#: Default number of samples a leaf holds before it tests a split.
MIN_SAMPLES = 10
#: A leaf tests again once its sample count has grown by this factor (at least by one).
TEST_GROWTH = 1.1
#: Relative difference under which two log p-values tie.
TIE = 1e-9


class Change(enum.IntEnum):
    """What one sample changed in a learned tree's predictions (ordered: more is larger)."""

    #: The same predictions: the leaf's frequencies stay ``{y: 1}``, the shape is unchanged.
    NONE = 0
    #: The frequencies of a leaf that had seen the sample's class moved.
    FREQUENCIES = 1
    #: A new outcome at a leaf (its first sample of that class), or a new shape.
    NEW = 2

Obs = tuple[int, ...]


# -- the chi-square test ---------------------------------------------------------------
def chi_square(table: Any) -> tuple[float, int]:
    """Pearson's chi-square statistic of independence of a contingency table, and its dof.

    Rows and columns whose total is zero are dropped first (a value never seen, a class never
    observed), so the degrees of freedom are ``(r - 1)(c - 1)`` over the non-empty ones; a
    table with fewer than two non-empty rows or columns gives ``(0.0, 0)``: nothing to test.
    No continuity correction; small expected counts are not pooled (docs/ambiguities.md#iti).

    Parameters
    ----------
    table : array-like, shape (r, c)
        Non-negative counts.

    Returns
    -------
    statistic : float
    dof : int

    Raises
    ------
    InvalidModelError
        If the table is not 2-d, or has a negative or non-finite entry.

    Examples
    --------
    >>> chi_square([[10, 0], [0, 10]])
    (20.0, 1)
    >>> chi_square([[3, 0], [5, 0]])       # one class only: nothing to test
    (0.0, 0)
    """
    t = np.asarray(table, dtype=float)
    if t.ndim != 2:
        raise InvalidModelError(f"a contingency table is 2-d, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InvalidModelError("a contingency table holds finite non-negative counts")
    rows, cols = t.sum(axis=1), t.sum(axis=0)
    t = t[rows > 0][:, cols > 0]
    r, c = t.shape
    if r < 2 or c < 2:
        return 0.0, 0
    rows, cols = t.sum(axis=1), t.sum(axis=0)
    expected = np.outer(rows, cols) / t.sum()
    return float(((t - expected) ** 2 / expected).sum()), (r - 1) * (c - 1)


def log_chi_square_pvalue(statistic: float, dof: int) -> float:
    """``log P(chi2_dof >= statistic)``, exact to rounding even where the p-value underflows.

    The upper tail of a chi-square with ``k`` degrees of freedom is the regularized upper
    incomplete gamma ``Q(k/2, x/2)``; it is computed by its series for ``x < a + 1`` and by
    its continued fraction (modified Lentz) otherwise (Press et al., Numerical Recipes,
    Sec. 6.2), in logarithms.

    Raises
    ------
    InvalidModelError
        If ``dof < 1`` or the statistic is negative or not finite.

    Examples
    --------
    >>> round(math.exp(log_chi_square_pvalue(3.841458820694124, 1)), 6)
    0.05
    >>> log_chi_square_pvalue(2000.0, 1) < math.log(1e-300)
    True
    """
    if not isinstance(dof, int | np.integer) or dof < 1:
        raise InvalidModelError(f"degrees of freedom must be an int >= 1, got {dof!r}")
    if not math.isfinite(statistic) or statistic < 0:
        raise InvalidModelError(f"a chi-square statistic is finite and >= 0, got {statistic!r}")
    a, x = dof / 2.0, statistic / 2.0
    if x == 0.0:
        return 0.0
    log_front = -x + a * math.log(x) - math.lgamma(a)
    if x < a + 1.0:  # series of the lower tail P, then Q = 1 - P
        term = total = 1.0 / a
        ap = a
        for _ in range(10_000):
            ap += 1.0
            term *= x / ap
            total += term
            if abs(term) < abs(total) * 1e-16:
                break
        lower = math.exp(log_front + math.log(total))
        return math.log1p(-min(lower, 1.0)) if lower < 1.0 else -math.inf
    tiny = 1e-300  # continued fraction of Q (modified Lentz)
    b = x + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, 10_000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return log_front + math.log(h)


def chi_square_pvalue(statistic: float, dof: int) -> float:
    """``P(chi2_dof >= statistic)``: :func:`log_chi_square_pvalue` exponentiated.

    Examples
    --------
    >>> round(chi_square_pvalue(6.634896601021214, 1), 6)
    0.01
    """
    return math.exp(log_chi_square_pvalue(statistic, dof))


# -- one incremental tree --------------------------------------------------------------
class _Node:
    """A node of an :class:`ITITree`: counts of every sample below it, samples at leaves."""

    __slots__ = ("check_at", "children", "counts", "free", "samples", "tables", "variable")

    def __init__(self, free: tuple[int, ...], sizes: Sequence[int], n_classes: int) -> None:
        self.free = free                       # candidate variables (not tested above)
        self.variable: int | None = None       # the tested variable of an internal node
        self.children: list[_Node] = []
        self.counts = np.zeros(n_classes)
        self.tables = {j: np.zeros((sizes[j], n_classes)) for j in free}
        self.samples: list[tuple[Obs, int]] = []
        self.check_at = 0

    @property
    def total(self) -> int:
        return int(self.counts.sum())

    def count(self, s: Obs, y: int) -> None:
        self.counts[y] += 1
        for j, table in self.tables.items():
            table[s[j], y] += 1


class ITITree:
    """An incrementally induced decision tree predicting a class from a state (ITI).

    Parameters
    ----------
    variables : sequence of Variable
        The state variables a node may test (an observation holds one index per variable).
    n_classes : int
        Classes are ``0 .. n_classes - 1`` (a CPT: the target's value indices).
    significance : float
        Split when the chi-square p-value is at most ``significance`` (in (0, 1)).
    min_samples : int
        A leaf tests a split once it holds this many samples (>= 2), and again each time
        its count has grown by :data:`TEST_GROWTH`: repeated tests of one leaf on every new
        sample would make a chance split of a noisy leaf almost certain.
    prefer : int, optional
        The candidate that wins a tie of p-values (a CPT prefers its own variable: two
        variables that determine each other on the observed states give equal tests).

    Raises
    ------
    InvalidSettingsError
        If a parameter is out of range.

    Examples
    --------
    The class is the value of variable 0; variable 1 is noise.

    >>> import numpy as np
    >>> xs = [Variable("a", (0, 1)), Variable("b", (0, 1))]
    >>> tree = ITITree(xs, n_classes=2)
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(200):
    ...     s = (int(rng.integers(2)), int(rng.integers(2)))
    ...     _ = tree.add(s, s[0])
    >>> tree.tested(), tree.counts((1, 0)).tolist()
    ((0,), [0.0, 109.0])
    """

    def __init__(self, variables: Sequence[Variable], n_classes: int,
                 significance: float = SIGNIFICANCE, min_samples: int = MIN_SAMPLES,
                 prefer: int | None = None) -> None:
        self.variables = tuple(variables)
        self.prefer = prefer
        self.n_classes = check_int("n_classes", n_classes, minimum=1, error=InvalidSettingsError)
        self.significance = check_real("significance", significance, 0.0, 1.0,
                                       error=InvalidSettingsError)
        if not 0 < self.significance < 1:
            raise InvalidSettingsError(f"significance must be in (0, 1), got {significance!r}")
        self.log_significance = math.log(self.significance)
        self.min_samples = check_int("min_samples", min_samples, minimum=2,
                                     error=InvalidSettingsError)
        self.sizes = [len(v) for v in self.variables]
        self.root = _Node(tuple(range(len(self.variables))), self.sizes, self.n_classes)
        self.n_samples = 0
        #: Incremented at every change of the tree's shape (a split, a collapse, a rebuild).
        self.version = 0

    # -- learning ---------------------------------------------------------------------
    def add(self, s: Obs, y: int) -> Change:
        """Count the sample ``(s, y)`` along its path, split or re-structure (ITI's update).

        Returns
        -------
        Change
            What the sample changed in the tree's predictions: ``NONE`` when its shape is
            unchanged and the sample's leaf held samples of class ``y`` only (its counts
            ``n_y / N`` stay ``{y: 1}``); ``NEW`` when the shape changed or the leaf had no
            sample of class ``y`` (an outcome new there); ``FREQUENCIES`` otherwise.

        Raises
        ------
        InvalidStateError
            If ``s`` does not hold one value index per variable or ``y`` is not a class.

        Examples
        --------
        >>> tree = ITITree([Variable("a", (0, 1))], n_classes=2)
        >>> [tree.add((0,), 1).name, tree.add((1,), 1).name, tree.add((1,), 0).name,
        ...  tree.add((0,), 0).name]
        ['NEW', 'NONE', 'NEW', 'FREQUENCIES']
        """
        self._check(s, y)
        self.n_samples += 1
        version = self.version
        node = self.root
        path = []
        while node.variable is not None:
            node.count(s, y)
            path.append(node)
            node = node.children[s[node.variable]]
        seen, total = node.counts[y], node.counts.sum()
        node.count(s, y)
        node.samples.append((s, y))
        due = next((inner for inner in path if inner.total >= inner.check_at), None)
        if due is not None:  # re-structure at most once, at the highest node due
            self._restructure(due)
        elif node.total >= max(node.check_at, self.min_samples):
            self._grow(node)
        if self.version != version or not seen:
            return Change.NEW
        return Change.NONE if seen == total else Change.FREQUENCIES

    def _check(self, s: Obs, y: int) -> None:
        if len(s) != len(self.sizes) or any(
                not 0 <= v < n for v, n in zip(s, self.sizes, strict=True)):
            raise InvalidStateError(f"state {s!r} is not one value index per variable "
                                    f"(sizes {self.sizes})")
        if not 0 <= y < self.n_classes:
            raise InvalidStateError(f"class {y!r} is outside 0..{self.n_classes - 1}")

    def best_test(self, node: _Node) -> tuple[int | None, float]:
        """The candidate of smallest chi-square log p-value at ``node`` (None if untestable)."""
        best, best_logp = None, 0.0
        for j in node.free:
            stat, dof = chi_square(node.tables[j])
            if dof:
                logp = log_chi_square_pvalue(stat, dof)
                tie = best is not None and math.isclose(logp, best_logp, rel_tol=TIE)
                if best is None or (logp < best_logp and not tie) or (tie and j == self.prefer):
                    best, best_logp = j, logp
        return best, best_logp

    def _grow(self, node: _Node) -> None:
        """Split ``node`` (a leaf) while a test passes, then its children (top-down induction)."""
        if np.count_nonzero(node.counts) < 2 or node.total < self.min_samples:
            return
        node.check_at = max(node.total + 1, math.ceil(node.total * TEST_GROWTH))
        j, logp = self.best_test(node)
        if j is None or logp > self.log_significance:
            return
        self._split(node, j)
        for child in node.children:
            self._grow(child)

    def _split(self, node: _Node, j: int) -> None:
        self.version += 1
        free = tuple(k for k in node.free if k != j)
        node.variable = j
        node.children = [_Node(free, self.sizes, self.n_classes) for _ in range(self.sizes[j])]
        for s, y in node.samples:
            child = node.children[s[j]]
            child.count(s, y)
            child.samples.append((s, y))
        node.samples = []
        node.check_at = 2 * node.total

    def _restructure(self, node: _Node) -> None:
        """Keep ``node``'s test only if it is still the best one and passes; else rebuild."""
        node.check_at = 2 * node.total
        j, logp = self.best_test(node)
        if j == node.variable and logp <= self.log_significance:
            return
        samples = self._samples(node)
        self.version += 1
        node.variable, node.children, node.samples = None, [], samples
        self._grow(node)

    def _samples(self, node: _Node) -> list[tuple[Obs, int]]:
        if node.variable is None:
            return list(node.samples)
        return [x for child in node.children for x in self._samples(child)]

    # -- reading ----------------------------------------------------------------------
    def counts(self, s: Obs) -> np.ndarray:
        """The class counts ``n_y`` at the leaf of ``s`` (a copy)."""
        node = self.root
        while node.variable is not None:
            node = node.children[s[node.variable]]
        return node.counts.copy()

    def leaf_samples(self) -> Iterator[tuple[tuple[tuple[int, int], ...], list]]:
        """Yield ``(path, samples)`` per leaf: the path as ``((variable, value index), ...)``,
        the samples as ``[(state, class), ...]``."""
        return ((path, node.samples) for path, node in self._leaves(self.root, ()))

    def leaf_tables(self, j: int) -> Iterator[tuple[tuple[tuple[int, int], ...], np.ndarray]]:
        """Yield ``(path, table)`` per leaf: ``table[v, y]`` counts the leaf's samples whose
        variable ``j`` has value index ``v`` and whose class is ``y`` (a copy).

        The same counts as :meth:`leaf_samples` gives, without going through the samples: a
        leaf keeps this table for every variable not tested above it, and a tested one has
        its path's value.

        Raises
        ------
        InvalidStateError
            If ``j`` is not a variable index.

        Examples
        --------
        >>> tree = ITITree([Variable("a", (0, 1))], n_classes=2)
        >>> for s, y in [((0,), 1), ((0,), 1), ((1,), 0)]:
        ...     _ = tree.add(s, y)
        >>> [table.tolist() for _, table in tree.leaf_tables(0)]
        [[[0.0, 2.0], [1.0, 0.0]]]
        """
        if not is_int(j) or not 0 <= j < len(self.sizes):
            raise InvalidStateError(f"variable index {j!r} is outside 0..{len(self.sizes) - 1}")
        for path, node in self._leaves(self.root, ()):
            if j in node.tables:
                yield path, node.tables[j].copy()
                continue
            table = np.zeros((self.sizes[j], self.n_classes))
            table[dict(path)[j]] = node.counts
            yield path, table

    def _leaves(self, node: _Node, path: tuple) -> Iterator[tuple[tuple, _Node]]:
        if node.variable is None:
            yield path, node
            return
        for k, child in enumerate(node.children):
            yield from self._leaves(child, (*path, (node.variable, k)))

    def tested(self) -> tuple[int, ...]:
        """Indices of the variables tested anywhere, sorted."""
        found: set[int] = set()
        stack = [self.root]
        while stack:
            node = stack.pop()
            if node.variable is not None:
                found.add(node.variable)
                stack.extend(node.children)
        return tuple(sorted(found))

    def n_leaves(self) -> int:
        """Number of leaves."""
        stack, leaves = [self.root], 0
        while stack:
            node = stack.pop()
            leaves += node.variable is None
            stack.extend(node.children)
        return leaves

    def to_tree(self, leaf: Callable[[np.ndarray, dict[int, int]], Tree]) -> Tree:
        """The tree as a :class:`~fest.models.tree.Tree`.

        ``leaf(counts, fixed)`` makes the subtree of a leaf from its class counts and the
        values ``{variable index: value index}`` fixed by its path.
        """
        def rec(node: _Node, fixed: dict[int, int]) -> Tree:
            if node.variable is None:
                return leaf(node.counts, fixed)
            var = self.variables[node.variable]
            return Tree.node(var, {label: rec(child, {**fixed, node.variable: k})
                                   for k, (label, child)
                                   in enumerate(zip(var.values, node.children, strict=True))})

        return rec(self.root, {})


# -- the model of a domain -------------------------------------------------------------
class ModelLearner:
    """The learned factored model: ITI trees ``T[a][X]``, ``T_R[a]`` and the terminal tree.

    SDYNA's learning phase (Degris et al. 2006; thesis Sec. 2.4.2). Rewards are classes: each
    distinct observed reward is one class of ``T_R[a]`` (a new value widens the tables), and
    a leaf predicts the mean reward of its samples. Terminal states are learned too: a tree
    over the next state with classes terminal / not, whose leaf is terminal when most of its
    samples were (docs/ambiguities.md#iti).

    Priors of leaves without samples: a CPT leaf keeps the variable's value (the DBN
    convention for a variable without a CPT); a reward leaf predicts 0; a terminal leaf is
    not terminal.

    Parameters
    ----------
    variables : sequence of Variable
    actions : sequence of str
    significance, min_samples
        As in :class:`ITITree`.

    Examples
    --------
    >>> import fest
    >>> env = fest.make("coffee")
    >>> model = ModelLearner(env.variables, env.actions)
    >>> model.fmdp(0.9).dbns[0].parents("L")     # nothing seen: every variable persists
    ('L',)
    """

    def __init__(self, variables: Sequence[Variable], actions: Sequence[str],
                 significance: float = SIGNIFICANCE, min_samples: int = MIN_SAMPLES) -> None:
        self.variables = tuple(variables)
        self.actions = tuple(actions)
        if not self.variables or not self.actions:
            raise InvalidModelError("a model needs at least one variable and one action")
        tree = lambda k, i=None: ITITree(self.variables, k, significance, min_samples, i)  # noqa: E731
        self.cpts = [[tree(len(v), i) for i, v in enumerate(self.variables)]
                     for _ in self.actions]
        self.reward_values: list[float] = []
        self.rewards = [tree(1) for _ in self.actions]
        self.terminal = tree(2)
        self.first_state: Obs | None = None
        self.n_samples = 0
        self._fmdp: FactoredMDP | None = None  # the last fmdp(), while no update changed it

    def update(self, s: Obs, a: int, r: float, s_next: Obs, terminated: bool) -> Change:
        """UPDATE-FMDP: add one observed transition to every tree it informs.

        Returns
        -------
        Change
            The largest change of the trees it updated (:meth:`ITITree.add`): ``NONE`` means
            :meth:`fmdp` gives the same model as before the update.

        Raises
        ------
        InvalidStateError
            If a state is not one value index per variable.
        InvalidModelError
            If ``a`` is not an action index or ``r`` is not finite.
        """
        if not 0 <= a < len(self.actions):
            raise InvalidModelError(f"action {a!r} is outside 0..{len(self.actions) - 1}")
        if not math.isfinite(r):
            raise InvalidModelError(f"reward {r!r} is not a finite number")
        s, s_next = tuple(s), tuple(s_next)
        if self.first_state is None:
            self.first_state = s
        self.n_samples += 1
        changes = [tree.add(s, s_next[i]) for i, tree in enumerate(self.cpts[a])]
        changes.append(self.rewards[a].add(s, self._reward_class(float(r))))
        changes.append(self.terminal.add(s_next, int(bool(terminated))))
        change = max(changes)
        if change > Change.NONE:
            self._fmdp = None
        return change

    def _reward_class(self, r: float) -> int:
        if r not in self.reward_values:
            self.reward_values.append(r)
            for tree in self.rewards:
                _widen(tree, len(self.reward_values))
        return self.reward_values.index(r)

    # -- the model as trees -----------------------------------------------------------
    def cpt_tree(self, a: int, i: int) -> Tree:
        """``T[a][X_i]`` as a CPT tree: leaves ``{label: n_y / N}``, unseen leaves persist."""
        var = self.variables[i]

        def leaf(counts: np.ndarray, fixed: dict[int, int]) -> Tree:
            total = counts.sum()
            if total:
                return Tree.leaf({var.values[k]: n / total for k, n in enumerate(counts) if n})
            if i in fixed:
                return Tree.leaf({var.values[fixed[i]]: 1.0})
            return Tree.node(var, {label: Tree.leaf({label: 1.0}) for label in var.values})

        return self.cpts[a][i].to_tree(leaf)

    def reward_tree(self, a: int) -> Tree:
        """``T_R[a]``: leaves hold the mean observed reward (0 where nothing was seen)."""
        values = np.array(self.reward_values or [0.0])

        def leaf(counts: np.ndarray, fixed: dict[int, int]) -> Tree:
            total = counts.sum()
            return Tree.leaf(float(counts[:len(values)] @ values / total) if total else 0.0)

        return self.rewards[a].to_tree(leaf)

    def terminal_tree(self) -> Tree:
        """Terminal states: a leaf is terminal when most of its samples ended the episode."""
        return self.terminal.to_tree(lambda counts, fixed: Tree.leaf(bool(counts[1] > counts[0])))

    def parents(self, a: int, i: int) -> tuple[str, ...]:
        """The variables ``T[a][X_i]`` tests (``X_i`` itself when it tests none: it persists)."""
        tested = self.cpts[a][i].tested()
        return tuple(self.variables[j].name for j in tested) or (self.variables[i].name,)

    def n_leaves(self) -> int:
        """Leaves of all the learned trees."""
        trees = [*(t for row in self.cpts for t in row), *self.rewards, self.terminal]
        return sum(t.n_leaves() for t in trees)

    def fmdp(self, gamma: float) -> FactoredMDP:
        """The learned model as a :class:`~fest.models.factored.FactoredMDP` (for SVI).

        Its start distribution is the first observed state (read lazily; planning never
        reads it). The same object again while no update changed the predictions (every
        update since returned ``Change.NONE``) and ``gamma`` is the same.
        """
        if self._fmdp is not None and self._fmdp.gamma == gamma:
            return self._fmdp
        dbns = [ActionDBN(name, {v.name: self.cpt_tree(a, i)
                                 for i, v in enumerate(self.variables)})
                for a, name in enumerate(self.actions)]
        rewards = {name: self.reward_tree(a) for a, name in enumerate(self.actions)}
        first = self.first_state or tuple(0 for _ in self.variables)
        self._fmdp = FactoredMDP(self.variables, self.actions, dbns, rewards, gamma,
                                 terminal=self.terminal_tree(), initial=lambda: [(first, 1.0)])
        return self._fmdp


def _widen(tree: ITITree, n_classes: int) -> None:
    """Give every node of ``tree`` room for ``n_classes`` classes (a new reward value)."""
    if n_classes <= tree.n_classes:
        return
    extra = n_classes - tree.n_classes
    tree.n_classes = n_classes
    stack = [tree.root]
    while stack:
        node = stack.pop()
        node.counts = np.concatenate([node.counts, np.zeros(extra)])
        node.tables = {j: np.pad(t, ((0, 0), (0, extra))) for j, t in node.tables.items()}
        stack.extend(node.children)
