"""The thesis domains as Gymnasium-style environments: ``make(name, **options)``.

=========== ================================================== ======================
name        domain                                             class
=========== ================================================== ======================
example     the 4-state MDP of Fig. 2.1 (completed)            :class:`ExampleEnv`
coffee      coffee robot (Sec. 4.1.1, Fig. 4.1)                :class:`CoffeeEnv`
room        two rooms joined by a door (Sec. 4.1.1, Fig. 4.2)  :class:`RoomEnv`
taxi        Dietterich's taxi, factored (Sec. 3, Table 4.2)    :class:`TaxiEnv`
taxi-loc    taxi with one location variable (Sec. 4.2.6)       :class:`TaxiLocEnv`
distractors a base domain plus k irrelevant flipping bits      :class:`DistractorsEnv`
=========== ================================================== ======================
"""

from __future__ import annotations

from typing import Any

from fest.domains.base import FactoredEnv, build
from fest.domains.check_env import check_env
from fest.domains.coffee import CoffeeEnv
from fest.domains.distractors import BASES, DistractorsEnv
from fest.domains.example import ExampleEnv
from fest.domains.room import RoomEnv
from fest.domains.taxi import TaxiEnv, TaxiLocEnv
from fest.errors import UnknownNameError

__all__ = [
    "DOMAINS",
    "ENUMERABLE",
    "CoffeeEnv",
    "DistractorsEnv",
    "ExampleEnv",
    "FactoredEnv",
    "RoomEnv",
    "TaxiEnv",
    "TaxiLocEnv",
    "check_env",
    "make",
]

#: name -> environment class; ``make`` passes the options to the class.
DOMAINS: dict[str, type[FactoredEnv]] = {**BASES, "distractors": DistractorsEnv}
#: The domains small enough to enumerate (``to_mdp``) with their default options.
ENUMERABLE = tuple(BASES)


def make(name: str, **options: Any) -> FactoredEnv:
    """The environment ``name`` built with ``options``.

    Parameters
    ----------
    name : str
        One of ``DOMAINS``.
    **options
        The domain's options (see its class).

    Raises
    ------
    UnknownNameError
        If ``name`` is not a domain or an option is not one of the domain's.

    Examples
    --------
    >>> env = make("taxi", start=(3, 4), passenger="B", destination="G")
    >>> env.decode(env.reset(seed=0)[0])
    {'Dest': 'B', 'Pass': 'B', 'x': 3, 'y': 4}
    >>> make("taxi", colour="yellow")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fest.errors.UnknownNameError: unknown option 'colour' of domain 'taxi'; expected one of [...]
    """
    cls = DOMAINS.get(name)
    if cls is None:
        raise UnknownNameError(f"unknown domain {name!r}; expected one of {sorted(DOMAINS)}")
    return build(cls, name, options)
