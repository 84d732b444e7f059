"""The figures of ``fest bench``, each with its goal, measured one after the other.

Every comparison is a ratio of two implementations doing the same work in the same process,
timed by :mod:`fest.experiments.timing`. Figures (keys of ``results["figures"]``, in
:data:`FIGURES` order; their goals in :data:`GOALS`):

``update_time``
    F-EST / EST wall time of UPDATE-TREE (Alg. 5) replaying the same recorded episodes on taxi
    and room, for ``decay_every="episode"`` and ``"history"`` (Table 4.1 otherwise), each
    structure at its fastest decay (``--decay auto``: every decay it has is timed, the faster
    is compared) or at the one ``--decay`` names. A cProfile of the compared replays goes to
    the profile file, not the console.
``lazy_decay``
    Lazy / eager time of one ``update()`` at 10^3, 10^4, 10^5 stored units (synthetic
    random-walk histories added until ``size()`` reaches the target); "n/a" where
    ``--decay eager`` is asked for, but the eager times are measured.
``size_distractors``
    EST size / F-EST size (units, and deep bytes by :func:`fest.experiments.timing.deep_sizeof`)
    on distractors with k = 0, 8, 32, 128, EST, F-EST and F-EST with delta-coded start states
    fed the same episodes of an epsilon-greedy optimal base policy, and at k = 128 also the
    first episodes of a Q(0) learner; also the size after each episode and the UPDATE-TREE
    time of the same replay, per episode, with eager and with lazy decay (notebook 10 plots
    them). The goal is on the delta-coded store at the largest k, both workloads.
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
``training``
    Training steps per second of the Q, EST and F-EST learners on taxi ("working" reading,
    structure updates included) over the raw ``step`` rate of Gymnasium's unwrapped Taxi-v4
    with random actions, in the same process, interleaved; each method against its own bound.
``bytes_per_unit``
    Deep bytes per unit of EST and F-EST on taxi and room after the same learning episodes.
``bytes_vs_units``
    F-EST/EST in deep bytes against F-EST/EST in units on coffee, taxi, room and distractors.

A figure that raises does not stop the others (:func:`run_bench`).

``Config.decay`` (``--decay``) chooses the decay of the structures the bench builds itself
(figures 1-3). The learners of figure 6 and ``memory`` are made by
:func:`fest.learning.agents.make_structure` with the learners' default decay (lazy), which
figure 6 records.

Settings that differ from Table 4.1 are named in the output: the learners run with
``lambda_=0`` (one-step Q, Alg. 3) because Watkins Q(0.9) episodes on taxi do not terminate
within 10,000 steps at the moment (docs/ambiguities.md).
"""

from __future__ import annotations

import io
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from fest.errors import UnknownNameError
from fest.experiments.benchmarks_base import LEARNER_SETTINGS, Config, Goal
from fest.experiments.benchmarks_structures import (
    BYTES_PER_UNIT_GOAL,
    BYTES_VS_UNITS_GOAL,
    LAZY_DECAY_GOAL,
    SIZE_DISTRACTORS_GOAL,
    UPDATE_TIME_GOAL,
    figure_bytes_per_unit,
    figure_bytes_vs_units,
    figure_lazy_decay,
    figure_size_distractors,
    figure_update_time,
)
from fest.experiments.benchmarks_throughput import (
    ENV_STEPS_GOAL,
    TRAINING_GOAL,
    VALUE_ITERATION_GOAL,
    figure_agent_episodes,
    figure_env_steps,
    figure_memory,
    figure_training,
    figure_value_iteration,
)
from fest.experiments.timing import machine_info

__all__ = ["FIGURES", "GOALS", "PROFILED", "TITLES", "run_bench"]

#: Keys of ``results["figures"]``, in the order they are measured and printed.
FIGURES = ("update_time", "lazy_decay", "size_distractors", "env_steps", "value_iteration",
           "agent_episodes", "memory", "training", "bytes_per_unit", "bytes_vs_units")
#: How each figure's printed line starts (also its line when it fails).
TITLES = {"update_time": "1 update time F-EST/EST", "lazy_decay": "2 lazy/eager update time",
          "size_distractors": "3 EST/F-EST size on distractors",
          "env_steps": "4 env steps/s fest taxi / gymnasium Taxi-v4",
          "value_iteration": "5 value iteration time fest/pymdptoolbox",
          "agent_episodes": "6 agent throughput on taxi", "memory": "memory",
          "training": "7 training steps/s on taxi / gymnasium Taxi-v4 raw steps/s",
          "bytes_per_unit": "8 deep bytes per unit", "bytes_vs_units": "9 F-EST/EST bytes vs units"}
