"""Factored MDPs: action DBNs and the factored model (thesis Sec. 2.4.1).

A state is a vector of variables ``s = <x_1, ..., x_n>``; for each action a dynamic
Bayesian network (DBN) gives, for each variable, a conditional probability table (CPT)
represented as a decision tree (Fig. 2.3). Rewards, policies and values are decision
trees too (Fig. 2.4). There are no synchronic arcs: next values are independent given
the current state, so ``T(s, a, s') = prod_i P(x_i' | s, a)``.

:class:`FactoredMDP` is both the simulator (``sample``) and the exact model
(``transition``, ``to_mdp``): both read the same trees. The variables and trees are in
:mod:`fest.models.tree` and are re-exported here.
"""

from __future__ import annotations

import itertools
import math
import operator
import types
from bisect import bisect_right
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fest.checks import check_real, is_int, is_real
from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidStateError,
    StateSpaceTooLargeError,
    UnknownNameError,
)
from fest.models.mdp import MDP
from fest.models.tree import DISTRIBUTION_TOLERANCE, Tree, Variable, path_text

__all__ = [
    "DISTRIBUTION_TOLERANCE",
    "MAX_BYTES",
    "MAX_STATES",
    "ActionDBN",
    "FactoredMDP",
    "Tree",
    "Variable",
]

#: Default largest number of variable-value combinations ``to_mdp`` enumerates.
MAX_STATES = 10**6
#: Default largest size in bytes of the dense ``P`` and ``R`` arrays ``to_mdp`` builds.
MAX_BYTES = 2**30

