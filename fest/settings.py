"""Learning settings: one frozen, validated dataclass with the Table 4.1 defaults."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fest.checks import check_int, is_real
from fest.errors import InvalidSettingsError

__all__ = ["DECAY_SCHEDULES", "READINGS", "Settings", "check_settings"]

#: When psi/xi are decayed: once per tree update, as Alg. 5 reads ("episode"), or after every
#: added probable history ("history"); see docs/ambiguities.md#decay-frequency.
DECAY_SCHEDULES = ("episode", "history")


@dataclass(frozen=True)
class Settings:
    """Parameters of the learners and of the sequence trees (thesis Table 4.1).

    Parameters
    ----------
    alpha : float
        Learning rate in (0, 1] of Q-learning (Alg. 3) and of the stored returns R
        of EST / Factored-EST (Alg. 12 line 12).
    gamma : float
        Discount factor in [0, 1].
    lambda_ : float
        Trace decay of Watkins Q(lambda) in [0, 1]; 0 gives one-step Q-learning (Alg. 3).
    epsilon : float
        Exploration rate of (factored) epsilon-greedy in [0, 1].
    psi_decay, xi_decay : float
        Multipliers in (0, 1] applied to edge (psi) and state (xi) eligibilities at each
        decay; 1 means no forgetting.
    psi_threshold, xi_threshold : float
        Eligibilities below these (>= 0) are pruned.
    decay_every : {"episode", "history"}
        "episode": decay once per tree update, as Alg. 5 is written; "history": decay
        after each added probable history (docs/ambiguities.md#decay-frequency).
    max_steps : int
        Steps after which an episode is truncated (>= 1). A truncated episode is
        reported and not added to the tree.

    Raises
    ------
    InvalidSettingsError
        If a value is outside its range; the message names the field.

    Examples
    --------
    >>> s = Settings()
    >>> s.alpha, s.gamma, s.lambda_
    (0.01, 0.9, 0.9)
    >>> s.replace(epsilon=0.2).epsilon
    0.2
    >>> Settings(gamma=1.5)
    Traceback (most recent call last):
    ...
    fest.errors.InvalidSettingsError: gamma must be in [0, 1], got 1.5
    """

    alpha: float = 0.01
    gamma: float = 0.9
    lambda_: float = 0.9
    epsilon: float = 0.1
    psi_decay: float = 0.95
    xi_decay: float = 0.99
    psi_threshold: float = 0.01
    xi_threshold: float = 0.01
    decay_every: str = "episode"
    max_steps: int = 10_000

    def __post_init__(self) -> None:
        for name in ("alpha", "gamma", "lambda_", "epsilon", "psi_decay", "xi_decay",
                     "psi_threshold", "xi_threshold"):
            value = getattr(self, name)
            if not is_real(value) or math.isnan(value):
                raise InvalidSettingsError(f"{name} must be a number, got {value!r}")
            if isinstance(value, np.generic):  # a Python number keeps to_dict JSON-ready
                object.__setattr__(self, name, value.item())
        _check_range("alpha", self.alpha, 0.0, 1.0, low_open=True)
        _check_range("gamma", self.gamma, 0.0, 1.0)
        _check_range("lambda_", self.lambda_, 0.0, 1.0)
        _check_range("epsilon", self.epsilon, 0.0, 1.0)
        _check_range("psi_decay", self.psi_decay, 0.0, 1.0, low_open=True)
        _check_range("xi_decay", self.xi_decay, 0.0, 1.0, low_open=True)
        _check_range("psi_threshold", self.psi_threshold, 0.0, math.inf)
        _check_range("xi_threshold", self.xi_threshold, 0.0, math.inf)
        if self.decay_every not in DECAY_SCHEDULES:
            raise InvalidSettingsError(
                f"decay_every must be one of {DECAY_SCHEDULES}, got {self.decay_every!r}")
        object.__setattr__(self, "max_steps", check_int("max_steps", self.max_steps, minimum=1))

    def replace(self, **changes: Any) -> Settings:
        """Return a copy with ``changes`` applied (validated again).

        Raises
        ------
        InvalidSettingsError
            If a name is not a field or a value is out of range.
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise InvalidSettingsError(
                f"unknown setting(s) {unknown}; expected some of {sorted(names)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a plain dict (for results files and JSON)."""
        return dataclasses.asdict(self)


def check_settings(value: object) -> Settings:
    """``value`` if it is a :class:`Settings`, else InvalidSettingsError (the public entry check).

    Examples
    --------
    >>> check_settings(Settings()).gamma
    0.9
    >>> check_settings({"gamma": 0.9})
    Traceback (most recent call last):
    ...
    fest.errors.InvalidSettingsError: settings must be a fest.Settings, got {'gamma': 0.9}
    """
    if not isinstance(value, Settings):
        raise InvalidSettingsError(f"settings must be a fest.Settings, got {value!r}")
    return value


def _check_range(name: str, value: float, low: float, high: float, low_open: bool = False) -> None:
    below = value <= low if low_open else value < low
    if below or value > high:
        bracket = "(" if low_open else "["
        raise InvalidSettingsError(f"{name} must be in {bracket}{low:g}, {high:g}], got {value!r}")


#: The two readings of Table 4.1 that the reproduction runs side by side:
#: "literal" is Table 4.1 as printed with Alg. 5's once-per-episode decay; "working" is one-step
#: Q-learning (Alg. 3, lambda 0) with decay after every added probable history, the reading under
#: which the thesis' size curves (pruning from about episode 5) appear. With lambda 0.9 the zero
#: value of a move into a wall outlives the penalties that traces spread over the other moves, and
#: taxi episodes mostly hit max_steps (see docs/ambiguities.md#readings).
READINGS: dict[str, Settings] = {
    "literal": Settings(),
    "working": Settings(lambda_=0.0, decay_every="history"),
}
