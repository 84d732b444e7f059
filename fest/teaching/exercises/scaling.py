"""Exercise checks of the scaling and build-your-own-domain notebooks (10 and 11).

Power laws on log-log axes and the size of a flat EST's tuples (10); the optimal value of a
new domain and the parents in its DBNs (11).
"""

from __future__ import annotations

import numpy as np

from fest.checks import is_int, is_real
from fest.models.dp import value_iteration
from fest.teaching.exercises.base import Verdict, as_float, not_whole

__all__ = ["check_continuation_units", "check_loglog_slope", "check_optimal_start_value",
           "check_parents"]


def check_loglog_slope(x: object, y: object, answer: object) -> Verdict:
    """Exercise: the slope of the least-squares line through ``(log x, log y)`` (notebook 10).

    A power law ``y = c x**b`` is a straight line of slope ``b`` on log-log axes; the
    reference is ``numpy.polyfit(log x, log y, 1)`` (any base of logarithm gives the same
    slope).

    Examples
    --------
    >>> check_loglog_slope([1, 10, 100], [3, 30, 300], 1.0)
    [correct] log-log slope: 1 (y grows like x^1.00)
    >>> check_loglog_slope([1, 10, 100], [3, 30, 300], 3.0).hint
    'that is the slope on linear axes: fit the logarithms of x and y'
    """
    name = "log-log slope"
    try:
        xs = np.asarray(x, dtype=float).ravel()
        ys = np.asarray(y, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, "x and y must be sequences of numbers")
    if xs.size != ys.size or xs.size < 2 or np.unique(xs).size < 2:
        return Verdict(name, False, f"need x and y of equal length with at least two different "
                       f"x, got {xs.size} x and {ys.size} y values")
    if min(xs.min(), ys.min()) <= 0:
        return Verdict(name, False, "logarithms need positive x and y: leave out k = 0 (and "
                       "any zero)")
    if not is_real(answer):
        return Verdict(name, False, f"expected a number, got {answer!r}")
    got = float(answer)
    slope = float(np.polyfit(np.log(xs), np.log(ys), 1)[0])
    if np.isclose(got, slope, rtol=1e-6, atol=1e-9):
        return Verdict(name, True, f"{got:.3g} (y grows like x^{slope:.2f})")
    hint = "fit a line to (log x, log y) with numpy.polyfit(..., 1); the slope is its first " \
        "coefficient"
    ends = float(np.log(ys[-1] / ys[0]) / np.log(xs[-1] / xs[0]))
    if np.isclose(got, float(np.polyfit(xs, ys, 1)[0]), rtol=1e-6):
        hint = "that is the slope on linear axes: fit the logarithms of x and y"
    elif slope != 0 and np.isclose(got, 1 / slope, rtol=1e-6):
        hint = "x and y are swapped: y is the fitted function of x"
    elif np.isclose(got, ends, rtol=1e-6):
        hint = "that is the slope between the two end points: fit all the points by least " \
            "squares"
    return Verdict(name, False, f"{got:.4g} is not the fitted slope", hint)


def check_continuation_units(env, answer: object) -> Verdict:
    """Exercise: the units of one continuation tuple ``<s, xi, R>`` of the flat EST in ``env``.

    docs/internals.md#size-units: a tuple costs k + 2 units, k the number of state variables
    (the whole state, distractors included, then xi and R).

    Examples
    --------
    >>> import fest
    >>> check_continuation_units(fest.make("distractors", base="taxi", k=3), 9)
    [correct] continuation units: 9 = 7 state values + xi + R
    """
    name = "continuation units"
    n = len(env.variables)
    if not is_int(answer):
        return not_whole(name, answer)
    if answer == n + 2:
        return Verdict(name, True, f"{answer} = {n} state values + xi + R")
    hint = "a tuple stores the whole state, one unit per variable, then xi and R"
    base = getattr(env, "base_env", None)
    if answer == n:
        hint = "a tuple also stores its eligibility xi and its return R"
    elif base is not None and answer == len(base.variables) + 2:
        hint = "the distractors are part of the state: the flat EST stores every one of them"
    elif base is not None and answer == n - len(base.variables) + 2:
        hint = "the base variables (taxi's Dest, Pass, x, y) are stored too"
    return Verdict(name, False, f"{answer} is not the size of one tuple", hint)


def check_optimal_start_value(env, answer: object) -> Verdict:
    """Exercise: the optimal expected return from the start of a (small) domain.

    The reference is value iteration (Alg. 2) on ``env.to_mdp()``, averaged over
    ``env.initial_distribution()``.

    Examples
    --------
    >>> import fest
    >>> from fest.models.dp import value_iteration
    >>> env = fest.make("example")
    >>> V = value_iteration(env.to_mdp()).values
    >>> check_optimal_start_value(env, V[env.state_index(env.reset(seed=0)[0])])
    [correct] optimal start value: 0.9536
    """
    name = "optimal start value"
    V = value_iteration(env.to_mdp(), theta=1e-10).values
    expected = float(sum(p * V[env.state_index(obs)] for obs, p in env.initial_distribution()))
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-4:
        return Verdict(name, True, f"{expected:.4f}")
    return Verdict(name, False, f"got {value:.4f}, not V* of the start",
                   "solve env.to_mdp() with fest.models.dp.value_iteration and read V at the start "
                   "state (weight by env.initial_distribution() if the start is random)")


def check_parents(fmdp, action: str, variable: str, answer: object) -> Verdict:
    """Exercise: the parents of ``variable`` in the DBN of ``action`` (the variables its CPT tests).

    Examples
    --------
    >>> import fest
    >>> coffee = fest.make("coffee").fmdp
    >>> check_parents(coffee, "DeliverCoffee", "HOC", {"HOC", "HRC", "L"})
    [correct] DBN parents: HOC' depends on ['HOC', 'HRC', 'L'] under DeliverCoffee
    """
    name = "DBN parents"
    expected = set(fmdp.dbns[fmdp.actions.index(action)].parents(variable))
    try:
        given = {str(v) for v in answer}  # type: ignore[union-attr]
    except TypeError:
        return Verdict(name, False, f"expected a set of variable names, got {answer!r}")
    if given == expected:
        return Verdict(name, True, f"{variable}' depends on {sorted(expected)} under {action}")
    hint = ("a variable without a CPT persists: its only parent is itself"
            if variable not in fmdp.dbns[fmdp.actions.index(action)].cpts
            else "list every variable tested anywhere in the CPT tree of this variable")
    return Verdict(name, False, f"{sorted(given)} is not the parent set", hint)
