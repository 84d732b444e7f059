"""``FactoredEnv``: a Gymnasium-style environment over a :class:`~fest.models.factored.FactoredMDP`.

The environment only keeps the current state and the random generator; the dynamics,
rewards and terminal states are the factored model's (``env.fmdp``), so ``env.step`` and
``env.to_mdp()`` are one model.
"""

from __future__ import annotations

import inspect
import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from itertools import accumulate
from typing import Any

import numpy as np

from fest.checks import is_real
from fest.errors import InvalidModelError, InvalidStateError, UnknownNameError
from fest.models.factored import FactoredMDP, Variable
from fest.models.mdp import MDP

__all__ = ["FactoredEnv", "check_number"]

Obs = tuple[int, ...]


def check_number(name: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    """Return the domain option ``value`` as a float in ``[low, high]``, or raise.

    Raises
    ------
    InvalidModelError
        If ``value`` is not a finite real number in ``[low, high]``; names the option.
    """
    if not is_real(value) or not math.isfinite(value) or not low <= value <= high:
        raise InvalidModelError(f"option {name}={value!r} must be a number in [{low}, {high}]")
    return float(value)


class FactoredEnv:
    """A Gymnasium-style episodic environment whose model is a factored MDP.

    Parameters
    ----------
    fmdp : FactoredMDP
    name : str
        The name ``fest.make`` knows the domain by.
    options : mapping, optional
        The options the domain was built with (kept for ``repr`` and results files).

    Attributes
    ----------
    name : str
    variables : list of Variable
    actions : list of str
    fmdp : FactoredMDP
    options : dict
    np_random : numpy.random.Generator or None
        The generator made by the last ``reset(seed=...)`` (``None`` before any reset).

    Examples
    --------
    >>> import fest
    >>> env = fest.make("taxi")
    >>> obs, info = env.reset(seed=0)
    >>> env.decode(obs)
    {'Dest': 'G', 'Pass': 'G', 'x': 1, 'y': 1}
    >>> obs, r, terminated, truncated, info = env.step(env.actions.index("north"))
    >>> env.decode(obs)["y"], r, terminated, truncated
    (2, 0.0, False, False)
    """

    def __init__(self, fmdp: FactoredMDP, name: str,
                 options: Mapping[str, Any] | None = None) -> None:
        self.fmdp = fmdp
        self.name = name
        self.options = dict(options or {})
        self.variables: list[Variable] = list(fmdp.variables)
        self.actions: list[str] = list(fmdp.actions)
        self.np_random: np.random.Generator | None = None
        self._state: Obs | None = None
        self._done = False
        self._initial_states: list[Obs] | None = None  # from fmdp.initial at the first draw
        self._initial_cum: list[float] = []
        self._n_actions = len(self.actions)

    def reset(self, seed: int | None = None,
              options: Mapping[str, Any] | None = None) -> tuple[Obs, dict]:
        """Start an episode.

        Parameters
        ----------
        seed : int, optional
            Makes a new ``np_random`` from the seed; without it the generator goes on (a
            fresh unseeded one at the first reset).
        options : {"state": obs}, optional
            Start from ``obs`` instead of drawing from :meth:`initial_distribution`.

        Returns
        -------
        obs : tuple of int
        info : dict
            Empty.

        Raises
        ------
        InvalidStateError
            If the given state is outside the domain or terminal.
        UnknownNameError
            If ``options`` has a key other than ``"state"``.
        """
        if seed is not None or self.np_random is None:
            self.np_random = np.random.default_rng(seed)
        options = dict(options or {})
        unknown = [k for k in options if k != "state"]
        if unknown:
            raise UnknownNameError(f"unknown reset option {unknown[0]!r}; expected 'state'")
        if "state" in options:
            state = self.fmdp.check_state(options["state"])
            if self.fmdp.is_terminal(state):
                raise InvalidStateError(
                    f"cannot start in the terminal state {state} ({self.fmdp.describe(state)})")
        else:
            state = self.draw_start(self.np_random)
        self._state = state
        self._done = False
        return state, {}

    def step(self, action: int) -> tuple[Obs, float, bool, bool, dict]:
        """Take ``action`` in the current state.

        Returns
        -------
        obs, reward, terminated, truncated, info
            ``truncated`` is always False (step limits belong to the agent); ``info`` is
            empty.

        Raises
        ------
        InvalidActionError
            If ``action`` is not an index into ``actions``.
        InvalidStateError
            Before ``reset`` or after the episode ended in a terminal state.
        """
        state = self._state
        if state is None or self._done:
            raise InvalidStateError(
                "no current state: call reset() first" if state is None else
                f"the episode ended in the terminal state {self.fmdp.describe(state)}: "
                "call reset()")
        if action.__class__ is not int or not 0 <= action < self._n_actions:
            action = self.fmdp.check_action(action)
        nxt, reward, done = self.advance(state, action, self.np_random)
        self._state = nxt
        self._done = done
        return nxt, reward, done, False, {}

    def draw_start(self, rng: np.random.Generator) -> Obs:
        """One start state drawn from ``fmdp.initial`` (no random number when there is one)."""
        if self._initial_states is None:
            initial = self.fmdp.initial
            self._initial_states = [s for s, _ in initial]
            self._initial_cum = list(accumulate(p for _, p in initial))
            self._initial_cum[-1] = 1.0
        if len(self._initial_states) == 1:
            return self._initial_states[0]
        return self._initial_states[bisect_right(self._initial_cum, rng.random())]

    def advance(self, state: Obs, action: int,
                rng: np.random.Generator) -> tuple[Obs, float, bool]:
        """(next state, reward, terminated) of a checked state and action, by the model's trees.

        The step of :meth:`step` without its checks and bookkeeping: a wrapper domain (such
        as distractors) calls it on its base domain.
        """
        fmdp = self.fmdp
        nxt = fmdp.sample(state, action, rng, check=False)
        return nxt, fmdp.reward(state, action, nxt, check=False), fmdp.is_terminal(nxt)

    @property
    def state(self) -> Obs | None:
        """The current state (None before reset)."""
        return self._state

    def is_terminal(self, obs: Sequence[int]) -> bool:
        """True if ``obs`` is a terminal state (checked first)."""
        return self.fmdp.is_terminal(self.fmdp.check_state(obs))

    def valid_states(self) -> list[Obs]:
        """Valid states in ravel order: the state order of :meth:`to_mdp`."""
        return list(self.fmdp.valid_states())

    def initial_distribution(self) -> list[tuple[Obs, float]]:
        """``[(obs, probability), ...]`` of the start states of ``reset()``."""
        return list(self.fmdp.initial)

    def to_mdp(self, **limits: int) -> MDP:
        """The enumerated model (see :meth:`fest.models.factored.FactoredMDP.to_mdp`)."""
        return self.fmdp.to_mdp(**limits)

    def state_index(self, obs: Sequence[int]) -> int:
        """Index of ``obs`` among :meth:`valid_states`."""
        return self.fmdp.state_index(obs)

    def decode(self, obs: Sequence[int]) -> dict[str, Any]:
        """``{variable name: label}`` of a valid state."""
        obs = self.fmdp.check_state(obs)
        return {v.name: v.values[i] for v, i in zip(self.variables, obs, strict=True)}

    def encode(self, labels: Mapping[str, Any]) -> Obs:
        """The observation of ``{variable name: label}`` (every variable, valid state).

        Raises
        ------
        InvalidStateError
            If a variable is missing or unknown, a label is not in its domain, or the
            combination is not valid.
        """
        names = [v.name for v in self.variables]
        extra = [k for k in labels if k not in names]
        missing = [n for n in names if n not in labels]
        if extra or missing:
            raise InvalidStateError(f"state {dict(labels)!r} must name exactly the variables "
                                    f"{names} (missing {missing}, unknown {extra})")
        return self.fmdp.check_state(tuple(v.index(labels[v.name]) for v in self.variables))

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return f"fest.make({self.name!r}{', ' if opts else ''}{opts})"


def build(cls: type[FactoredEnv], name: str, options: Mapping[str, Any]) -> FactoredEnv:
    """``cls(**options)`` after checking that every option is a parameter of ``cls``.

    Raises
    ------
    UnknownNameError
        If an option is not one of the domain's (the message lists them).
    """
    allowed = list(inspect.signature(cls).parameters)
    for key in options:
        if key not in allowed:
            raise UnknownNameError(
                f"unknown option {key!r} of domain {name!r}; expected one of {allowed}")
    return cls(**options)
