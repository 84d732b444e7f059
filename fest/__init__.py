"""fest: factored reinforcement learning with Extended Sequence Trees.

A small library that implements the algorithms of the thesis "Factored
Reinforcement Learning Using Extended Sequence Trees": MDPs and factored MDPs,
dynamic programming, Q-learning, Extended Sequence Trees (EST), Factored-EST,
HEXQ, the structure learners SPITI and TeXDYNA, and the thesis domains.

The package has one folder per layer of the thesis, each importing only the
layers below it: ``models`` <- ``domains`` <- ``structures`` <- ``learning`` <-
``experiments`` <- ``teaching`` <- ``commands`` (see ``docs/internals.md``).
The top-level names are imported lazily, so ``import fest`` is cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# name -> module that defines it
_LAZY = {
    "Settings": "fest.settings",
    "READINGS": "fest.settings",
    "make": "fest.domains",
    "DOMAINS": "fest.domains",
    "MDP": "fest.models.mdp",
    "value_iteration": "fest.models.dp",
    "policy_iteration": "fest.models.dp",
    "structured_value_iteration": "fest.models.sdp",
    "structured_policy_iteration": "fest.models.sdp",
    "TreeSolution": "fest.models.sdp",
    "read_spudd": "fest.models.spudd",
    "ExtendedSequenceTree": "fest.structures.est",
    "FactoredEST": "fest.structures.factored_est",
    "HEXQ": "fest.learning.hexq",
    "SPITI": "fest.learning.spiti",
    "TeXDYNA": "fest.learning.texdyna",
    "METHODS": "fest.learning.agents",
    "run": "fest.experiments.runs",
    "sweep": "fest.experiments.runs",
}

# short module names of the public API (``fest.dp.value_iteration``) -> their home
_MODULES = {
    "mdp": "fest.models.mdp", "factored": "fest.models.factored", "dp": "fest.models.dp",
    "history": "fest.structures.history", "exercises": "fest.teaching.exercises",
}

# the layer packages and top-level modules, reachable as attributes without an import
_SUBMODULES = ("models", "domains", "structures", "learning", "experiments", "teaching",
               "commands", "errors", "settings", "serialize", "cli")

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"fest.{name}")
    if name in _MODULES:
        return importlib.import_module(_MODULES[name])
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'fest' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(__all__)
