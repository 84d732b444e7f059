"""``fest bench``: speed and size ratios measured side by side in one process (issue 7).

Every comparison is a ratio of two implementations doing **the same work** in the same
process: their repetitions are interleaved (:func:`interleaved`) and the figure is the
median of the per-repetition ratios (:func:`paired_ratio`). Absolute throughputs are printed
as such, next to the machine they were measured on (:func:`machine_info`).

Figures (one printed line each, keys of ``results["figures"]``):

``update_time``
    F-EST / EST wall time of UPDATE-TREE (Alg. 5) replaying the same recorded episodes on taxi
    and room, for ``decay_every="episode"`` and ``"history"`` (Table 4.1 otherwise), each
    structure at its fastest decay (``--decay auto``: every decay it has is timed, the faster
    is compared) or at the one ``--decay`` names. A cProfile of the compared replays goes to
    the profile file, not the console.
``lazy_decay``
    Lazy / eager time of one ``update()`` at 10^3, 10^4, 10^5 stored units (synthetic
    random-walk histories added until ``size()`` reaches the target); "n/a" where lazy does
    not exist or ``--decay eager`` is asked for, but the eager times are measured.
``size_distractors``
    EST size / F-EST size (units, and deep bytes by :func:`deep_sizeof`) on distractors with
    k = 0, 8, 32, 128, both fed the same episodes of an epsilon-greedy optimal base policy;
    also the size after each episode and the UPDATE-TREE time of the same replay, per episode,
    with eager and with lazy decay (notebook 10 plots them).
``env_steps``
    Steps per second of ``fest.make("taxi")`` and of ``gymnasium.make("Taxi-v4")`` on one
    random action sequence; the ratio fest / gymnasium.
``value_iteration``
    :func:`fest.models.dp.value_iteration` / pymdptoolbox ``ValueIteration`` time on one random
    1,000-state MDP, each with the loosest stopping parameter that reaches the same max error
    against the exact solution (policy iteration, then a linear solve).
``agent_episodes``
    Episodes (and steps) per second of the Q, EST and F-EST learners on taxi.
``memory``
    Peak resident memory (``ru_maxrss``) of a child ``python -c`` per method running a taxi run.

A figure that raises is reported on its line (``FAILED``, the exception and where it was
raised; the traceback goes to ``results["failures"]``), the other figures still run, and
:func:`main` returns 1.

``--decay`` chooses the decay of the structures the bench builds itself (figures 1-3):
``auto`` (default) lazy where the constructor has a ``decay`` parameter, else eager;
``eager`` always eager (a broken lazy version cannot stop the bench); ``lazy`` lazy for both,
refused before any work if a structure has no lazy decay. The learners of figure 6 and
``memory`` are made by :func:`fest.learning.agents.make_structure` with the constructors' default
decay, which their line names.

Settings that differ from Table 4.1 are named in the output: the learners run with
``lambda_=0`` (one-step Q, Alg. 3) because Watkins Q(0.9) episodes on taxi do not terminate
within 10,000 steps at the moment (docs/ambiguities.md).
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import importlib.metadata
import inspect
import io
import json
import math
import os
import platform
import pstats
import statistics
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fest.errors import InvalidSettingsError
from fest.settings import Settings
from fest.structures.history import History

__all__ = [
    "DECAY_CHOICES",
    "FIGURES",
    "LEARNER_SETTINGS",
    "MIN_REPEATS",
    "TITLES",
    "Comparison",
    "Config",
    "add_arguments",
    "chosen_decay",
    "compare",
    "decay_modes",
    "deep_sizeof",
    "interleaved",
    "machine_info",
    "main",
    "paired_ratio",
    "policy_episodes",
    "run_bench",
    "with_decay",
]

#: Keys of ``results["figures"]``, in the order they are printed.
FIGURES = ("update_time", "lazy_decay", "size_distractors", "env_steps", "value_iteration",
           "agent_episodes", "memory")
#: How each figure's printed line starts (also its line when it fails).
TITLES = {"update_time": "1 update time F-EST/EST", "lazy_decay": "2 lazy/eager update time",
          "size_distractors": "3 EST/F-EST size on distractors",
          "env_steps": "4 env steps/s fest taxi / gymnasium Taxi-v4",
          "value_iteration": "5 value iteration time fest/pymdptoolbox",
          "agent_episodes": "6 agent throughput on taxi", "memory": "memory"}
#: Values of ``--decay`` (:func:`chosen_decay`).
DECAY_CHOICES = ("auto", "eager", "lazy")
#: The issue asks for the median of at least this many interleaved repetitions.
MIN_REPEATS = 5
#: Table 4.1 with one-step Q (Alg. 3): the learner settings whose taxi episodes terminate.
LEARNER_SETTINGS = Settings(lambda_=0.0)
#: Stopping accuracy both value-iteration solvers are tuned to reach (max |V - V*|).
VI_TARGET_ERROR = 1e-6
#: Candidate stopping parameters of value iteration, loosest first.
VI_PARAMETERS = tuple(10.0 ** (-e / 2) for e in range(4, 29))


@dataclass(frozen=True)
class Config:
    """How much work each figure does; :meth:`quick` makes every figure tiny (tests).

    Attributes
    ----------
    repeats : int
        Interleaved repetitions per comparison (>= :data:`MIN_REPEATS`).
    seed : int
        Master seed of every random choice.
    update_episodes : int
        Episodes recorded from the EST learner per domain (``update_time``).
    lazy_sizes : tuple of int
        Stored-unit targets of ``lazy_decay``.
    size_episodes, size_max_steps : int
        Episodes and their step cap of ``size_distractors``.
    distractor_ks : tuple of int
    lap_repeats : int
        Interleaved repetitions of the per-episode UPDATE-TREE timings of
        ``size_distractors`` (curves for notebook 10, not a printed ratio; fewer than
        ``repeats`` keep the bench under 5 minutes).
    env_steps : int
        Steps per repetition of ``env_steps``.
    vi_states : int
        States of the random MDP of ``value_iteration``.
    agent_episodes : int
        Episodes per repetition of ``agent_episodes``.
    memory_episodes : int
        Episodes of the child runs of ``memory``.
    agent_max_steps : int
        ``max_steps`` of the learners of ``agent_episodes`` and ``memory`` (10,000 is Table
        4.1's; quick mode truncates the long first episodes of Q).
    decay : str
        One of :data:`DECAY_CHOICES` (:func:`chosen_decay`).
    """

    repeats: int = MIN_REPEATS
    seed: int = 0
    update_episodes: int = 20
    lazy_sizes: tuple[int, ...] = (10**3, 10**4, 10**5)
    size_episodes: int = 20
    size_max_steps: int = 200
    distractor_ks: tuple[int, ...] = (0, 8, 32, 128)
    lap_repeats: int = 3
    env_steps: int = 20_000
    vi_states: int = 1000
    agent_episodes: int = 10
    memory_episodes: int = 20
    agent_max_steps: int = LEARNER_SETTINGS.max_steps
    decay: str = "auto"

    def __post_init__(self) -> None:
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) \
                or self.repeats < MIN_REPEATS:
            raise InvalidSettingsError(
                f"repeats must be an integer >= {MIN_REPEATS}, got {self.repeats!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidSettingsError(f"seed must be an integer >= 0, got {self.seed!r}")
        if isinstance(self.lap_repeats, bool) or not isinstance(self.lap_repeats, int) \
                or self.lap_repeats < 1:
            raise InvalidSettingsError(
                f"lap_repeats must be an integer >= 1, got {self.lap_repeats!r}")
        if self.decay not in DECAY_CHOICES:
            raise InvalidSettingsError(
                f"decay must be one of {list(DECAY_CHOICES)}, got {self.decay!r}")

    @classmethod
    def quick(cls, repeats: int = MIN_REPEATS, seed: int = 0, decay: str = "auto") -> Config:
        """Every figure tiny: seconds in all, for tests (the numbers mean little)."""
        return cls(repeats=repeats, seed=seed, decay=decay, update_episodes=1,
                   lazy_sizes=(200, 400, 800), size_episodes=2, size_max_steps=60, lap_repeats=1,
                   env_steps=300, vi_states=30, agent_episodes=1, memory_episodes=1,
                   agent_max_steps=100)


# -- measuring ---------------------------------------------------------------------------------
def interleaved(makers: Mapping[str, Callable[[], Callable[[], object]]], repeats: int,
                clock: Callable[[], float] = time.perf_counter) -> dict[str, list[float]]:
    """Time several implementations of the same work, repetitions interleaved.

    Repetition ``r`` runs every implementation once, starting with a different one each time
    (the order rotates), so that drift of the machine (frequency, caches, other load) falls on
    all of them alike. Each maker prepares a fresh piece of work (not timed) and returns the
    call that is timed; garbage is collected before each timed call.

    Parameters
    ----------
    makers : mapping of str to callable
        ``name -> maker``; ``maker()`` returns the zero-argument callable to time.
    repeats : int
        Repetitions (>= 1).
    clock : callable
        The clock (seconds); a fake one makes the timings exact in tests.

    Returns
    -------
    dict of str to list of float
        ``name -> [seconds of repetition 0, 1, ...]``.

    Raises
    ------
    InvalidSettingsError
        If ``repeats < 1`` or there is nothing to time.

    Examples
    --------
    A fake clock that advances by the work done: ``b`` does twice the work of ``a``.

    >>> now = [0.0]
    >>> def work(units):
    ...     return lambda: now.__setitem__(0, now[0] + units)
    >>> times = interleaved({"a": lambda: work(1.0), "b": lambda: work(2.0)}, 3,
    ...                     clock=lambda: now[0])
    >>> times
    {'a': [1.0, 1.0, 1.0], 'b': [2.0, 2.0, 2.0]}
    """
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InvalidSettingsError(f"repeats must be an integer >= 1, got {repeats!r}")
    names = list(makers)
    if not names:
        raise InvalidSettingsError("interleaved needs at least one implementation to time")
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeats):
        shift = r % len(names)
        for name in names[shift:] + names[:shift]:
            call = makers[name]()
            gc.collect()
            start = clock()
            call()
            times[name].append(clock() - start)
    return times


def paired_ratio(numerator: Iterable[float], denominator: Iterable[float]) -> float:
    """Median over repetitions of ``numerator[r] / denominator[r]``.

    Pairing by repetition keeps two runs made at the same moment together; the median
    ignores a repetition disturbed by the machine.

    Raises
    ------
    InvalidSettingsError
        If the lengths differ, are 0, or a denominator is not positive.

    Examples
    --------
    >>> paired_ratio([2.0, 4.0, 30.0], [1.0, 2.0, 3.0])
    2.0
    """
    num, den = list(numerator), list(denominator)
    if len(num) != len(den) or not num:
        raise InvalidSettingsError(
            f"paired_ratio needs two equally long non-empty lists, got {len(num)} and {len(den)}")
    if min(den) <= 0:
        raise InvalidSettingsError(f"denominators must be positive, got {den}")
    return float(statistics.median(n / d for n, d in zip(num, den, strict=True)))


@dataclass(frozen=True)
class Comparison:
    """The result of :func:`compare`: ``ratio = median(a_r / b_r)``, median seconds of each."""

    ratio: float
    seconds_a: float
    seconds_b: float

    def to_dict(self) -> dict[str, float]:
        """The fields as a dict (for the JSON file)."""
        return {"ratio": self.ratio, "seconds_a": self.seconds_a, "seconds_b": self.seconds_b}


def compare(make_a: Callable[[], Callable[[], object]], make_b: Callable[[], Callable[[], object]],
            repeats: int, clock: Callable[[], float] = time.perf_counter) -> Comparison:
    """Time ``a`` and ``b`` interleaved (:func:`interleaved`); the ratio is a / b.

    Parameters
    ----------
    make_a, make_b : callable
        Makers as in :func:`interleaved`.
    repeats : int
    clock : callable

    Returns
    -------
    Comparison

    Examples
    --------
    >>> now = [0.0]
    >>> tick = lambda units: lambda: lambda: now.__setitem__(0, now[0] + units)
    >>> compare(tick(3.0), tick(1.5), 5, clock=lambda: now[0])
    Comparison(ratio=2.0, seconds_a=3.0, seconds_b=1.5)
    """
    times = interleaved({"a": make_a, "b": make_b}, repeats, clock)
    return Comparison(paired_ratio(times["a"], times["b"]), statistics.median(times["a"]),
                      statistics.median(times["b"]))


def deep_sizeof(obj: object, skip: tuple[type, ...] = ()) -> int:
    """Bytes of ``obj`` and of everything it references, each object counted once.

    Follows containers (dict keys and values, list, tuple, set, frozenset), instance
    ``__dict__`` and ``__slots__``. Classes, modules, functions and instances of ``skip``
    (shared descriptions such as Settings or Variables) are not counted.

    Examples
    --------
    >>> import sys
    >>> inner = (1.5, 2.5)
    >>> deep_sizeof([inner, inner]) == (sys.getsizeof([inner, inner]) + sys.getsizeof(inner)
    ...                                 + 2 * sys.getsizeof(1.5))
    True
    """
    ignored = (type, type(sys), type(deep_sizeof), type(len), *skip)
    seen: set[int] = set()
    stack = [obj]
    total = 0
    while stack:
        o = stack.pop()
        if id(o) in seen or isinstance(o, ignored):
            continue
        seen.add(id(o))
        total += sys.getsizeof(o)
        if isinstance(o, dict):
            stack.extend(o.keys())
            stack.extend(o.values())
        elif isinstance(o, (list, tuple, set, frozenset)):
            stack.extend(o)
        if hasattr(o, "__dict__"):
            stack.append(vars(o))
        for klass in type(o).__mro__:
            for slot in getattr(klass, "__slots__", ()):
                if hasattr(o, slot):
                    stack.append(getattr(o, slot))
    return total


def decay_modes(cls: type) -> tuple[str, ...]:
    """The decay implementations a structure class offers: ``("eager", "lazy")`` when its
    constructor has a ``decay`` parameter (the lazy-decay change), else ``("eager",)``.

    Examples
    --------
    >>> from fest.structures.est import ExtendedSequenceTree
    >>> "eager" in decay_modes(ExtendedSequenceTree)
    True
    """
    return ("eager", "lazy") if "decay" in inspect.signature(cls).parameters else ("eager",)


def with_decay(cls: type, decay: str, **kwargs: Any) -> Any:
    """``cls(**kwargs)`` with ``decay`` passed when the constructor takes it.

    A structure without a ``decay`` parameter is eager, so ``decay="eager"`` builds it as
    it is.

    Raises
    ------
    InvalidSettingsError
        If ``decay`` is not ``"eager"`` or ``"lazy"``, or is ``"lazy"`` and ``cls`` has no
        lazy decay.

    Examples
    --------
    >>> from fest.structures.est import ExtendedSequenceTree
    >>> from fest.settings import Settings
    >>> with_decay(ExtendedSequenceTree, "eager", settings=Settings()).size()
    0
    """
    if decay not in ("eager", "lazy"):
        raise InvalidSettingsError(f"decay must be 'eager' or 'lazy', got {decay!r}")
    if "decay" in inspect.signature(cls).parameters:
        kwargs["decay"] = decay
    elif decay == "lazy":
        raise InvalidSettingsError(f"{cls.__name__} has no lazy decay (no decay parameter)")
    return cls(**kwargs)


def chosen_decay(cls: type, decay: str) -> str:
    """The decay the bench gives ``cls`` for ``--decay decay`` (module docstring).

    Raises
    ------
    InvalidSettingsError
        If ``decay`` is not one of :data:`DECAY_CHOICES`, or is ``"lazy"`` and ``cls`` has no
        lazy decay.

    Examples
    --------
    >>> class Eager:
    ...     def __init__(self, settings): ...
    >>> chosen_decay(Eager, "auto"), chosen_decay(Eager, "eager")
    ('eager', 'eager')
    >>> chosen_decay(Eager, "lazy")
    Traceback (most recent call last):
    ...
    fest.errors.InvalidSettingsError: --decay lazy: Eager has no decay parameter (no lazy decay); use --decay auto or eager
    """  # noqa: E501
    if decay not in DECAY_CHOICES:
        raise InvalidSettingsError(f"decay must be one of {list(DECAY_CHOICES)}, got {decay!r}")
    lazy = "lazy" in decay_modes(cls)
    if decay == "lazy" and not lazy:
        raise InvalidSettingsError(
            f"--decay lazy: {cls.__name__} has no decay parameter (no lazy decay); use --decay "
            "auto or eager")
    return "lazy" if lazy and decay != "eager" else "eager"


def _timed_modes(cls: type, decay: str) -> tuple[str, ...]:
    """The decays whose times a figure measures: both when lazy exists, unless ``eager``."""
    return ("eager",) if decay == "eager" else decay_modes(cls)


def _default_decay(cls: type) -> str:
    """The decay a structure uses when none is asked for (what the learners get)."""
    parameter = inspect.signature(cls).parameters.get("decay")
    return "eager" if parameter is None else str(parameter.default)


def machine_info() -> dict[str, Any]:
    """Platform, CPU model (``/proc/cpuinfo``), cores, Python and library versions."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    versions = {}
    for package in ("numpy", "gymnasium", "pymdptoolbox"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = None
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "usable_cores": usable, "python": platform.python_version(), **versions}


# -- recorded and synthetic work ---------------------------------------------------------------
class _Recorder:
    """An environment proxy that keeps the History of every terminated episode."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.variables, self.actions = env.variables, env.actions
        self.episodes: list[History] = []

    def reset(self, seed: int | None = None, options: Any = None) -> tuple[Any, dict]:
        s, info = self.env.reset(seed=seed, options=options)
        self._states, self._actions, self._rewards = [s], [], []
        return s, info

    def step(self, a: int) -> tuple[Any, float, bool, bool, dict]:
        s, r, terminated, truncated, info = self.env.step(a)
        self._states.append(s)
        self._actions.append(a)
        self._rewards.append(r)
        if terminated:
            self.episodes.append(History(self._states, self._actions, self._rewards))
        return s, r, terminated, truncated, info

    def is_terminal(self, s: Any) -> bool:
        return self.env.is_terminal(s)


def _learner_episodes(domain: str, method: str, episodes: int, seed: int) -> list[History]:
    """The terminated episodes of one learning run (LEARNER_SETTINGS), as Histories."""
    import fest
    from fest.learning.agents import make_learner

    env = _Recorder(fest.make(domain))
    learner = make_learner(method, env, LEARNER_SETTINGS, np.random.default_rng(seed))
    for e in range(episodes):
        learner.run_episode(seed=seed if e == 0 else None)
    return env.episodes


def _replay(structure: Any, episodes: list[History], settings: Settings) -> Callable[[], None]:
    """The call that runs UPDATE-TREE (Alg. 5) for every recorded episode, in order."""
    from fest.structures.est import update_tree

    def run() -> None:
        for h in episodes:
            update_tree(structure, h, settings)
    return run


def _structures(variables: Any) -> dict[str, tuple[type, dict[str, Any]]]:
    from fest.structures.est import ExtendedSequenceTree
    from fest.structures.factored_est import FactoredEST

    return {"est": (ExtendedSequenceTree, {}),
            "fest": (FactoredEST, {"variables": variables, "mode": "thesis"})}


def _random_walks(env: Any, rng: np.random.Generator, length: int) -> Iterable[History]:
    """Endless random-walk histories of ``env`` (uniform actions, at most ``length`` steps)."""
    while True:
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        states, actions, rewards = [s], [], []
        for a in rng.integers(len(env.actions), size=length).tolist():
            s, r, terminated, _, _ = env.step(a)
            states.append(s)
            actions.append(a)
            rewards.append(r)
            if terminated:
                break
        yield History(states, actions, rewards)


def _grow(structure: Any, histories: list[History], walks: Iterable[History],
          target: int) -> None:
    """Add histories (reused from ``histories``, then new ones from ``walks``, appended) until
    ``structure.size() >= target``; sizes are checked in batches so that growing stays linear."""
    added = 0
    walks = iter(walks)
    while (size := structure.size()) < target:
        batch = max(1, int((target - size) / (size / added) / 2)) if added else 1
        for _ in range(batch):
            if added == len(histories):
                histories.append(next(walks))
            structure.add_history(histories[added])
            added += 1


# -- figures -----------------------------------------------------------------------------------
def figure_update_time(config: Config, profile: io.TextIOBase) -> dict[str, Any]:
    """F-EST / EST UPDATE-TREE time on taxi and room, both decay schedules (module docstring).

    The episodes are recorded once from the EST learner (LEARNER_SETTINGS, ``config.seed``),
    then replayed into fresh structures at each repetition. Each structure runs at its fastest
    implementation: with ``config.decay == "auto"`` every decay it has is timed (all
    interleaved) and the one with the smaller median is compared; ``"eager"`` or ``"lazy"``
    times only that one. ``seconds`` holds every median. The compared replays are profiled
    with cProfile into ``profile`` (top entries by own time and by cumulative time).
    """
    import fest

    out: dict[str, Any] = {}
    for domain in ("taxi", "room"):
        env = fest.make(domain)
        episodes = _learner_episodes(domain, "est", config.update_episodes, config.seed)
        kinds = _structures(env.variables)
        candidates = {name: decay_modes(cls) if config.decay == "auto"
                      else (chosen_decay(cls, config.decay),) for name, (cls, _) in kinds.items()}
        for schedule in ("episode", "history"):
            settings = LEARNER_SETTINGS.replace(decay_every=schedule)
            makers = {f"{name}/{decay}": _replay_maker(cls, kw, decay, episodes, settings)
                      for name, (cls, kw) in kinds.items() for decay in candidates[name]}
            times = interleaved(makers, config.repeats)
            decays = {name: min(modes, key=lambda d, n=name: statistics.median(times[f"{n}/{d}"]))
                      for name, modes in candidates.items()}
            fest_times, est_times = times[f"fest/{decays['fest']}"], times[f"est/{decays['est']}"]
            out[f"{domain}/{schedule}"] = {
                "ratio": paired_ratio(fest_times, est_times),
                "seconds_a": statistics.median(fest_times),
                "seconds_b": statistics.median(est_times), "decay": decays,
                "seconds": {key: statistics.median(t) for key, t in times.items()},
                "episodes": len(episodes), "steps": sum(len(h) for h in episodes)}
            for name, decay in decays.items():
                profiler = cProfile.Profile()
                profiler.runcall(makers[f"{name}/{decay}"]())
                _write_profile(profile, f"{name} UPDATE-TREE on {domain}, decay_every="
                                        f"{schedule!r}, decay={decay}, "
                                        f"{len(episodes)} episodes", profiler)
    return out


def _replay_maker(cls: type, kwargs: dict[str, Any], decay: str, episodes: list[History],
                  settings: Settings) -> Callable[[], Callable[[], None]]:
    """A maker (:func:`interleaved`): a fresh structure, then the replay of ``episodes``."""
    return lambda: _replay(with_decay(cls, decay, settings=settings, **kwargs), episodes, settings)


def _write_profile(stream: io.TextIOBase, title: str, profiler: cProfile.Profile,
                   top: int = 15) -> None:
    stream.write(f"\n=== {title} ===\n")
    for key in ("tottime", "cumulative"):
        stats = pstats.Stats(profiler, stream=stream)
        stats.strip_dirs().sort_stats(key).print_stats(top)


def figure_lazy_decay(config: Config) -> dict[str, Any]:
    """Lazy / eager ``update()`` time at the sizes of ``config.lazy_sizes`` (units).

    For each structure and size, random-walk histories of taxi (50 steps, seeded) are added
    until ``size()`` reaches the size; the same histories build the lazy twin. Each
    repetition times one ``update()`` of each (the psi of a new edge is 1, so a few decays
    prune nothing: every repetition sees the same size). Without lazy decay, or with
    ``config.decay == "eager"``, only the eager time is measured and the ratio is None.
    """
    import fest

    env = fest.make("taxi")
    out: dict[str, Any] = {}
    for name, (cls, kw) in _structures(env.variables).items():
        for target in config.lazy_sizes:
            rng = np.random.default_rng([config.seed, target])
            histories: list[History] = []
            built = {}
            for decay in _timed_modes(cls, config.decay):
                built[decay] = with_decay(cls, decay, settings=Settings(), **kw)
                _grow(built[decay], histories, _random_walks(env, rng, 50), target)
            times = interleaved({d: (lambda s=s: s.update) for d, s in built.items()},
                                config.repeats)
            row: dict[str, Any] = {"size": int(built["eager"].size()),
                                   "eager_seconds": statistics.median(times["eager"]),
                                   "lazy_seconds": None, "ratio": None}
            if "lazy" in built:
                row.update(lazy_seconds=statistics.median(times["lazy"]),
                           ratio=paired_ratio(times["lazy"], times["eager"]))
            out[f"{name}/{target}"] = row
    return out


def policy_episodes(env: Any, episodes: int, max_steps: int, epsilon: float,
                    seed: int) -> list[History]:
    """Terminated episodes (<= ``max_steps``) of the base domain's optimal policy, epsilon-greedy.

    The policy acts on the base part of the state only; its random choices come from a
    Generator of its own, so the base trajectories are the same for every k.

    Parameters
    ----------
    env : DistractorsEnv
        A distractors environment (it has ``base_env``, whose model value iteration solves).
    episodes : int
        How many terminated episodes to return.
    max_steps : int
        Episodes longer than this are dropped (as the learner drops truncated ones).
    epsilon : float
        Probability of a uniformly random action at each step.
    seed : int
        Seeds the first reset and the policy's Generator.

    Returns
    -------
    list of History

    Examples
    --------
    >>> import fest
    >>> env = fest.make("distractors", k=2)
    >>> episodes = policy_episodes(env, 2, 50, 0.1, seed=0)
    >>> len(episodes), all(env.is_terminal(h.states[-1]) and len(h) <= 50 for h in episodes)
    (2, True)
    """
    from fest.models.dp import value_iteration

    base = env.base_env
    policy = value_iteration(base.to_mdp()).policy
    n, n_actions = len(base.variables), len(env.actions)
    rng = np.random.default_rng(seed)
    out = []
    s, _ = env.reset(seed=seed)
    while len(out) < episodes:
        states, actions, rewards = [s], [], []
        for _ in range(max_steps):
            if rng.random() < epsilon:
                a = int(rng.integers(n_actions))
            else:
                a = int(policy[base.state_index(s[:n])])
            s, r, terminated, _, _ = env.step(a)
            states.append(s)
            actions.append(a)
            rewards.append(r)
            if terminated:
                out.append(History(states, actions, rewards))
                break
        s, _ = env.reset()
    return out


def figure_size_distractors(config: Config) -> dict[str, Any]:
    """EST / F-EST size (units and deep bytes) on distractors (base taxi) for each k.

    Both structures get UPDATE-TREE (Table 4.1 settings, ``max_steps`` capped) on the same
    episodes: the taxi optimal policy with the thesis epsilon (0.1) of random actions, episodes
    over the cap dropped as the learner drops truncated ones. ``<name>_growth`` is the size
    after each episode; ``update`` holds, per ``"<name>/<decay>"``, the median UPDATE-TREE
    seconds of the whole replay and of each episode (:func:`_replay_laps`).
    """
    import fest
    from fest.models.factored import Variable
    from fest.structures.est import update_tree

    settings = Settings(max_steps=config.size_max_steps)
    out: dict[str, Any] = {}
    for k in config.distractor_ks:
        env = fest.make("distractors", base="taxi", k=k)
        episodes = policy_episodes(env, config.size_episodes, config.size_max_steps,
                                    settings.epsilon, config.seed)
        row: dict[str, Any] = {"episodes": len(episodes),
                               "steps": sum(len(h) for h in episodes)}
        kinds = _structures(env.variables)
        for name, (cls, kw) in kinds.items():
            structure = with_decay(cls, chosen_decay(cls, config.decay), settings=settings, **kw)
            growth = []
            for h in episodes:
                update_tree(structure, h, settings)
                growth.append(int(structure.size()))
            row[f"{name}_units"] = int(structure.size())
            row[f"{name}_growth"] = growth
            row[f"{name}_detail"] = structure.size(detail=True)
            row[f"{name}_bytes"] = deep_sizeof(structure, skip=(Settings, Variable))
        row["ratio_units"] = row["est_units"] / max(row["fest_units"], 1)
        row["ratio_bytes"] = row["est_bytes"] / max(row["fest_bytes"], 1)
        row["update"] = _replay_laps(kinds, episodes, settings, config)
        out[f"k={k}"] = row
    return out


def _replay_laps(kinds: Mapping[str, tuple[type, dict[str, Any]]], episodes: list[History],
                 settings: Settings, config: Config) -> dict[str, dict[str, Any]]:
    """Median UPDATE-TREE seconds of replaying ``episodes``, in total and per episode.

    ``config.lap_repeats`` timed calls per structure and decay (:func:`_timed_modes`),
    interleaved; each call
    replays every episode into a fresh structure and records the time of each episode's
    UPDATE-TREE (the clock read between episodes costs well under a microsecond).
    """
    from fest.structures.est import update_tree

    laps: dict[str, list[list[float]]] = {}

    def maker(key: str, cls: type, kw: dict[str, Any], decay: str
              ) -> Callable[[], Callable[[], None]]:
        def prepare() -> Callable[[], None]:
            structure = with_decay(cls, decay, settings=settings, **kw)

            def call() -> None:
                times = []
                for h in episodes:
                    begin = time.perf_counter()
                    update_tree(structure, h, settings)
                    times.append(time.perf_counter() - begin)
                laps.setdefault(key, []).append(times)
            return call
        return prepare
    makers = {f"{name}/{decay}": maker(f"{name}/{decay}", cls, kw, decay)
              for name, (cls, kw) in kinds.items() for decay in _timed_modes(cls, config.decay)}
    totals = interleaved(makers, config.lap_repeats)
    return {key: {"seconds": statistics.median(totals[key]), "episode_seconds": [
        statistics.median(column) for column in zip(*laps[key], strict=True)]} for key in makers}


#: Gymnasium Taxi-v4 action index of each fest taxi action (fest: north, south, east, west,
#: pickup, putdown; gymnasium: south, north, east, west, pickup, dropoff).
GYM_TAXI_ACTIONS = (1, 0, 2, 3, 4, 5)
#: Both environments are reset after this many steps (Taxi-v4's TimeLimit) or on termination.
EPISODE_STEPS = 200


def figure_env_steps(config: Config) -> dict[str, Any]:
    """Steps per second of fest taxi and of gymnasium Taxi-v4 on one random action sequence.

    Both take the same actions (mapped by :data:`GYM_TAXI_ACTIONS`) and reset on termination
    or after :data:`EPISODE_STEPS` steps. Gymnasium is made with ``gymnasium.make`` (with the
    wrappers its users get). None when gymnasium is not installed.
    """
    import fest

    actions = np.random.default_rng(config.seed).integers(6, size=config.env_steps).tolist()
    env = fest.make("taxi")

    def fest_steps() -> None:
        env.reset(seed=config.seed)
        t = 0
        for a in actions:
            _, _, terminated, _, _ = env.step(a)
            t += 1
            if terminated or t == EPISODE_STEPS:
                env.reset()
                t = 0
    makers: dict[str, Callable[[], Callable[[], object]]] = {"fest": lambda: fest_steps}
    try:
        import gymnasium
    except ImportError:
        gymnasium = None
    if gymnasium is not None:
        genv = gymnasium.make("Taxi-v4", max_episode_steps=EPISODE_STEPS)
        gym_actions = [GYM_TAXI_ACTIONS[a] for a in actions]

        def gym_steps() -> None:
            genv.reset(seed=config.seed)
            for a in gym_actions:
                _, _, terminated, truncated, _ = genv.step(a)
                if terminated or truncated:
                    genv.reset()
        makers["gymnasium"] = lambda: gym_steps
    times = interleaved(makers, config.repeats)
    n = config.env_steps
    row: dict[str, Any] = {"steps": n, "fest_steps_per_second": n / statistics.median(
        times["fest"]), "gymnasium_steps_per_second": None, "ratio": None}
    if gymnasium is not None:
        row["gymnasium_steps_per_second"] = n / statistics.median(times["gymnasium"])
        row["ratio"] = paired_ratio(times["gymnasium"], times["fest"])  # throughput ratio
    return row


def _random_sparse_mdp(n_states: int, n_actions: int, successors: int, gamma: float,
                       rng: np.random.Generator) -> Any:
    """A random MDP whose last state is terminal (absorbing, reward 0).

    Every other (a, s) reaches ``successors`` random non-terminal states (Dirichlet weights,
    total 0.95) and the terminal state (0.05); rewards N(0, 1) per (a, s). The terminal state
    keeps the span rule of pymdptoolbox from stopping while V is still off by a constant:
    ``V - V_prev`` is 0 there, so its span bounds its max norm.
    """
    from fest.models.mdp import MDP

    P = np.zeros((n_actions, n_states, n_states))
    T = n_states - 1
    for a in range(n_actions):
        for s in range(T):
            targets = rng.choice(T, size=min(successors, T), replace=False)
            P[a, s, targets] = 0.95 * rng.dirichlet(np.ones(targets.size))
            P[a, s, T] += 0.05
        P[a, T, T] = 1.0
    r = rng.normal(size=(n_actions, n_states))
    r[:, T] = 0.0
    return MDP(P, r, gamma, terminal=[T])


def _loosest(solve: Callable[[float], np.ndarray], exact: np.ndarray) -> tuple[float, float]:
    """The loosest parameter of :data:`VI_PARAMETERS` whose solution is within the target.

    Bisection over the candidates (the error falls as the parameter tightens).
    """
    def error(i: int) -> float:
        return float(np.max(np.abs(solve(VI_PARAMETERS[i]) - exact)))

    lo, hi = 0, len(VI_PARAMETERS) - 1
    best = error(hi)
    if best > VI_TARGET_ERROR:
        raise InvalidSettingsError(
            f"no stopping parameter down to {VI_PARAMETERS[-1]:g} reaches max error "
            f"{VI_TARGET_ERROR:g} (it reaches {best:g})")
    while lo < hi:  # invariant: hi meets the target
        mid = (lo + hi) // 2
        e = error(mid)
        if e <= VI_TARGET_ERROR:
            hi, best = mid, e
        else:
            lo = mid + 1
    return VI_PARAMETERS[hi], best


def figure_value_iteration(config: Config) -> dict[str, Any]:
    """fest / pymdptoolbox value-iteration time at equal max error (module docstring).

    The MDP (:func:`_random_sparse_mdp`): ``config.vi_states`` states (the last terminal),
    2 actions, 5 random successors per (s, a), gamma 0.9 (Table 4.1), stored dense. Exact
    V* by policy iteration with exact (linear-solve) evaluation. Each side's stopping
    parameter (fest ``theta``; pymdptoolbox ``epsilon``, a span rule with its own iteration
    bound) is the loosest of :data:`VI_PARAMETERS` that reaches ``max |V - V*| <= 1e-6``.
    Timed: building the model from the arrays and solving it, on both sides. None without
    pymdptoolbox.
    """
    from fest.models.dp import policy_iteration, value_iteration
    from fest.models.mdp import MDP

    try:
        from mdptoolbox.mdp import ValueIteration
    except ImportError:
        return {"states": config.vi_states, "ratio": None}
    mdp = _random_sparse_mdp(config.vi_states, 2, 5, 0.9, np.random.default_rng(config.seed))
    exact = policy_iteration(mdp, evaluation="exact").values
    P, r, R_theirs = mdp.P, mdp.r, np.ascontiguousarray(mdp.r.T)
    terminal = np.flatnonzero(mdp.terminal)
    iterations = {}

    def ours(theta: float) -> np.ndarray:
        solution = value_iteration(MDP(P, r, mdp.gamma, terminal=terminal), theta=theta)
        iterations["fest"] = solution.iterations
        return solution.values

    def theirs(epsilon: float) -> np.ndarray:
        vi = ValueIteration(P, R_theirs, mdp.gamma, epsilon=epsilon)
        vi.run()
        iterations["pymdptoolbox"] = vi.iter
        return np.asarray(vi.V)

    theta, our_error = _loosest(ours, exact)
    epsilon, their_error = _loosest(theirs, exact)
    result = compare(lambda: lambda: ours(theta), lambda: lambda: theirs(epsilon),
                     config.repeats)
    return {"states": config.vi_states, **result.to_dict(), "fest_theta": theta,
            "fest_error": our_error, "fest_iterations": iterations["fest"],
            "pymdptoolbox_epsilon": epsilon, "pymdptoolbox_error": their_error,
            "pymdptoolbox_iterations": iterations["pymdptoolbox"],
            "target_error": VI_TARGET_ERROR}


def figure_agent_episodes(config: Config) -> dict[str, Any]:
    """Episodes and steps per second of the q, est and fest learners on taxi (interleaved).

    Each repetition is a fresh ``fest.experiments.runs.run`` of ``config.agent_episodes`` episodes
    with the same seed, so each method repeats the same episodes; LEARNER_SETTINGS with
    ``max_steps=config.agent_max_steps``.
    """
    from fest.experiments.runs import run

    methods = ("q", "est", "fest")
    settings = LEARNER_SETTINGS.replace(max_steps=config.agent_max_steps)
    steps: dict[str, int] = {}

    def maker(method: str) -> Callable[[], Callable[[], object]]:
        def call() -> None:
            table = run("taxi", method, runs=1, episodes=config.agent_episodes,
                        seed=config.seed, settings=settings, progress=False)
            steps[method] = int(table["steps"].sum())
        return lambda: call
    times = interleaved({m: maker(m) for m in methods}, config.repeats)
    out: dict[str, Any] = {}
    for m in methods:
        seconds = statistics.median(times[m])
        out[m] = {"episodes": config.agent_episodes, "max_steps": config.agent_max_steps,
                  "steps": steps[m], "seconds": seconds,
                  "episodes_per_second": config.agent_episodes / seconds,
                  "steps_per_second": steps[m] / seconds}
    return out


_CHILD = """
import resource, sys, tracemalloc
import numpy as np
import fest
from fest.learning.agents import make_learner
from fest.settings import Settings
method, episodes, seed, max_steps = sys.argv[1], *(int(a) for a in sys.argv[2:5])
tracemalloc.start()
if method != "none":
    env = fest.make("taxi")
    learner = make_learner(method, env, Settings(lambda_=0.0, max_steps=max_steps),
                           np.random.default_rng(seed))
    for e in range(episodes):
        learner.run_episode(seed=seed if e == 0 else None)
hwm = -1  # VmHWM (KiB): the peak of this process image; ru_maxrss survives exec on Linux
try:
    hwm = next(int(line.split()[1]) for line in open("/proc/self/status")
               if line.startswith("VmHWM:"))
except (OSError, StopIteration):
    pass
print(*tracemalloc.get_traced_memory(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, hwm)
"""


def figure_memory(config: Config) -> dict[str, Any]:
    """Peak RSS of one child ``python -c`` per method running a taxi run (LEARNER_SETTINGS).

    ``"none"`` imports the same modules and runs nothing: the baseline the others add to.
    The peak is the child's ``VmHWM`` (``/proc/self/status``) where there is one, else
    ``ru_maxrss`` (KiB on Linux, bytes on macOS), which Linux carries over from the forking
    parent, so that it reads the size of the bench process; both are stored (MiB). The peak
    is dominated by the imports at this size, so each child also reports the peak of the
    Python allocations made during the run and what is still allocated at its end, with the
    environment and the learner (Q table and structure) alive (tracemalloc, started after
    the imports).
    """
    root = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    unit = 1 if sys.platform == "darwin" else 1024
    methods = ("none", "q", "est", "fest")
    children = {m: subprocess.Popen(  # in parallel: each child's peak is its own
        [sys.executable, "-c", _CHILD, m, str(config.memory_episodes), str(config.seed),
         str(config.agent_max_steps)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for m in methods}
    out: dict[str, Any] = {}
    for method, child in children.items():
        stdout, stderr = child.communicate()
        if child.returncode != 0:
            raise RuntimeError(f"the memory child for {method!r} failed: {stderr.strip()}")
        kept, traced, maxrss, hwm = (int(word) for word in stdout.split()[-4:])
        # Linux keeps ru_maxrss across fork + exec: a child forked from a large parent reports
        # the parent's size. VmHWM is reset by exec, so it is the child's own peak.
        peak = hwm * 1024 if hwm >= 0 else maxrss * unit
        out[method] = {"peak_rss_mib": peak / 2**20, "ru_maxrss_mib": maxrss * unit / 2**20,
                       "traced_peak_mib": traced / 2**20,
                       "traced_kept_mib": kept / 2**20,
                       "episodes": 0 if method == "none" else config.memory_episodes}
    return out


# -- the command -------------------------------------------------------------------------------
def run_bench(config: Config, out: Path | None = None, profile_out: Path | None = None,
              echo: Callable[[str], None] = print,
              only: Iterable[str] | None = None) -> dict[str, Any]:
    """Measure the figures of :data:`FIGURES`, print one line each, write the JSON file.

    A figure that raises does not stop the others: its line says ``FAILED`` with the
    exception and the place it was raised, ``results["figures"][key]`` is None and
    ``results["failures"][key]`` holds the error, the place and the traceback.

    Parameters
    ----------
    config : Config
    out : Path, optional
        The JSON file (parents created); None writes nothing.
    profile_out : Path, optional
        Where the cProfile listings of ``update_time`` go; default next to ``out``
        (``<out stem>_profile.txt``); None with ``out`` None discards them.
    echo : callable
        Receives each printed line.
    only : iterable of str, optional
        Keys of :data:`FIGURES` to measure (in :data:`FIGURES` order); default all.

    Returns
    -------
    dict
        ``{"machine", "config", "learner_settings", "figures", "failures", "figure_seconds",
        "bench_seconds"}`` (and ``"profile"`` when written).

    Raises
    ------
    UnknownNameError
        If ``only`` names a figure that does not exist.
    InvalidSettingsError
        If ``config.decay`` is ``"lazy"`` and a structure has no lazy decay (before any work).
    """
    from fest.errors import UnknownNameError

    wanted = FIGURES if only is None else tuple(only)
    unknown = sorted(set(wanted) - set(FIGURES))
    if unknown:
        raise UnknownNameError(f"unknown figure(s) {unknown}; expected some of {list(FIGURES)}")
    for cls, _ in _structures(None).values():
        chosen_decay(cls, config.decay)
    machine = machine_info()
    echo(f"machine: {machine['platform']}; {machine['cpu']}; {machine['cores']} cores "
         f"({machine['usable_cores']} usable); python {machine['python']}; numpy "
         f"{machine['numpy']}; gymnasium {machine['gymnasium']}; pymdptoolbox "
         f"{machine['pymdptoolbox']}")
    echo(f"repeats: {config.repeats} interleaved, median of per-repetition ratios; learners: "
         f"Table 4.1 with lambda_=0 (one-step Q, Alg. 3); --decay {config.decay}")
    if profile_out is None and out is not None:
        profile_out = out.with_name(f"{out.stem}_profile.txt")
    profile = io.StringIO()
    measures: dict[str, Callable[[], Any]] = {
        "update_time": lambda: figure_update_time(config, profile),
        "lazy_decay": lambda: figure_lazy_decay(config),
        "size_distractors": lambda: figure_size_distractors(config),
        "env_steps": lambda: figure_env_steps(config),
        "value_iteration": lambda: figure_value_iteration(config),
        "agent_episodes": lambda: figure_agent_episodes(config),
        "memory": lambda: figure_memory(config),
    }
    lines: dict[str, Callable[[Any], str]] = {
        "update_time": _line_update, "lazy_decay": lambda fig: _line_lazy(fig, config),
        "size_distractors": lambda fig: _line_size(fig, config), "env_steps": _line_env,
        "value_iteration": _line_vi, "agent_episodes": _line_agents,
        "memory": lambda fig: _line_memory(fig, config)}
    figures: dict[str, Any] = {}
    failures: dict[str, dict[str, str]] = {}
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    for key in (k for k in FIGURES if k in wanted):
        begin = time.perf_counter()
        try:
            figures[key] = measures[key]()
            line = lines[key](figures[key])
        except Exception as error:  # one broken figure must not hide the others
            figures[key] = None
            failures[key] = _failure(error)
            line = (f"{TITLES[key]}: FAILED, {failures[key]['error']} (raised at "
                    f"{failures[key]['where']}); traceback in the JSON file under failures")
        seconds[key] = time.perf_counter() - begin
        echo(line)
    results = {"machine": machine, "config": _config_dict(config),
               "learner_settings": LEARNER_SETTINGS.to_dict(), "figures": figures,
               "failures": failures, "figure_seconds": seconds,
               "bench_seconds": time.perf_counter() - start}
    if profile_out is not None:
        profile_out.parent.mkdir(parents=True, exist_ok=True)
        profile_out.write_text(profile.getvalue())
        results["profile"] = str(profile_out)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
        echo(f"wrote {out} and {profile_out} in {results['bench_seconds']:.0f} s")
    if failures:
        echo(f"{len(failures)} figure(s) failed: {', '.join(failures)}")
    return results


def _failure(error: BaseException) -> dict[str, str]:
    """The error, the innermost frame that raised it (file:line in function), the traceback."""
    frames = traceback.extract_tb(error.__traceback__)
    root = Path(__file__).resolve().parent.parent
    where = "unknown"
    if frames:
        frame = frames[-1]
        path = Path(frame.filename)
        shown = path.relative_to(root) if path.is_relative_to(root) else path
        where = f"{shown}:{frame.lineno} in {frame.name}"
    return {"error": f"{type(error).__name__}: {error}", "where": where,
            "traceback": "".join(traceback.format_exception(error))}


def _config_dict(config: Config) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in vars(config).items()}


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, spec)


def _line_update(fig: Mapping[str, Any]) -> str:
    parts = [f"{case} {_fmt(row['ratio'])}x ({row['seconds_b'] * 1e3:.1f} -> "
             f"{row['seconds_a'] * 1e3:.1f} ms; est {row['decay']['est']}, fest "
             f"{row['decay']['fest']})" for case, row in fig.items()]
    return (f"{TITLES['update_time']} (goal <= 0.5; each at its fastest decay of those timed): "
            + "; ".join(parts))


def _line_lazy(fig: Mapping[str, Any], config: Config) -> str:
    missing = "--decay eager" if config.decay == "eager" else "no lazy decay yet"
    parts = []
    for case, row in fig.items():
        ratio = f"n/a ({missing})" if row["ratio"] is None else f"{row['ratio']:.2g}x"
        parts.append(f"{case} (size {row['size']}) {ratio}, eager {row['eager_seconds'] * 1e3:.2f}"
                     " ms")
    return f"{TITLES['lazy_decay']} (goal: lazy flat in size): " + "; ".join(parts)


def _line_size(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{case} {row['ratio_units']:.2f}x units ({row['est_units']} / {row['fest_units']}),"
             f" {row['ratio_bytes']:.2f}x bytes ({row['est_bytes'] / 2**20:.2f} / "
             f"{row['fest_bytes'] / 2**20:.2f} MiB)" for case, row in fig.items()]
    return (f"{TITLES['size_distractors']} (goal at k=128: >= 10; optimal taxi policy, "
            f"epsilon 0.1, max_steps {config.size_max_steps}, {config.size_episodes} episodes): "
            + "; ".join(parts))


def _line_env(row: Mapping[str, Any]) -> str:
    return (f"{TITLES['env_steps']} (goal >= 1): {_fmt(row['ratio'])}x "
            f"({_fmt(row['fest_steps_per_second'], ',.0f')} vs "
            f"{_fmt(row['gymnasium_steps_per_second'], ',.0f')} steps/s)")


def _line_vi(row: Mapping[str, Any]) -> str:
    if row["ratio"] is None:
        return f"{TITLES['value_iteration']}: n/a (pymdptoolbox not installed)"
    return (f"{TITLES['value_iteration']} on a {row['states']}-state MDP "
            f"(goal <= 1): {row['ratio']:.2f}x ({row['seconds_a'] * 1e3:.1f} vs "
            f"{row['seconds_b'] * 1e3:.1f} ms; both to max |V-V*| <= {row['target_error']:g}: "
            f"fest theta={row['fest_theta']:.3g}, {row['fest_iterations']} sweeps, error "
            f"{row['fest_error']:.2g}; pymdptoolbox epsilon={row['pymdptoolbox_epsilon']:.3g}, "
            f"{row['pymdptoolbox_iterations']} sweeps, error {row['pymdptoolbox_error']:.2g})")


def _line_agents(fig: Mapping[str, Any]) -> str:
    from fest.structures.est import ExtendedSequenceTree
    from fest.structures.factored_est import FactoredEST

    parts = [f"{m} {row['episodes_per_second']:.1f} episodes/s ({row['steps_per_second']:,.0f} "
             f"steps/s, {row['steps']} steps)" for m, row in fig.items()]
    return (
        f"{TITLES['agent_episodes']}, {next(iter(fig.values()))['episodes']} episodes, "
        "lambda_=0, "
        f"max_steps {next(iter(fig.values()))['max_steps']} "
        f"(decay est={_default_decay(ExtendedSequenceTree)}, "
        f"fest={_default_decay(FactoredEST)}): " + "; ".join(parts))


def _line_memory(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{m} {row['peak_rss_mib']:.1f} MiB (run peak {row['traced_peak_mib']:.2f}, "
             f"kept {row['traced_kept_mib']:.2f} MiB)" for m, row in fig.items()]
    return (f"{TITLES['memory']}: peak RSS of a child python running {config.memory_episodes} "
            "taxi episodes "
            "(none = imports only; run peak / kept = tracemalloc during / after the run): "
            + "; ".join(parts))


def _repeats(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < MIN_REPEATS:
        raise argparse.ArgumentTypeError(f"must be an integer >= {MIN_REPEATS}, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``fest bench`` to ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--quick", "--out", "b.json", "--only", "env_steps"])
    >>> args.quick, args.out, args.repeats, args.decay, args.only
    (True, PosixPath('b.json'), 5, 'auto', ['env_steps'])
    """
    from fest.cli import count  # lazy: fest.cli imports this module

    parser.add_argument("--quick", action="store_true",
                        help="every figure tiny (seconds; for tests, the numbers mean little)")
    parser.add_argument("--out", type=Path, default=Path("data", "bench.json"), metavar="FILE",
                        help="the JSON results file (default: data/bench.json)")
    parser.add_argument("--profile-out", type=Path, default=None, metavar="FILE",
                        help="the cProfile listings (default: <out stem>_profile.txt)")
    parser.add_argument("--repeats", type=_repeats, default=MIN_REPEATS, metavar="N",
                        help=f"interleaved repetitions per comparison (>= {MIN_REPEATS})")
    parser.add_argument("--seed", type=count(0), default=0, help="master seed (default: 0)")
    parser.add_argument("--decay", choices=DECAY_CHOICES, default="auto",
                        help="decay of the structures of figures 1-3: auto (default) times "
                             "every decay a structure has (figure 1 compares the faster), eager "
                             "never uses lazy decay, lazy only lazy (refused where missing)")
    parser.add_argument("--only", nargs="+", choices=FIGURES, default=None, metavar="FIGURE",
                        help=f"measure only these figures (of {', '.join(FIGURES)})")


def main(args: argparse.Namespace) -> int:
    """Run ``fest bench`` with parsed arguments (:func:`add_arguments`).

    Returns
    -------
    int
        0, or 1 when a figure failed (its line says why; the others were measured).

    Raises
    ------
    InvalidSettingsError
        If ``repeats`` or ``seed`` is out of range, or ``--decay lazy`` is asked for where
        a structure has no lazy decay.
    """
    make = Config.quick if args.quick else Config
    results = run_bench(make(repeats=args.repeats, seed=args.seed, decay=args.decay),
                        out=args.out, profile_out=args.profile_out, only=args.only)
    return 1 if results["failures"] else 0