#: The sections of the profile file that show where the time or memory of a figure goes.
PROFILED = {"update_time": "=== fest UPDATE-TREE, ### <case>: F-EST/EST update time",
            "training": "=== <method> training",
            "bytes_per_unit": "### where the bytes go, ### would a struct-of-arrays layout",
            "bytes_vs_units": "### F-EST/EST, units against bytes"}
#: The goal of each figure; None for a figure without one (a throughput, a footprint).
GOALS: dict[str, Goal | None] = {
    "update_time": UPDATE_TIME_GOAL, "lazy_decay": LAZY_DECAY_GOAL,
    "size_distractors": SIZE_DISTRACTORS_GOAL, "env_steps": ENV_STEPS_GOAL,
    "value_iteration": VALUE_ITERATION_GOAL, "agent_episodes": None, "memory": None,
    "training": TRAINING_GOAL, "bytes_per_unit": BYTES_PER_UNIT_GOAL,
    "bytes_vs_units": BYTES_VS_UNITS_GOAL}


def run_bench(config: Config, only: Iterable[str] | None = None,
              profile: io.TextIOBase | None = None,
              report: Callable[[str, Mapping[str, Any]], None] | None = None,
              machine: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Measure the figures of :data:`FIGURES` and check each against its goal.

    A figure that raises does not stop the others: ``results["figures"][key]`` is None and
    ``results["failures"][key]`` holds the error, the innermost place it was raised
    (``file:line in function``) and the traceback.

    Parameters
    ----------
    config : Config
    only : iterable of str, optional
        Keys of :data:`FIGURES` to measure (in :data:`FIGURES` order); default all.
    profile : text stream, optional
        Receives the profiles of :data:`PROFILED` (cProfile listings of ``update_time`` and
        ``training``, the objects and bytes of the structures); default discarded.
    report : callable (key, results), optional
        Called after each figure with its key and the results so far (to print it).
    machine : mapping, optional
        :func:`fest.experiments.timing.machine_info` of this process, if the caller has it.

    Returns
    -------
    dict
        ``{"machine", "config", "learner_settings", "figures", "failures", "goals",
        "figure_seconds", "bench_seconds"}``; ``goals[key]`` is ``{"goal": text, "met":
        True | False | None}`` (None: no goal, a failed figure or an n/a value).

    Raises
    ------
    UnknownNameError
        If ``only`` names a figure that does not exist (before any work).
    """
    wanted = FIGURES if only is None else tuple(only)
    unknown = sorted(set(wanted) - set(FIGURES))
    if unknown:
        raise UnknownNameError(f"unknown figure(s) {unknown}; expected some of {list(FIGURES)}")
    profile = io.StringIO() if profile is None else profile
    measures: dict[str, Callable[[], Any]] = {
        "update_time": lambda: figure_update_time(config, profile),
        "lazy_decay": lambda: figure_lazy_decay(config),
        "size_distractors": lambda: figure_size_distractors(config),
        "env_steps": lambda: figure_env_steps(config),
        "value_iteration": lambda: figure_value_iteration(config),
        "agent_episodes": lambda: figure_agent_episodes(config),
        "memory": lambda: figure_memory(config),
        "training": lambda: figure_training(config, profile),
        "bytes_per_unit": lambda: figure_bytes_per_unit(config, profile),
        "bytes_vs_units": lambda: figure_bytes_vs_units(config),
    }
    results: dict[str, Any] = {
        "machine": dict(machine_info() if machine is None else machine),
        "config": {k: list(v) if isinstance(v, tuple) else v for k, v in vars(config).items()},
        "learner_settings": LEARNER_SETTINGS.to_dict(), "figures": {}, "failures": {},
        "goals": {}, "figure_seconds": {}}
    start = time.perf_counter()
    for key in (k for k in FIGURES if k in wanted):
        begin = time.perf_counter()
        goal = GOALS[key]
        try:
            figure = measures[key]()
            met = None if goal is None else goal.met(figure)
        except Exception as error:  # one broken figure must not hide the others
            figure, met = None, None
            results["failures"][key] = _failure(error)
        results["figures"][key] = figure
        results["goals"][key] = {"goal": None if goal is None else goal.text, "met": met}
        results["figure_seconds"][key] = time.perf_counter() - begin
        if report is not None:
            report(key, results)
    results["bench_seconds"] = time.perf_counter() - start
    return results


def _failure(error: BaseException) -> dict[str, str]:
    """The error, the innermost frame that raised it (file:line in function), the traceback."""
    frames = traceback.extract_tb(error.__traceback__)
    root = Path(__file__).resolve().parents[2]  # the folder that holds the fest package
    where = "unknown"
    if frames:
        frame = frames[-1]
        path = Path(frame.filename)
        shown = path.relative_to(root) if path.is_relative_to(root) else path
        where = f"{shown}:{frame.lineno} in {frame.name}"
    return {"error": f"{type(error).__name__}: {error}", "where": where,
            "traceback": "".join(traceback.format_exception(error))}
