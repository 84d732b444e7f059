"""The measures of ``fest bench``, each with its goal, measured one after the other.

Every comparison is a ratio of two implementations doing the same work in the same process,
timed by :mod:`fest.bench.harness`. Measures (keys of ``results["measures"]``, in
:data:`MEASURES` order; their goals in :data:`GOALS`):

``update_time``
    F-EST / EST wall time of UPDATE-TREE (Alg. 5) replaying the same recorded episodes on taxi
    and room, for ``decay_every="episode"`` and ``"history"`` (Table 4.1 otherwise), each
    structure at its fastest decay (``--decay-mode auto``: every decay it has is timed, the faster
    is compared) or at the one ``--decay-mode`` names. A cProfile of the compared replays goes to
    the profile file, not the console.
``lazy_decay``
    Lazy / eager time of one ``update()`` at 10^3, 10^4, 10^5 stored units (synthetic
    random-walk histories added until ``size()`` reaches the target); "n/a" where
    ``--decay-mode eager`` is asked for, but the eager times are measured.
``size_distractors``
    EST size / F-EST size (units, and deep bytes by :func:`fest.bench.harness.deep_sizeof`)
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
    Deep bytes per unit of EST and F-EST on taxi and room after the same learning episodes
    (and the bytes of their packed copies, :mod:`fest.structures.packed`).
``bytes_vs_units``
    F-EST/EST in deep bytes against F-EST/EST in units on coffee, taxi, room and distractors
    (and in the bytes of the packed copies).

A measure that raises does not stop the others (:func:`run_bench`).

``Config.decay_mode`` (``--decay-mode``) chooses the decay mode of the structures the bench builds
(measures 1-3). The learners of measure 6 and ``memory`` are made by
:func:`fest.learning.methods.make_structure` with the learners' default decay (lazy), which
measure 6 records.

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

from fest.bench.config import LEARNER_SETTINGS, Config, Goal
from fest.bench.harness import machine_info
from fest.bench.structures import (
    BYTES_PER_UNIT_GOAL,
    BYTES_VS_UNITS_GOAL,
    LAZY_DECAY_GOAL,
    SIZE_DISTRACTORS_GOAL,
    UPDATE_TIME_GOAL,
    measure_bytes_per_unit,
    measure_bytes_vs_units,
    measure_lazy_decay,
    measure_size_distractors,
    measure_update_time,
)
from fest.bench.throughput import (
    ENV_STEPS_GOAL,
    TRAINING_GOAL,
    VALUE_ITERATION_GOAL,
    measure_agent_episodes,
    measure_env_steps,
    measure_memory,
    measure_training,
    measure_value_iteration,
)
from fest.errors import UnknownNameError

__all__ = ["GOALS", "MEASURES", "PROFILED", "TITLES", "run_bench"]

#: Keys of ``results["measures"]``, in the order they are measured and printed.
MEASURES = ("update_time", "lazy_decay", "size_distractors", "env_steps", "value_iteration",
           "agent_episodes", "memory", "training", "bytes_per_unit", "bytes_vs_units")
#: How each measure's printed line starts (also its line when it fails).
TITLES = {"update_time": "1 update time F-EST/EST", "lazy_decay": "2 lazy/eager update time",
          "size_distractors": "3 EST/F-EST size on distractors",
          "env_steps": "4 env steps/s fest taxi / gymnasium Taxi-v4",
          "value_iteration": "5 value iteration time fest/pymdptoolbox",
          "agent_episodes": "6 agent throughput on taxi", "memory": "memory",
          "training": "7 training steps/s on taxi / gymnasium Taxi-v4 raw steps/s",
          "bytes_per_unit": "8 packed bytes per unit",
          "bytes_vs_units": "9 F-EST/EST packed bytes vs units"}
#: The sections of the profile file that show where the time or memory of a measure goes.
PROFILED = {"update_time": "=== fest UPDATE-TREE, ### <case>: F-EST/EST update time",
            "training": "=== <method> training",
            "bytes_per_unit": "### where the bytes go, ### would a struct-of-arrays layout, "
                              "### packed copies",
            "bytes_vs_units": "### F-EST/EST, units against bytes"}
#: The goal of each measure; None for a measure without one (a throughput, a footprint).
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
    """Measure the measures of :data:`MEASURES` and check each against its goal.

    A measure that raises does not stop the others: ``results["measures"][key]`` is None and
    ``results["failures"][key]`` holds the error, the innermost place it was raised
    (``file:line in function``) and the traceback.

    Parameters
    ----------
    config : Config
    only : iterable of str, optional
        Keys of :data:`MEASURES` to measure (in :data:`MEASURES` order); default all.
    profile : text stream, optional
        Receives the profiles of :data:`PROFILED` (cProfile listings of ``update_time`` and
        ``training``, the objects and bytes of the structures); default discarded.
    report : callable (key, results), optional
        Called after each measure with its key and the results so far (to print it).
    machine : mapping, optional
        :func:`fest.bench.harness.machine_info` of this process, if the caller has it.

    Returns
    -------
    dict
        ``{"machine", "config", "learner_settings", "measures", "failures", "goals",
        "measure_seconds", "bench_seconds"}``; ``goals[key]`` is ``{"goal": text, "met":
        True | False | None}`` (None: no goal, a failed measure or an n/a value).

    Raises
    ------
    UnknownNameError
        If ``only`` names a measure that does not exist (before any work).
    """
    wanted = MEASURES if only is None else tuple(only)
    unknown = sorted(set(wanted) - set(MEASURES))
    if unknown:
        raise UnknownNameError(f"unknown measure(s) {unknown}; expected some of {list(MEASURES)}")
    profile = io.StringIO() if profile is None else profile
    measures: dict[str, Callable[[], Any]] = {
        "update_time": lambda: measure_update_time(config, profile),
        "lazy_decay": lambda: measure_lazy_decay(config),
        "size_distractors": lambda: measure_size_distractors(config),
        "env_steps": lambda: measure_env_steps(config),
        "value_iteration": lambda: measure_value_iteration(config),
        "agent_episodes": lambda: measure_agent_episodes(config),
        "memory": lambda: measure_memory(config),
        "training": lambda: measure_training(config, profile),
        "bytes_per_unit": lambda: measure_bytes_per_unit(config, profile),
        "bytes_vs_units": lambda: measure_bytes_vs_units(config),
    }
    results: dict[str, Any] = {
        "machine": dict(machine_info() if machine is None else machine),
        "config": {k: list(v) if isinstance(v, tuple) else v for k, v in vars(config).items()},
        "learner_settings": LEARNER_SETTINGS.to_dict(), "measures": {}, "failures": {},
        "goals": {}, "measure_seconds": {}}
    start = time.perf_counter()
    for key in (k for k in MEASURES if k in wanted):
        begin = time.perf_counter()
        goal = GOALS[key]
        try:
            measure = measures[key]()
            met = None if goal is None else goal.met(measure)
        except Exception as error:  # one broken measure must not hide the others
            measure, met = None, None
            results["failures"][key] = _failure(error)
        results["measures"][key] = measure
        results["goals"][key] = {"goal": None if goal is None else goal.text, "met": met}
        results["measure_seconds"][key] = time.perf_counter() - begin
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
