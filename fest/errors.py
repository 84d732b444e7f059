"""Typed exceptions of fest.

Every error a user can cause by bad input is one of these. They subclass the
built-in ``ValueError`` or ``KeyError``, so ``except ValueError`` keeps working,
and their messages name the bad value and what was expected.
"""

from __future__ import annotations

__all__ = [
    "FestError",
    "InvalidActionError",
    "InvalidEnvError",
    "InvalidHistoryError",
    "InvalidMDPError",
    "InvalidModelError",
    "InvalidNotebookError",
    "InvalidSettingsError",
    "InvalidStateError",
    "ResultsError",
    "StateSpaceTooLargeError",
    "UnknownNameError",
    "UsageError",
]


class FestError(Exception):
    """Base class of every fest error."""


class InvalidMDPError(FestError, ValueError):
    """A tabular MDP is malformed (shapes, probabilities, gamma, terminal states)."""


class InvalidStateError(FestError, ValueError):
    """A state is not in the domain (wrong length or a value outside a variable's domain)."""


class InvalidActionError(FestError, ValueError):
    """An action index or name is not one of the domain's actions."""


class InvalidSettingsError(FestError, ValueError):
    """A learning setting is outside its allowed range."""


class InvalidHistoryError(FestError, ValueError):
    """A history of events is malformed (lengths, states, empty)."""


class InvalidModelError(FestError, ValueError):
    """A factored model (variables, trees, DBNs) is malformed."""


class InvalidEnvError(InvalidModelError):
    """An environment breaks the contract fest's learners rely on (found by ``check_env``)."""


class StateSpaceTooLargeError(FestError, ValueError):
    """A state space is too large to enumerate into a tabular MDP."""


class InvalidNotebookError(FestError, ValueError):
    """A notebook's exercise markers are unbalanced, nested, misspelt or outside code cells."""


class ResultsError(FestError, ValueError):
    """A results file is corrupt or was written under other settings."""


class UsageError(FestError, ValueError):
    """A command was used wrongly (a bad path, kind or value found once its arguments are parsed).

    The command line prints its message in one line and exits with 2, as for a bad option.
    """


class UnknownNameError(FestError, KeyError):
    """An unknown name was asked for (domain, method, variable, ...).

    ``KeyError`` quotes its argument when printed; this subclass prints the
    message as written.
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""
