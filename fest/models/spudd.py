"""Read factored MDPs written in the SPUDD format (Hoey, St-Aubin, Hu & Boutilier 1999).

The format (as read by SPUDD 3.6's ``mdpparser.y``)::

    // a comment
    (variables (huc yes no) (l office shop) ...)
    [unnormalised]
    dd NAME TREE enddd                  a named tree, referred to as (NAME)
    action NAME [COST]                  one CPT tree per variable, an optional cost tree
        huc  TREE
        ...
        cost TREE
    endaction
    reward TREE
    discount 0.9
    tolerance 0.1                       (or horizon N)

A TREE is ``(var (value TREE) ...)`` with one branch per value; a leaf ``(p1 ... pn)`` gives
the distribution of the CPT's variable over its values in declaration order (one number
for a reward or cost); ``(var' (value (p)) ...)`` gives the same distribution branch by
branch; ``(NAME)`` refers to a ``dd`` or to the built-in ``SAMEvar`` (the variable keeps its
value); ``[* TREE ...]`` and ``[+ TREE ...]`` multiply and add trees.

Semantics (SPUDD's): the reward is a function of the current state, the cost of the action
is subtracted, there are no terminal states: ``R^a(s) = reward(s) - cost_a(s)``. The format
has no start state; the model's start distribution is uniform over all states unless given.
The file's ``tolerance`` is the precision asked of the solution; structured value iteration
stops by SPUDD's rule on it (:func:`fest.models.sdp.structured_value_iteration`).
Not supported (an ``InvalidModelError`` names them): observations and beliefs (POMDPs), a
CPT that tests the primed value of another variable (a synchronic arc), a missing CPT.
"""

from __future__ import annotations

import itertools
import math
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fest.errors import InvalidModelError, StateSpaceTooLargeError
from fest.models.factored import MAX_STATES, ActionDBN, FactoredMDP, Tree, Variable

__all__ = ["read_spudd"]

_TOKEN = re.compile(r"[()\[\]]|[^\s()\[\]]+")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_UNSUPPORTED = {"observations", "observe", "belief", "endobserve", "endbelief"}


class _Tokens:
    def __init__(self, text: str) -> None:
        text = re.sub(r"//[^\n]*", " ", text)
        self.items = _TOKEN.findall(text)
        self.i = 0

    def peek(self, k: int = 0) -> str | None:
        j = self.i + k
        return self.items[j] if j < len(self.items) else None

    def next(self, expected: str | None = None) -> str:
        tok = self.peek()
        if tok is None:
            raise InvalidModelError(
                f"SPUDD: unexpected end of input (expected {expected or 'more'})")
        if expected is not None and tok != expected:
            raise InvalidModelError(f"SPUDD: expected {expected!r} at token {self.i}, got {tok!r}")
        self.i += 1
        return tok

    def number(self, what: str) -> float:
        tok = self.next()
        if not _NUMBER.match(tok):
            raise InvalidModelError(f"SPUDD: {what} must be a number, got {tok!r}")
        return float(tok)


# expressions: ("leaf", floats) | ("node", var, primed, {value: expr}) | ("ref", name)
# | ("op", "*" or "+", [expr, ...])
def _expr(tokens: _Tokens) -> tuple:
    tok = tokens.next()
    if tok == "[":
        op = tokens.next()
        if op not in ("*", "+"):
            raise InvalidModelError(f"SPUDD: '[' must be followed by '*' or '+', got {op!r}")
        parts = []
        while tokens.peek() != "]":
            parts.append(_expr(tokens))
        tokens.next("]")
        return ("op", op, parts)
    if tok != "(":
        raise InvalidModelError(f"SPUDD: a tree starts with '(' or '[', got {tok!r}")
    head = tokens.peek()
    if head is not None and _NUMBER.match(head):
        values = []
        while tokens.peek() != ")":
            values.append(tokens.number("a leaf entry"))
        tokens.next(")")
        return ("leaf", tuple(values))
    name = tokens.next()
    if tokens.peek() == ")":
        tokens.next(")")
        return ("ref", name)
    branches: dict[str, tuple] = {}
    while tokens.peek() == "(":
        tokens.next("(")
        value = tokens.next()
        branches[value] = _expr(tokens)
        tokens.next(")")
    tokens.next(")")
    primed = name.endswith("'")
    return ("node", name.rstrip("'"), primed, branches)


