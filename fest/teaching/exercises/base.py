"""What every exercise check returns, and the answer checks they share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Verdict"]


@dataclass(frozen=True)
class Verdict:
    """Outcome of one exercise check.

    Attributes
    ----------
    exercise : str
        Short name of the exercise.
    passed : bool
    message : str
        What was found.
    hint : str
        A pointer for a wrong answer ("" when passed).

    Examples
    --------
    >>> Verdict("demo", True, "3 is right")
    [correct] demo: 3 is right
    >>> bool(Verdict("demo", False, "got 2, expected 3", "count again"))
    False
    """

    exercise: str
    passed: bool
    message: str
    hint: str = ""

    def __bool__(self) -> bool:
        return self.passed

    def __repr__(self) -> str:
        head = f"[{'correct' if self.passed else 'not yet'}] {self.exercise}: {self.message}"
        return head if self.passed or not self.hint else f"{head}\n  hint: {self.hint}"


def as_float(answer: object) -> float | None:
    """``answer`` as a finite float, or None if it is not a finite number."""
    try:
        value = float(answer)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def not_whole(name: str, answer: object) -> Verdict:
    """The verdict of exercise ``name`` on an ``answer`` that should be a whole number."""
    return Verdict(name, False, f"expected a whole number, got {answer!r}")
