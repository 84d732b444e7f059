"""What every subcommand shares: argument types that turn bad values into usage errors.

A subcommand module gives ``add_arguments(parser)`` and ``main(args) -> int``; bad usage
found after parsing raises :class:`fest.errors.UsageError` (exit 2, one line).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["count"]


def count(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum``; anything else is a usage error (exit 2).

    Examples
    --------
    >>> count(1)("3")
    3
    >>> count(1)("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be an integer >= 1, got '0'
    """
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}")
        return value
    return parse