class _Model:
    """The variables and named trees of a file, and the evaluation of expressions."""

    def __init__(self, variables: list[Variable]) -> None:
        self.variables = {v.name: v for v in variables}
        self.dds: dict[str, tuple] = {}

    def resolve(self, name: str) -> tuple:
        if name in self.dds:
            return self.dds[name]
        if name.startswith("SAME") and name[4:] in self.variables:
            var = self.variables[name[4:]]
            return ("node", var.name, False, {
                v: ("node", var.name, True, {w: ("leaf", (float(v == w),)) for w in var.values})
                for v in var.values})
        raise InvalidModelError(f"SPUDD: unknown tree name {name!r}; expected a dd or one of "
                                f"{['SAME' + n for n in self.variables]}")

    def parents(self, expr: tuple, out: dict[str, None]) -> dict[str, None]:
        kind = expr[0]
        if kind == "node":
            if expr[1] not in self.variables:
                raise InvalidModelError(f"SPUDD: unknown variable {expr[1]!r}; expected one "
                                        f"of {list(self.variables)}")
            if not expr[2]:
                out.setdefault(expr[1], None)
            for child in expr[3].values():
                self.parents(child, out)
        elif kind == "ref":
            self.parents(self.resolve(expr[1]), out)
        elif kind == "op":
            for part in expr[2]:
                self.parents(part, out)
        return out

    def evaluate(self, expr: tuple, labels: dict, target: Variable | None,
                 where: str) -> np.ndarray:
        kind = expr[0]
        if kind == "leaf":
            return np.array(expr[1])
        if kind == "ref":
            return self.evaluate(self.resolve(expr[1]), labels, target, where)
        if kind == "op":
            parts = [self.evaluate(p, labels, target, where) for p in expr[2]]
            try:
                combine = np.multiply if expr[1] == "*" else np.add
                return combine.reduce(np.broadcast_arrays(*parts))
            except ValueError:
                raise InvalidModelError(f"SPUDD {where}: [{expr[1]} ...] of trees with "
                                        f"leaves of different lengths") from None
        _, name, primed, branches = expr
        var = self.variables.get(name)
        if var is None:
            raise InvalidModelError(f"SPUDD {where}: unknown variable {name!r}; expected one "
                                    f"of {list(self.variables)}")
        missing = [v for v in var.values if v not in branches]
        extra = [v for v in branches if v not in var.values]
        if missing or extra:
            raise InvalidModelError(f"SPUDD {where}: the node testing {name!r} has branches "
                                    f"{list(branches)}, expected {list(var.values)}")
        if not primed:
            return self.evaluate(branches[labels[name]], labels, target, where)
        if target is None or name != target.name:
            raise InvalidModelError(
                f"SPUDD {where}: tests {name}' (the next value of {name!r}); only a CPT's own "
                "variable may be primed (no synchronic arcs)")
        column = []
        for value in var.values:
            p = self.evaluate(branches[value], labels, target, where)
            if p.size != 1:
                raise InvalidModelError(f"SPUDD {where}: under {name}'={value} a leaf must be "
                                        f"one number, got {p.tolist()}")
            column.append(float(p.ravel()[0]))
        return np.array(column)

    def tree(self, exprs: Sequence[tuple], fn: Callable[[list[np.ndarray]], Any]) -> Tree:
        # the reduced tree over the variables the expressions test, leaves fn(values)
        names: dict[str, None] = {}
        for e in exprs:
            self.parents(e, names)
        tested = [self.variables[n] for n in names]
        return Tree.from_function(tested, fn)


def _cpt(model: _Model, expr: tuple, var: Variable, normalise: bool, where: str) -> Tree:
    def leaf(labels: dict) -> dict:
        p = model.evaluate(expr, labels, var, where)
        if p.shape != (len(var),):
            raise InvalidModelError(f"SPUDD {where}: a leaf gives {p.tolist()}, expected "
                                    f"{len(var)} probabilities for {var.values}")
        if normalise:
            total = p.sum()
            if total <= 0:
                raise InvalidModelError(f"SPUDD {where}: cannot normalise {p.tolist()}")
            p = p / total
        return {value: float(q) for value, q in zip(var.values, p, strict=True)}

    return model.tree([expr], leaf)


def _scalar(model: _Model, expr: tuple, labels: dict, where: str) -> float:
    r = model.evaluate(expr, labels, None, where)
    if r.size != 1:
        raise InvalidModelError(f"SPUDD {where}: a leaf must be one number, got {r.tolist()}")
    return float(r.ravel()[0])


