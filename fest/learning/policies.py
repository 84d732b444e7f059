"""Action selection: greedy, epsilon-greedy, Boltzmann (Eq. 2.6), factored epsilon-greedy (Alg. 14).

Every function takes the action values of one state and a ``numpy.random.Generator``; ties
between maximal values are broken uniformly at random (Alg. 14 line 18).

The public functions check their input; the learning loop calls :func:`choose`, the unchecked
form of :func:`factored_epsilon_greedy`, per step with values it keeps valid itself (its
epsilon is a validated Settings field, its Q rows finite vectors), since the checks were
about half of a Q-learning step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fest.checks import check_real, is_real
from fest.errors import InvalidSettingsError

__all__ = [
    "Choice",
    "boltzmann",
    "boltzmann_probabilities",
    "choose",
    "epsilon_greedy",
    "factored_epsilon_greedy",
    "greedy",
]


class _Structure(Protocol):
    def actions_at(self, state: tuple[int, ...]) -> list[tuple[int, float]]: ...


def _values(q_values: np.ndarray) -> np.ndarray:
    q = np.asarray(q_values, dtype=float)
    if q.ndim != 1 or q.size == 0:
        raise InvalidSettingsError(
            f"action values must be a non-empty 1-d array, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidSettingsError(f"action values must be finite, got {q.tolist()}")
    return q


def greedy(q_values: np.ndarray, rng: np.random.Generator) -> int:
    """An action of maximal value; ties uniformly at random.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> sorted({greedy(np.array([1.0, 3.0, 3.0]), rng) for _ in range(50)})
    [1, 2]
    """
    return _greedy(_values(q_values).tolist(), rng)


def _greedy(values: list[float], rng: np.random.Generator) -> int:
    """:func:`greedy` for finite values given as a list, unchecked.

    Python's max on a short list is several times faster than numpy's; the tie draw
    ``best[rng.integers(len(best))]`` takes the same numbers as ``rng.choice(best)``.
    """
    top = max(values)
    best = [i for i, v in enumerate(values) if v == top]
    return best[0] if len(best) == 1 else best[int(rng.integers(len(best)))]


def epsilon_greedy(q_values: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """Epsilon-greedy (Sec. 2.2): with probability epsilon a uniform action, else greedy.

    Parameters
    ----------
    q_values : ndarray, shape (A,)
        Q(s, a) for every action of the current state.
    epsilon : float
        Exploration probability in [0, 1].
    rng : numpy.random.Generator

    Returns
    -------
    int
        The chosen action.

    Raises
    ------
    InvalidSettingsError
        If ``epsilon`` is outside [0, 1] or the values are not a finite non-empty vector.

    Examples
    --------
    >>> epsilon_greedy(np.array([0.0, 2.0, 1.0]), 0.0, np.random.default_rng(1))
    1
    """
    check_real("epsilon", epsilon, low=0.0, high=1.0)
    q = _values(q_values)
    if rng.random() < epsilon:
        return int(rng.integers(q.size))
    return _greedy(q.tolist(), rng)


def boltzmann_probabilities(q_values: np.ndarray, temperature: float) -> np.ndarray:
    """Eq. 2.6: ``p(a) = exp(Q(s,a)/tau) / sum_b exp(Q(s,b)/tau)``.

    Computed with the maximum subtracted first (same value, no overflow). Equal values get
    equal probabilities, so ties are uniform.

    Parameters
    ----------
    q_values : ndarray, shape (A,)
    temperature : float
        tau > 0: large tau gives near-uniform choices, small tau near-greedy ones.

    Returns
    -------
    ndarray, shape (A,)

    Raises
    ------
    InvalidSettingsError
        If ``temperature`` is not a positive finite number.

    Examples
    --------
    >>> boltzmann_probabilities(np.array([0.0, np.log(3.0)]), 1.0).round(6).tolist()
    [0.25, 0.75]
    """
    if not is_real(temperature) or not math.isfinite(temperature) or temperature <= 0:
        raise InvalidSettingsError(f"temperature must be a number > 0, got {temperature!r}")
    q = _values(q_values)
    z = np.exp((q - q.max()) / temperature)
    return z / z.sum()


def boltzmann(q_values: np.ndarray, temperature: float, rng: np.random.Generator) -> int:
    """Boltzmann (softmax) selection: draw an action with the probabilities of Eq. 2.6.

    Examples
    --------
    >>> boltzmann(np.array([0.0, 100.0]), 1.0, np.random.default_rng(0))
    1
    """
    p = boltzmann_probabilities(q_values, temperature)
    return int(rng.choice(p.size, p=p))


@dataclass(frozen=True)
class Choice:
    """The outcome of :func:`factored_epsilon_greedy`.

    Attributes
    ----------
    action : int
        The primitive action to take now (for a meta-action: the first action of its
        sequence, the root edge's action).
    meta : bool
        True when the meta-action a_M was chosen (the structure becomes active).
    value : float
        The value the choice was compared by: Q(s, a), or the stored R of a_M.
    """

    action: int
    meta: bool
    value: float


def factored_epsilon_greedy(state: tuple[int, ...], structure: _Structure | None,
                            q_values: np.ndarray, epsilon: float, rng: np.random.Generator,
                            *, check: bool = True) -> Choice:
    """FACTORED-epsilon-GREEDY (Alg. 14), used for EST and Factored-EST alike (Sec. 4.1).

    The candidates are the |A| primitive actions, valued Q(s, a), plus the meta-action a_M
    when ``structure.actions_at(state)`` is not empty: the root choice with the largest
    stored R among those whose continuation contains ``state`` (lines 6-12), valued by that
    R, not by a learned Q (docs/ambiguities.md#meta-actions). With probability epsilon a
    candidate is drawn uniformly from the |A| + 1 (line 16); otherwise one of maximal
    value, ties uniformly (line 18). a_M stays a distinct candidate even when its action is
    also the greedy primitive, so it doubles that action's weight in the random branch and
    in ties.

    Parameters
    ----------
    state : tuple of int
    structure : ExtendedSequenceTree, FactoredEST or None
        Anything with ``actions_at(state) -> [(action, R), ...]`` sorted by R descending;
        None for plain epsilon-greedy over the primitives.
    q_values : ndarray, shape (A,)
        Q(s, a) of the current state.
    epsilon : float
        In [0, 1].
    rng : numpy.random.Generator
    check : bool
        False when the caller guarantees ``epsilon`` in [0, 1] and ``q_values`` a finite
        non-empty 1-d array (the learning loop, per step: a Settings field and its Q rows).

    Returns
    -------
    Choice
        ``meta`` says whether a_M was chosen. Among root choices of equal largest R the
        first listed by ``actions_at`` (the lowest action) is a_M.

    Raises
    ------
    InvalidSettingsError
        If ``epsilon`` is outside [0, 1] or the values are malformed (unless ``check=False``).

    Examples
    --------
    >>> class OneSequence:
    ...     def actions_at(self, state):
    ...         return [(2, 5.0)]
    >>> factored_epsilon_greedy((0,), OneSequence(), np.zeros(3), 0.0, np.random.default_rng(0))
    Choice(action=2, meta=True, value=5.0)
    >>> factored_epsilon_greedy((0,), None, np.array([0.0, 1.0]), 0.0, np.random.default_rng(0))
    Choice(action=1, meta=False, value=1.0)
    """
    if check:
        check_real("epsilon", epsilon, low=0.0, high=1.0)
        q_values = _values(q_values)
    return Choice(*choose(state, structure, q_values.tolist(), epsilon, rng))


def choose(state: tuple[int, ...], structure: _Structure | None, values: list[float],
           epsilon: float, rng: np.random.Generator) -> tuple[int, bool, float]:
    """:func:`factored_epsilon_greedy` unchecked, as ``(action, meta, value)``.

    The learning loop's form, per step: ``values`` (a list, appended to) holds Q(s, .) as
    Python floats, ``epsilon`` is in [0, 1], and no :class:`Choice` is made.
    """
    n_actions = len(values)
    choices = structure.actions_at(state) if structure is not None else []
    if choices:
        meta_action, meta_value = choices[0]
        values.append(meta_value)  # candidate index |A| is a_M
    if rng.random() < epsilon:
        k = int(rng.integers(len(values)))
    else:
        k = _greedy(values, rng)
    if k == n_actions:
        return int(meta_action), True, float(meta_value)
    return k, False, float(values[k])
