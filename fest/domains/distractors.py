"""A base domain plus k irrelevant binary variables: the scalable domain.

The contract is docs/internals.md#distractors; the choices are in docs/ambiguities.md#adapters.

## Description
The base domain (``taxi`` or ``room``; any other fest domain but this one works too) with
k binary variables ``d1 .. dk`` appended. They are noise: random at reset, each flipping
independently with probability ``flip`` per step, whatever the action; they never affect
the base variables, the reward or the end of an episode. A tabular learner sees 2^k
copies of every base state; a factored one can learn that they do not matter.

## Action Space
The base domain's actions.

## Observation Space
The base domain's variables first (in its order), then ``d1 .. dk`` with values ``0, 1``.
A state is valid when its base part is valid in the base domain.

## Transitions
Base variables: the base domain's DBNs (they test base variables only). Distractor ``di``:
``P(di' = 1 - di) = flip`` under every action (a CPT testing ``di`` alone). ``step`` draws
the base part from the base model, then all k flips at once with one
``rng.random(k) < flip`` (both from the environment's Generator), so stepping stays fast
for k = 128.

## Rewards
The base domain's reward trees, unchanged.

## Starting State
The base domain's start distribution for the base part; the k distractors uniform and
independent (one ``rng.integers(0, 2, k)`` after the base part is drawn).

## Episode End
When the base part is terminal.

## Enumeration
``to_mdp()`` and ``valid_states()`` enumerate |base combinations| x 2^k states and refuse
(``StateSpaceTooLargeError``, naming k and the size) above the limits of
:meth:`fest.models.factored.FactoredMDP.to_mdp` (10^6 combinations, 1 GiB of dense arrays): taxi
with k = 2 (404 states) works, k = 8 (25 856 states, 64 GB) is refused.
``initial_distribution()`` lists |base starts| x 2^k pairs and refuses above 10^6.

## Arguments
``base="taxi"``, ``k=8`` (an integer >= 0; 0 gives the base domain itself),
``flip=0.02`` (in [0, 1]), ``base_options=None`` (a dict of the base domain's own options,
passed to ``fest.make(base, **base_options)``; a dict rather than keyword pass-through, so
that a base option can never clash with ``k`` or ``flip``).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np

from fest.checks import is_int
from fest.domains.base import FactoredEnv, build, check_number
from fest.domains.coffee import CoffeeEnv
from fest.domains.example import ExampleEnv
from fest.domains.room import RoomEnv
from fest.domains.taxi import TaxiEnv, TaxiLocEnv
from fest.errors import InvalidModelError, StateSpaceTooLargeError, UnknownNameError
from fest.models.factored import MAX_BYTES, MAX_STATES, ActionDBN, FactoredMDP, Tree, Variable
from fest.models.mdp import MDP

#: The domains a distractors domain can be built on: name -> class.
BASES: dict[str, type[FactoredEnv]] = {
    "example": ExampleEnv,
    "coffee": CoffeeEnv,
    "room": RoomEnv,
    "taxi": TaxiEnv,
    "taxi-loc": TaxiLocEnv,
}

__all__ = ["DistractorsEnv", "flip_cpt"]

Obs = tuple[int, ...]


def flip_cpt(var: Variable, flip: float) -> Tree:
    """The CPT of a binary distractor: it changes value with probability ``flip``.

    Examples
    --------
    >>> d = Variable("d1", (0, 1))
    >>> dict(flip_cpt(d, 0.25).evaluate({"d1": 1}))
    {0: 0.25, 1: 0.75}
    >>> flip_cpt(d, 0.5).is_leaf  # at 0.5 the next value does not depend on the current one
    True
    """
    return Tree.from_function([var], lambda s: {1 - s[var.name]: flip, s[var.name]: 1.0 - flip})


class DistractorsEnv(FactoredEnv):
    """A base domain plus ``k`` irrelevant flipping bits (see the module docstring).

    Parameters
    ----------
    base : str
        A domain name of ``fest.DOMAINS`` other than ``"distractors"``.
    k : int
        Number of distractors, >= 0.
    flip : float
        Per-step flip probability of each distractor, in [0, 1].
    base_options : mapping, optional
        Options of the base domain.

    Attributes
    ----------
    base_env : FactoredEnv
        The base domain (its model is the base part of this one).

    Raises
    ------
    UnknownNameError
        If ``base`` is not a domain (or is ``"distractors"``), or ``base_options`` names an
        option the base domain does not have.
    InvalidModelError
        If ``k`` is not an integer >= 0, ``flip`` is not in [0, 1], or ``base_options`` is
        not a mapping.

    Examples
    --------
    >>> import fest
    >>> env = fest.make("distractors", base="taxi", k=3, flip=0.5)
    >>> [v.name for v in env.variables]
    ['Dest', 'Pass', 'x', 'y', 'd1', 'd2', 'd3']
    >>> obs, _ = env.reset(seed=0)
    >>> obs[:4] == fest.make("taxi").reset(seed=0)[0], len(obs)
    (True, 7)
    >>> fest.make("distractors", k=64).to_mdp()  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fest.errors.StateSpaceTooLargeError: distractors (base 'taxi', k=64): 500 x 2^64 = ...
    """

    def __init__(self, base: str = "taxi", k: int = 8, flip: float = 0.02,
                 base_options: Mapping[str, Any] | None = None) -> None:
        if base not in BASES:
            raise UnknownNameError(f"option base={base!r} is not a base domain; expected one of "
                                   f"{sorted(BASES)}")
        if not is_int(k) or k < 0:
            raise InvalidModelError(f"option k={k!r} must be an integer >= 0")
        f = check_number("flip", flip, 0.0, 1.0)
        if base_options is not None and not isinstance(base_options, Mapping):
            raise InvalidModelError(f"option base_options={base_options!r} must be a dict of "
                                    f"options of domain {base!r}")
        self.base_env = build(BASES[base], base, dict(base_options or {}))
        self.k, self.flip = int(k), f
        self.y_down = getattr(self.base_env, "y_down", False)  # drawings of room keep y down
        bm = self.base_env.fmdp
        self._n_base = n = len(bm.variables)
        extra = [Variable(f"d{i}", (0, 1)) for i in range(1, self.k + 1)]
        flips = {v.name: flip_cpt(v, f) for v in extra}
        dbns = [ActionDBN(dbn.action, {**dbn.cpts, **flips}) for dbn in bm.dbns]
        fmdp = FactoredMDP(
            [*bm.variables, *extra], bm.actions, dbns, dict(zip(bm.actions, bm.rewards,
                                                                strict=True)),
            bm.gamma, terminal=bm.terminal_tree,   # the base part decides
            initial=self._initial_pairs,
            valid=bm.valid_tree if bm.valid_tree is not None
            else lambda obs: bm.is_valid(obs[:n]))
        super().__init__(fmdp, "distractors", {"base": base, "k": self.k, "flip": flip,
                                               "base_options": dict(base_options or {})})

    def _size_text(self) -> str:
        return (f"distractors (base {self.base_env.name!r}, k={self.k}): "
                f"{self.base_env.fmdp.n_combinations()} x 2^{self.k} = "
                f"{self.fmdp.n_combinations()} combinations of variable values")

    def _initial_pairs(self) -> list[tuple[Obs, float]]:
        # the product of the base start distribution and the uniform distractors
        starts = self.base_env.fmdp.initial
        if len(starts) * 2 ** self.k > MAX_STATES:
            raise StateSpaceTooLargeError(
                f"{self._size_text()}; the start distribution has {len(starts)} x 2^{self.k} "
                f"states, above the limit of {MAX_STATES} to list")
        q = 0.5 ** self.k
        return [(s + bits, p * q) for s, p in starts
                for bits in itertools.product((0, 1), repeat=self.k)]

    def draw_start(self, rng: np.random.Generator) -> Obs:
        """The base domain's start state, then k uniformly random bits."""
        base = self.base_env.draw_start(rng)
        return base + tuple(rng.integers(0, 2, size=self.k).tolist())

    def advance(self, state: Obs, action: int,
                rng: np.random.Generator) -> tuple[Obs, float, bool]:
        """The base domain's step on the base part; each bit flips with probability ``flip``."""
        n = self._n_base
        nxt, reward, done = self.base_env.advance(state[:n], action, rng)
        flipped = np.flatnonzero(rng.random(self.k) < self.flip).tolist()
        if not flipped:  # the usual case at small flip: the bits are copied as they are
            return nxt + state[n:], reward, done
        bits = list(state[n:])
        for i in flipped:
            bits[i] ^= 1
        return nxt + tuple(bits), reward, done

    def to_mdp(self, max_states: int = MAX_STATES, max_bytes: int = MAX_BYTES) -> MDP:
        """The enumerated model (small k only).

        Raises
        ------
        StateSpaceTooLargeError
            If the product space is above the limits; the message names k and the size.
        """
        try:
            return self.fmdp.to_mdp(max_states=max_states, max_bytes=max_bytes)
        except StateSpaceTooLargeError as error:
            raise StateSpaceTooLargeError(f"{self._size_text()}: {error}") from None
