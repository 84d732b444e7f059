"""Learners: Q(lambda) alone, with EST (Alg. 4) and with Factored-EST (Alg. 13, 14).

One loop serves every method: Q(lambda) (:class:`fest.learning.qlearning.QLearning`) learns on every
primitive step, and a sequence structure (EST or Factored-EST, or none for plain Q)
proposes meta-actions through factored epsilon-greedy (Alg. 14). After a terminated episode
the structure is updated with the episode's history (Alg. 5 UPDATE-TREE).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from fest.domains import make
from fest.errors import InvalidSettingsError, UnknownNameError
from fest.learning.episode import EpisodeResult
from fest.learning.hexq import HEXQ
from fest.learning.policies import choose
from fest.learning.qlearning import QLearning
from fest.learning.spiti import SPITI
from fest.learning.texdyna import TeXDYNA
from fest.settings import Settings, check_settings
from fest.structures.est import Cursor, ExtendedSequenceTree, SequenceStructure, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History

__all__ = [
    "METHODS",
    "METHOD_LABELS",
    "EpisodeResult",
    "Learner",
    "check_method",
    "make_env",
    "make_learner",
    "make_structure",
]

#: What names an environment: a registered domain name, a factory returning a fresh env, or
#: an env itself (anything with ``reset`` and ``step``).
EnvSpec = str | Callable[..., Any] | Any

#: Learning methods and what they add to Q(lambda); "hexq" is a learner of its own
#: (fest.learning.hexq).
METHODS = {
    "q": "Q(lambda) with epsilon-greedy, no structure",
    "est": "Q(lambda) with an Extended Sequence Tree (Alg. 4)",
    "fest": "Q(lambda) with Factored-EST, mode 'thesis' (Alg. 13)",
    "fest-exact": "Q(lambda) with Factored-EST, mode 'exact'",
    "fest-delta": "Q(lambda) with Factored-EST, mode 'thesis', delta-coded start states "
                  "(beyond the thesis)",
    "hexq": "HEXQ (Alg. 6): discovered hierarchy, sub-MDPs solved by SMDP Q-learning",
    "spiti": "SPITI (SDYNA): ITI-learned model trees, incremental SVI, epsilon-greedy",
    "texdyna": "TeXDYNA (Alg. 7): SPITI choosing among options discovered from the model",
}
#: The model-based learners of their own, by method.
LEARNERS = {"spiti": SPITI, "texdyna": TeXDYNA}
#: Names of the methods as the thesis writes them (figures, tables, messages).
METHOD_LABELS = {"q": "Q-learning", "est": "EST", "fest": "factored-EST",
                 "fest-exact": "factored-EST (exact)",
                 "fest-delta": "factored-EST (delta starts)", "hexq": "HEXQ", "spiti": "SPITI",
                 "texdyna": "TeXDYNA"}


def check_method(method: object) -> str:
    """``method`` if it is a key of :data:`METHODS`, else UnknownNameError listing them."""
    if not isinstance(method, str) or method not in METHODS:
        raise UnknownNameError(f"unknown method {method!r}; expected one of {sorted(METHODS)}")
    return method


def make_structure(method: str, settings: Settings, env: Any,
                   decay: str = "lazy") -> SequenceStructure | None:
    """The sequence structure of ``method`` (None for "q").

    Parameters
    ----------
    method : str
        A key of :data:`METHODS`.
    settings : Settings
    env : env
        Its ``variables`` (Factored-EST).
    decay : {"lazy", "eager"}
        The structure's decay: lazy by default (O(items expiring) per update; the same
        structure as eager, tests/test_est_lazy.py, tests/test_factored_est_lazy.py), eager
        the reference (docs/internals.md#decay).

    Raises
    ------
    UnknownNameError
        If ``method`` is not in :data:`METHODS`.
    InvalidSettingsError
        If ``decay`` is not one of :data:`fest.structures.decay.DECAYS`.
    """
    check_method(method)
    if method == "q":
        return None
    if method == "est":
        return ExtendedSequenceTree(settings, decay=decay)
    mode = "exact" if method == "fest-exact" else "thesis"
    starts = "delta" if method == "fest-delta" else "tree"
    return FactoredEST(settings, variables=env.variables, mode=mode, decay=decay,
                       starts=starts)


class Learner:
    """Q(lambda) plus meta-actions from a sequence structure (Alg. 4 / Alg. 13).

    Action selection per step (SELECT-ACTION of Alg. 13):

    - while active, follow the child whose continuation contains the observed state with
      the largest R (``Cursor.next_action``); no exploration while active;
    - when no child matches, deactivate and choose by factored epsilon-greedy (Alg. 14) in
      the same step; choosing a_M activates the structure at that root child.

    Q is updated on every primitive step, whoever chose the action; the structure only
    biases behaviour (docs/ambiguities.md#learning-loop). Watkins' trace cut applies to any
    action that is not greedy in Q, tree-chosen ones included (:meth:`QLearning.next_action`).

    Parameters
    ----------
    env : FactoredEnv
        ``reset``, ``step`` and ``actions`` as in docs/internals.md.
    settings : Settings
    structure : ExtendedSequenceTree, FactoredEST or None
        None: plain Q(lambda) with epsilon-greedy.
    rng : numpy.random.Generator
        The agent's own randomness (exploration, ties); the env has its own.
    """

    def __init__(self, env: Any, settings: Settings, structure: SequenceStructure | None,
                 rng: np.random.Generator) -> None:
        check_settings(settings)
        if not isinstance(rng, np.random.Generator):
            raise InvalidSettingsError(f"rng must be a numpy.random.Generator, got {rng!r}")
        self.env = env
        self.settings = settings
        self.structure = structure
        self.rng = rng
        self.learner = QLearning(len(env.actions), settings)

    def run_episode(self, seed: int | None = None) -> EpisodeResult:
        """Run one episode (Alg. 4 lines 2-14) and update the structure if it terminated.

        Parameters
        ----------
        seed : int, optional
            Passed to ``env.reset`` (give it for the first episode of a run only).
        """
        env, st, q = self.env, self.settings, self.learner
        s, _ = env.reset(seed=seed)
        states, actions, rewards = [s], [], []
        cursor: Cursor | None = None
        active_steps, active_seconds = 0, 0.0
        terminated = bool(env.is_terminal(s))
        while not terminated and len(actions) < st.max_steps:
            a = None
            if cursor is not None:  # Alg. 13 lines 2-12
                start = time.perf_counter()
                a = cursor.next_action(s)
                active_seconds += time.perf_counter() - start
                if a is None:
                    cursor = None
            if a is None:  # lines 14-23
                # unchecked: epsilon is a validated setting, Q rows finite (QLearning.update)
                a, meta, _ = choose(s, self.structure, q.values(s).tolist(), st.epsilon,
                                    self.rng)
                if meta:
                    start = time.perf_counter()
                    cursor = self.structure.activate(s, a)  # type: ignore[union-attr]
                    active_seconds += time.perf_counter() - start
            if cursor is not None:
                active_steps += 1
            q.next_action(s, a)
            s_next, r, terminated, _, _ = env.step(a)
            q.update(s, a, r, s_next, terminated)
            states.append(s_next)
            actions.append(a)
            rewards.append(r)
            s = s_next
        q.end_episode()
        update_seconds = 0.0
        if self.structure is not None and terminated:
            start = time.perf_counter()
            update_tree(self.structure, History(states, actions, rewards), st)
            update_seconds = time.perf_counter() - start
        steps, total = len(actions), float(sum(rewards))
        return EpisodeResult(
            steps=steps, reward=total, reward_per_step=total / steps if steps else 0.0,
            tree_size=int(self.structure.size()) if self.structure is not None else 0,
            update_seconds=update_seconds, active_steps=active_steps,
            active_seconds=active_seconds, truncated=not terminated)


def make_env(domain: EnvSpec, domain_options: Mapping[str, Any] | None = None) -> Any:
    """A fresh environment from a domain name or a factory (an env is returned as it is).

    Parameters
    ----------
    domain : str, callable or env
        A name of ``fest.DOMAINS`` (built by ``fest.make(domain, **domain_options)``); a
        callable returning a fresh env (called as ``domain(**domain_options)``), e.g. the
        class of a domain you wrote yourself or a ``functools.partial``; or an env, anything
        with ``reset`` and ``step``, used as it is.
    domain_options : mapping, optional
        Keyword options of ``fest.make`` or of the factory; none for an env.

    Returns
    -------
    env

    Raises
    ------
    UnknownNameError
        If a name is not a registered domain (or an option is not one of its own).
    InvalidSettingsError
        If ``domain`` is neither a name, a callable nor an env, if options are given with
        an env, or if a factory returns something without ``reset`` and ``step``.

    Examples
    --------
    >>> import fest
    >>> make_env("room").name, make_env(lambda: fest.make("taxi")).name
    ('room', 'taxi')
    """
    options = dict(domain_options or {})
    if isinstance(domain, str):
        return make(domain, **options)
    if _is_env(domain):
        if options:
            raise InvalidSettingsError(
                f"domain_options {sorted(options)} cannot be applied to an existing env "
                f"{domain!r}; pass its name or a factory instead")
        return domain
    if not callable(domain):
        raise InvalidSettingsError(
            f"domain must be a domain name, a factory returning an env, or an env; "
            f"got {domain!r}")
    env = domain(**options)
    if not _is_env(env):
        raise InvalidSettingsError(
            f"the domain factory {domain!r} returned {env!r}, expected an env with reset "
            "and step")
    return env


def _is_env(obj: object) -> bool:
    return hasattr(obj, "reset") and hasattr(obj, "step")


def make_learner(method: str, env: EnvSpec, settings: Settings,
                 rng: np.random.Generator) -> Learner:
    """A :class:`Learner` for ``method`` (a key of :data:`METHODS`) on ``env``.

    Parameters
    ----------
    method : str
    env : env, str or callable
        The environment, or a domain name or factory that :func:`make_env` turns into a
        fresh one (with no options).
    settings : Settings
    rng : numpy.random.Generator

    Raises
    ------
    UnknownNameError
        If ``method`` is unknown (the message lists the known ones).
    InvalidSettingsError
        If ``env`` cannot be made into an environment (see :func:`make_env`).

    Examples
    --------
    >>> make_learner("sarsa", None, Settings(), np.random.default_rng(0))
    Traceback (most recent call last):
    ...
    fest.errors.UnknownNameError: unknown method 'sarsa'; expected one of ['est', 'fest', 'fest-delta', 'fest-exact', 'hexq', 'q', 'spiti', 'texdyna']
    """  # noqa: E501
    check_method(method)  # before any env is built
    env = make_env(env)
    if method == "hexq":
        return HEXQ(env, settings, rng)
    if method in LEARNERS:
        return LEARNERS[method](env, settings, rng)
    return Learner(env, settings, make_structure(method, settings, env), rng)