def read_spudd(text_or_path: str | os.PathLike,
               initial: Sequence[tuple[Sequence[int], float]] | None = None) -> FactoredMDP:
    """Read a SPUDD file (or its text) into a :class:`~fest.models.factored.FactoredMDP`.

    Parameters
    ----------
    text_or_path : str or path-like
        The text of the problem, or the path of a file holding it (a ``Path``, or a str
        naming an existing file).
    initial : sequence of (obs, probability), optional
        Start distribution; default uniform over all states (SPUDD has no start state),
        listed on first use.

    Returns
    -------
    FactoredMDP
        Variables in declaration order with the declared value names; one DBN per action
        with reduced CPT trees; reward trees ``reward(s) - cost_a(s)`` at time t; no
        terminal states (``terminal_tree`` is the leaf False, so that
        :func:`~fest.models.sdp.structured_value_iteration` solves it as it is);
        ``tolerance`` is the file's ``tolerance`` (None without one), by which
        ``structured_value_iteration`` stops as SPUDD does
        (docs/ambiguities.md#spudd-stopping); ``metadata`` holds ``tolerance`` and
        ``horizon`` when given.

    Raises
    ------
    InvalidModelError
        On a syntax error, an unknown variable, value or tree name, a missing branch or
        CPT, a leaf of the wrong length, a distribution that does not sum to 1 (unless the
        file says ``unnormalised``), a synchronic arc, or a POMDP construct.

    Examples
    --------
    >>> m = read_spudd('''
    ... (variables (lit yes no))
    ... action toggle  lit (lit (yes (0.1 0.9)) (no (0.8 0.2)))  endaction
    ... action wait    lit (SAMElit)  cost (0.5)  endaction
    ... reward (lit (yes (1.0)) (no (0.0)))
    ... discount 0.9  tolerance 0.01''')
    >>> m.transition((1,), 0), m.reward((0,), 1, (0,)), dict(m.metadata)
    ([((0,), 0.8), ((1,), 0.2)], 0.5, {'tolerance': 0.01})
    >>> m.terminal_tree, m.tolerance
    (Tree.leaf(False), 0.01)
    """
    if isinstance(text_or_path, os.PathLike) or (
            isinstance(text_or_path, str) and "\n" not in text_or_path
            and os.path.isfile(text_or_path)):
        text = Path(text_or_path).read_text()
    elif isinstance(text_or_path, str):
        text = text_or_path
    else:
        raise InvalidModelError(f"read_spudd needs the text or path of a SPUDD file, got "
                                f"{text_or_path!r}")
    tokens = _Tokens(text)
    tokens.next("(")
    tokens.next("variables")
    variables = []
    while tokens.peek() == "(":
        tokens.next("(")
        name, values = tokens.next(), []
        while tokens.peek() != ")":
            values.append(tokens.next())
        tokens.next(")")
        variables.append(Variable(name, tuple(values)))
    tokens.next(")")
    model = _Model(variables)
    normalise, actions, reward_expr = False, {}, None
    gamma, metadata = None, {}
    while (tok := tokens.peek()) is not None:
        tokens.next()
        if tok.lower() in _UNSUPPORTED or (tok == "(" and tokens.peek() in _UNSUPPORTED):
            raise InvalidModelError(f"SPUDD: {tokens.peek() if tok == '(' else tok!r} is a "
                                    "POMDP construct, not supported")
        if tok in ("unnormalised", "unnormalized"):
            normalise = True
        elif tok == "dd":
            name = tokens.next()
            model.dds[name] = _expr(tokens)
            tokens.next("enddd")
        elif tok == "action":
            name = tokens.next()
            fixed = tokens.number("an action cost") if _NUMBER.match(tokens.peek() or "") else 0.0
            cpts, cost = {}, None
            while (part := tokens.next()) != "endaction":
                if part == "cost":
                    cost = _expr(tokens)
                elif part in model.variables:
                    cpts[part] = _expr(tokens)
                else:
                    raise InvalidModelError(f"SPUDD action {name!r}: {part!r} is not a "
                                            f"variable or 'cost'")
            missing = [v for v in model.variables if v not in cpts]
            if missing:
                raise InvalidModelError(f"SPUDD action {name!r} has no CPT for {missing}")
            actions[name] = (cpts, cost, fixed)
        elif tok == "reward":
            reward_expr = _expr(tokens)
        elif tok == "discount":
            gamma = tokens.number("discount")
        elif tok in ("tolerance", "horizon"):
            metadata[tok] = tokens.number(tok)
        else:
            raise InvalidModelError(f"SPUDD: unexpected {tok!r}; expected dd, action, reward, "
                                    "discount, tolerance or horizon")
    if not actions or reward_expr is None or gamma is None:
        raise InvalidModelError("SPUDD: a problem needs at least one action, a reward and a "
                                "discount")
    dbns, rewards = [], {}
    for name, (cpts, cost, fixed) in actions.items():
        dbns.append(ActionDBN(name, {
            v: _cpt(model, e, model.variables[v], normalise, f"action {name!r}, CPT of {v!r}")
            for v, e in cpts.items()}))
        exprs = [reward_expr] if cost is None else [reward_expr, cost]

        def r(labels: dict, cost: tuple | None = cost, fixed: float = fixed,
              name: str = name) -> float:
            c = 0.0 if cost is None else _scalar(model, cost, labels, f"cost of {name!r}")
            return _scalar(model, reward_expr, labels, "reward") - c - fixed

        rewards[name] = model.tree(exprs, r)
    start = initial if initial is not None else (lambda: _uniform(variables))
    return FactoredMDP(variables, list(actions), dbns, rewards, gamma,
                       terminal=Tree.leaf(False), initial=start, metadata=metadata,
                       tolerance=metadata.get("tolerance"))


def _uniform(variables: list[Variable]) -> list[tuple[tuple[int, ...], float]]:
    n = math.prod(len(v) for v in variables)
    if n > MAX_STATES:
        raise StateSpaceTooLargeError(f"a uniform start over {n} states is above the limit of "
                                      f"{MAX_STATES} to list; give initial=")
    return [(s, 1.0 / n) for s in itertools.product(*(range(len(v)) for v in variables))]