Obs = tuple[int, ...]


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
            late = tuple(v.name for v in tree.tested_variables("t+1"))
            if late:
                raise InvalidModelError(
                    f"action {self.action!r}: the CPT of {name!r} tests {late!r} at t+1 "
                    "(synchronic arcs are not allowed)")
        object.__setattr__(self, "cpts", types.MappingProxyType(cpts))

    def parents(self, var: str) -> tuple[str, ...]:
        """Variables at time t that the next value of ``var`` depends on (itself if it persists)."""
        tree = self.cpts.get(var)
        return (var,) if tree is None else tuple(v.name for v in tree.tested_variables())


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
        Terminal (goal) states: an episode ends on entering one. Given as a tree, it is kept
        as :attr:`terminal_tree`, which structured dynamic programming
        (:mod:`fest.models.sdp`) needs; a callable leaves ``terminal_tree`` None.
    initial : sequence of (obs, probability), or callable () -> such a sequence
        The start distribution over valid, non-terminal states. A callable is called (and
        its result checked) on the first read of :attr:`initial`: a model whose start
        distribution is too large to list (many distractors) can still be built, and
        the callable raises ``StateSpaceTooLargeError`` when it is read.
    valid : callable obs -> bool, or Tree with bool leaves, optional
        Excludes documented invalid combinations of values (default: all are valid). Given
        as a tree (or omitted), it is kept as :attr:`valid_tree`: structured dynamic
        programming then treats the combinations that are not states as don't-care; a
        callable leaves ``valid_tree`` None.
    metadata : mapping, optional
        Facts about the model that are not part of it (e.g. the ``tolerance`` of a SPUDD
        file), kept read-only as :attr:`metadata`.
    tolerance : float, optional
        How close to optimal a solution must be, when the model's source says so (a SPUDD
        file's ``tolerance``): kept as :attr:`tolerance` (default None: not said).
        :func:`fest.models.sdp.structured_value_iteration` derives its stopping threshold
        from it (docs/ambiguities.md#spudd-stopping).

    Raises
    ------
    InvalidModelError
        If a variable or action repeats, an action lacks a DBN or reward tree, a tree
        tests a variable that is not one of ``variables``, a CPT leaf is not a
        distribution, a reward leaf is not a number, gamma is outside [0, 1], the
        tolerance is not a number > 0, or the initial distribution is not a distribution
        over valid non-terminal states.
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
                 valid: Callable[[Obs], bool] | Tree | None = None,
                 metadata: Mapping[str, Any] | None = None,
                 tolerance: float | None = None) -> None:
        self.metadata = types.MappingProxyType(dict(metadata or {}))
        if tolerance is not None and (not is_real(tolerance) or not math.isfinite(tolerance)
                                      or tolerance <= 0):
            raise InvalidModelError(f"tolerance must be a number > 0 or None, got {tolerance!r}")
        self.tolerance = None if tolerance is None else float(tolerance)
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
        self.gamma = check_real("gamma", gamma, 0.0, 1.0, error=InvalidModelError)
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
                if not is_real(data) or not math.isfinite(data):
                    raise InvalidModelError(f"reward tree of {action!r} at {path_text(path)}: "
                                            f"leaf {data!r} is not a finite number")
        self.terminal_tree = terminal if isinstance(terminal, Tree) else None
        if isinstance(terminal, Tree):
            self._check_tree_variables(terminal, "the terminal tree")
            tree = terminal
            terminal = lambda s: bool(tree.evaluate(s, self.variables))  # noqa: E731
        if not callable(terminal):
            raise InvalidModelError(f"terminal must be a callable or a Tree, got {terminal!r}")
        self.valid_tree = Tree.leaf(True) if valid is None else (
            valid if isinstance(valid, Tree) else None)
        if isinstance(valid, Tree):
            self._check_tree_variables(valid, "the valid tree")
            valid_tree = valid
            valid = lambda s: bool(valid_tree.evaluate(s, self.variables))  # noqa: E731
        if valid is not None and not callable(valid):
            raise InvalidModelError(f"valid must be a callable, a Tree or None, got {valid!r}")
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
            if not is_real(p) or not math.isfinite(p) or p < 0:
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
            if not is_int(value):
                raise InvalidStateError(f"state {obs!r}: {var.name} = {value!r} is not an "
                                        f"integer index in 0..{len(var) - 1}")
            value = int(value)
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
        if not is_int(a):
            raise InvalidActionError(f"action {a!r} is not an index in 0..{len(self.actions) - 1}"
                                     f" ({list(self.actions)})")
        if not 0 <= a < len(self.actions):
            raise InvalidActionError(f"action {a!r} is outside 0..{len(self.actions) - 1} "
                                     f"({list(self.actions)})")
        return int(a)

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
                parents = (var,) if tree is None else tree.tested_variables()
                per_var.append((_key_function([self._position[p.name] for p in parents]), {},
                                tree, i))
            self._cpt.append(tuple(per_var))
        n = len(self.variables)
        self._reward_key = []
        for tree in self.rewards:
            # the key reads obs + next_obs: a variable tested at t+1 sits n places further
            positions = [*(self._position[v.name] for v in tree.tested_variables("t")),
                         *(self._position[v.name] + n for v in tree.tested_variables("t+1"))]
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

    def sample(self, obs: Sequence[int], a: int, rng: np.random.Generator,
               check: bool = True) -> Obs:
        """Draw a next state: each variable from its own CPT leaf (no synchronic arcs).

        ``check=False`` skips validating ``obs`` and ``a``, for callers (an environment's
        ``step``) that have checked them already.
        """
        if check:
            obs, a = self.check_state(obs), self.check_action(a)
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

    def reward(self, obs: Sequence[int], a: int, next_obs: Sequence[int],
               check: bool = True) -> float:
        """R^a_{ss'}: the reward tree of ``a`` evaluated on ``obs`` and ``next_obs``.

        ``check=False`` skips validating the states and the action (already checked).
        """
        if check:
            obs, a = self.check_state(obs), self.check_action(a)
            next_obs = self.check_state(next_obs)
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
                    R[a, i, j] = self.reward(s, a, s2, check=False)
        terminal = np.array([self.is_terminal(s) for s in states], dtype=bool)
        return MDP(P, R, self.gamma, terminal=terminal,
                   states=[self.describe(s) for s in states], actions=list(self.actions))


def _key_function(positions: Sequence[int]) -> Callable[[Obs], Any]:
    if not positions:
        return lambda obs: ()
    return operator.itemgetter(*positions)
