"""``check_env``: does an environment keep the contract that fest's learners rely on?

Gymnasium checks its environments with ``gymnasium.utils.env_checker.check_env``; this is
the same idea for fest's own contract (the interface of
:class:`~fest.domains.base.FactoredEnv`): observations are tuples of value indices, one
per variable; ``reset(seed)`` alone decides the randomness; ``reset(options={"state": s})``
refuses states outside the domain; ``step`` returns ``(obs, float, bool, bool, dict)``;
``decode`` and ``encode`` are inverse; and the enumerated ``to_mdp()`` is the model that
``step`` samples. A new domain (your own, or one made by
:func:`~fest.domains.gym.from_gymnasium`) should pass it before a learner meets it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np

from fest.checks import check_int, is_int
from fest.domains.base import FactoredEnv
from fest.errors import (
    InvalidActionError,
    InvalidEnvError,
    InvalidStateError,
    StateSpaceTooLargeError,
)
from fest.models.factored import Variable
from fest.models.mdp import MDP

__all__ = ["check_env"]

Obs = tuple[int, ...]


def check_env(env: FactoredEnv, seed: int = 0, steps: int = 200, samples: int = 50) -> None:
    """Check that ``env`` keeps fest's environment contract; raise naming the first breach.

    In order:

    1. ``env.variables`` is a non-empty list of :class:`~fest.models.factored.Variable`
       with distinct names, ``env.actions`` a non-empty list of distinct str.
    2. ``reset(seed=seed)`` returns ``(obs, dict)`` and ``step`` returns ``(obs, reward,
       terminated, truncated, info)`` with a finite float reward, bools and a dict, over
       ``steps`` random actions (a reset after each terminal state). Every obs is a tuple
       of ints, one per variable, each in ``range(len(variable))``.
    3. The same seed and actions give the same trajectory (the randomness is the seeded
       generator's); an action outside ``range(len(env.actions))`` raises
       InvalidActionError.
    4. For the states met: ``decode`` names every variable, in order, with a label of its
       domain, ``encode(decode(s)) == s``, and ``reset(options={"state": s})`` starts in
       ``s``; a value outside its variable's range, a wrong length and a terminal state
       met are refused with InvalidStateError.
    5. When ``to_mdp()`` enumerates the space (it may refuse with
       StateSpaceTooLargeError: then this part is skipped): its states are
       ``valid_states()``, in ravel order and numbered by ``state_index``, each passing 4;
       the start distribution is over non-terminal states with positive probabilities
       summing to 1; and from ``samples`` non-terminal states, every action's ``step``
       reaches a state of positive probability with reward ``R[a, s, s']`` and
       ``terminated == terminal[s']``.

    The environment is left in an arbitrary state: reset it before use.

    Parameters
    ----------
    env : FactoredEnv
    seed : int
        Seeds the environment and the random actions.
    steps : int
        Length of each random walk (>= 1).
    samples : int
        Non-terminal states whose steps are compared with ``to_mdp()`` (>= 1).

    Raises
    ------
    InvalidEnvError
        On the first breach; the message names the environment, the call and the value.
    InvalidSettingsError
        If ``seed``, ``steps`` or ``samples`` is not an integer in range.

    Examples
    --------
    >>> import fest
    >>> check_env(fest.make("taxi"))
    >>> class Lying(type(fest.make("example"))):
    ...     def step(self, action):
    ...         obs, reward, terminated, truncated, info = super().step(action)
    ...         return obs, str(reward), terminated, truncated, info
    >>> check_env(Lying())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fest.errors.InvalidEnvError: fest.make(...): step(...) returned reward '0.0'; expected a ...
    """
    check_int("seed", seed, minimum=0)
    check_int("steps", steps, minimum=1)
    check_int("samples", samples, minimum=1)
    _Checker(env).run(seed, steps, samples)


class _Checker:
    """The checks of :func:`check_env` on one environment; ``fail`` names it in the message."""

    def __init__(self, env: FactoredEnv) -> None:
        self.env = env

    def fail(self, what: str) -> NoReturn:
        raise InvalidEnvError(f"{self.env!r}: {what}")

    def run(self, seed: int, steps: int, samples: int) -> None:
        self.check_spaces()
        walk = self.walk(seed, steps)
        if self.walk(seed, steps) != walk:
            self.fail(f"reset(seed={seed}) and the same actions gave two different "
                      "trajectories: draw randomness only from the generator reset seeds")
        self.env.reset(seed=seed)
        n = len(self.env.actions)
        self.expect(InvalidActionError, lambda: self.env.step(n), f"step({n})")
        met = {obs: terminated for obs, _, terminated in walk}
        for s, terminal in met.items():
            self.check_state(s, terminal)
        try:
            mdp = self.env.to_mdp()
        except StateSpaceTooLargeError:
            return  # not enumerable: the model part does not apply
        self.check_model(mdp, np.random.default_rng(seed), samples)

    def check_spaces(self) -> None:
        variables, actions = self.env.variables, self.env.actions
        if not isinstance(variables, list) or not variables \
                or not all(isinstance(v, Variable) for v in variables):
            self.fail(f"variables {variables!r} must be a non-empty list of Variable")
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            self.fail(f"variable names {names} repeat")
        if not isinstance(actions, list) or not actions \
                or not all(isinstance(a, str) for a in actions) \
                or len(set(actions)) != len(actions):
            self.fail(f"actions {actions!r} must be a non-empty list of distinct str")

    def walk(self, seed: int, steps: int) -> list[tuple[Obs, float, bool]]:
        """(obs, reward, terminated) of ``steps`` random actions from ``reset(seed=seed)``."""
        env, agent = self.env, np.random.default_rng(seed)
        obs = self.check_reset(env.reset(seed=seed), f"reset(seed={seed})")
        out = [(obs, 0.0, False)]
        for _ in range(steps):
            a = int(agent.integers(len(env.actions)))
            obs, reward, terminated = self.check_step(env.step(a), f"step({a})")
            out.append((obs, reward, terminated))
            if terminated:
                out.append((self.check_reset(env.reset(), "reset()"), 0.0, False))
        return out

    def check_obs(self, obs: Any, where: str) -> Obs:
        variables = self.env.variables
        if not isinstance(obs, tuple):
            self.fail(f"{where} returned obs {obs!r} of type {type(obs).__name__}; expected a "
                      "tuple of ints")
        if len(obs) != len(variables):
            self.fail(f"{where} returned obs {obs!r} with {len(obs)} entries; expected "
                      f"{len(variables)}, one per variable {[v.name for v in variables]}")
        for var, value in zip(variables, obs, strict=True):
            if not is_int(value):
                self.fail(f"{where} returned obs {obs!r}: {var.name} = {value!r} is not an int")
            if not 0 <= value < len(var):
                self.fail(f"{where} returned obs {obs!r}: {var.name} = {value} is outside "
                          f"0..{len(var) - 1}")
        return obs

    def check_reset(self, out: Any, where: str) -> Obs:
        if not isinstance(out, tuple) or len(out) != 2 or not isinstance(out[1], dict):
            self.fail(f"{where} returned {out!r}; expected (obs, info dict)")
        return self.check_obs(out[0], where)

    def check_step(self, out: Any, where: str) -> tuple[Obs, float, bool]:
        if not isinstance(out, tuple) or len(out) != 5:
            self.fail(f"{where} returned {out!r}; expected (obs, reward, terminated, "
                      "truncated, info)")
        obs, reward, terminated, truncated, info = out
        self.check_obs(obs, where)
        if not isinstance(reward, float) or not math.isfinite(reward):
            self.fail(f"{where} returned reward {reward!r}; expected a finite float")
        for name, flag in (("terminated", terminated), ("truncated", truncated)):
            if not isinstance(flag, bool):
                self.fail(f"{where} returned {name} = {flag!r}; expected a bool")
        if not isinstance(info, dict):
            self.fail(f"{where} returned info {info!r}; expected a dict")
        return obs, reward, terminated

    def reset_at(self, s: Obs) -> Obs:
        return self.check_reset(self.env.reset(options={"state": s}),
                                f"reset(options={{'state': {s}}})")

    def expect(self, error: type[Exception], call: Callable[[], Any], what: str) -> None:
        try:
            call()
        except error:
            return
        except Exception as exc:  # any other exception is a breach to report, not a crash
            self.fail(f"{what} raised {type(exc).__name__}: {exc}; expected {error.__name__}")
        self.fail(f"{what} raised nothing; expected {error.__name__}")

    def check_state(self, s: Obs, terminal: bool) -> None:
        """Point 4 of :func:`check_env` for a state ``s`` met or enumerated."""
        env, where = self.env, f"decode({s})"
        labels = env.decode(s)
        names = [v.name for v in env.variables]
        if not isinstance(labels, dict) or list(labels) != names:
            self.fail(f"{where} returned {labels!r}; expected a dict with the keys {names}")
        for var in env.variables:
            if labels[var.name] not in var.values:
                self.fail(f"{where} gave {var.name} = {labels[var.name]!r}, not one of "
                          f"{var.values!r}")
        if env.encode(labels) != s:
            self.fail(f"encode({labels!r}) returned {env.encode(labels)}; expected {s}")
        if terminal:
            self.expect(InvalidStateError, lambda: self.reset_at(s),
                        f"reset(options={{'state': {s}}}) of a terminal state")
        elif self.reset_at(s) != s:
            self.fail(f"reset(options={{'state': {s}}}) started elsewhere")
        outside = (len(env.variables[0]), *s[1:])
        self.expect(InvalidStateError, lambda: self.reset_at(outside),
                    f"reset(options={{'state': {outside}}}) ({names[0]} out of range)")
        self.expect(InvalidStateError, lambda: self.reset_at((*s, 0)),
                    f"reset(options={{'state': {(*s, 0)}}}) (one entry too many)")

    def check_model(self, mdp: MDP, rng: np.random.Generator, samples: int) -> None:
        """Point 5 of :func:`check_env`."""
        env = self.env
        states = env.valid_states()
        if (mdp.n_actions, mdp.n_states) != (len(env.actions), len(states)):
            self.fail(f"to_mdp() has {mdp.n_actions} actions and {mdp.n_states} states; "
                      f"expected {len(env.actions)} and the {len(states)} valid_states()")
        if states != sorted(states):
            self.fail("valid_states() is not in ravel (lexicographic) order")
        index = {}
        for i, s in enumerate(states):
            self.check_state(self.check_obs(s, "valid_states()"), bool(mdp.terminal[i]))
            if env.state_index(s) != i:
                self.fail(f"state_index({s}) = {env.state_index(s)}; expected {i}")
            index[s] = i
        starts = env.initial_distribution()
        if not starts or any(index.get(s) is None or mdp.terminal[index[s]] or not p > 0
                             for s, p in starts) \
                or not math.isclose(math.fsum(p for _, p in starts), 1.0, abs_tol=1e-8):
            self.fail(f"initial_distribution() {starts!r} is not a distribution over "
                      "non-terminal valid states")
        live = np.flatnonzero(~mdp.terminal)
        for i in rng.choice(live, min(samples, len(live)), replace=False).tolist():
            for a in range(len(env.actions)):
                self.reset_at(states[i])
                s2, r, terminated = self.check_step(env.step(a), f"step({a})")
                j = index.get(s2)
                where = f"step({a}) from {states[i]} reached {s2}"
                if j is None or not mdp.P[a, i, j] > 0:
                    self.fail(f"{where}, which has probability 0 in to_mdp()")
                if not math.isclose(r, mdp.R[a, i, j], rel_tol=1e-9, abs_tol=1e-12):
                    self.fail(f"{where} with reward {r}; to_mdp() says {mdp.R[a, i, j]}")
                if terminated != mdp.terminal[j]:
                    self.fail(f"{where} with terminated={terminated}; to_mdp() says "
                              f"{bool(mdp.terminal[j])}")
