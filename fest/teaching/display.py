"""Small helpers for showing library code and tables in notebooks."""

from __future__ import annotations

import inspect
from collections.abc import Callable

__all__ = ["source"]


def source(obj: Callable | type, docstring: bool = False) -> str:
    """The source of a fest function or class, optionally without its docstring.

    Notebooks print this instead of redefining an algorithm, so what a reader sees is
    exactly what runs.

    Examples
    --------
    >>> from fest.models.dp import greedy_policy
    >>> print(source(greedy_policy).splitlines()[0])
    def greedy_policy(mdp: MDP, V: np.ndarray) -> np.ndarray:
    """
    text = inspect.getsource(obj)
    doc = inspect.getdoc(obj)
    if docstring or not doc:
        return text
    lines = text.splitlines(keepends=True)
    out, skipping, done = [], False, False
    for line in lines:
        stripped = line.strip()
        if not done and not skipping and stripped.startswith(('"""', "'''")):
            quote = stripped[:3]
            if stripped.count(quote) >= 2 and len(stripped) > 3:
                done = True  # one-line docstring
                continue
            skipping = True
            continue
        if skipping:
            if stripped.endswith(('"""', "'''")):
                skipping, done = False, True
            continue
        out.append(line)
    return "".join(out)
