"""How far a sequence learner's runs stay from the optimum: the runs that lock in on a longer
stored path.

A sequence learner (EST, Factored-EST: Alg. 4, 13) stores the best path of each episode and,
from the next episode on, mostly replays it: while a stored sequence is followed, factored
epsilon-greedy (Alg. 14) is not consulted, so a path stored from the first delivery can be
replayed for the rest of a run even when it is longer than the optimum. :func:`lock_in_table`
measures that on a results table (:func:`fest.experiments.runs.run`, the committed
``results/full/results.csv.gz``) against the optimal number of steps of the domain
(:func:`fest.report.figures.optimal_steps`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from fest.checks import check_real
from fest.errors import InvalidSettingsError, UnknownNameError
from fest.experiments.stats import episode_matrix
from fest.report.claims.rules.optimal import first_near_optimal, locked_in

__all__ = ["lock_in_runs", "lock_in_table"]


def lock_in_table(results: pd.DataFrame, reading: str, domain: str, methods: Sequence[str],
                  optimum: float) -> pd.DataFrame:
    """How the runs of each method stay above ``optimum``: one row per method.

    Episode 1 runs before anything is stored (docs/ambiguities.md#first-episode) and is left
    out of every column but "runs".

    Parameters
    ----------
    results : pandas.DataFrame
        A results table with the columns ``reading, domain, method, run, episode, steps,
        active_steps``, at least 2 episodes per run.
    reading, domain : str
        The curves to read.
    methods : sequence of str
        Methods in ``results`` (one row each, in this order).
    optimum : float
        The optimal steps of ``domain`` (:func:`fest.report.figures.optimal_steps`), > 0.

    Returns
    -------
    pandas.DataFrame
        Indexed by method, with the columns

        - ``runs``;
        - ``never near optimal``: runs with no episode >= 2 at most 1.25 x ``optimum``
          (:func:`fest.report.claims.first_near_optimal`);
        - ``locked in``: runs whose median steps over the last 10 episodes are at least
          ``optimum`` + 2 (:func:`fest.report.claims.rules.optimal.locked_in`);
        - ``share chosen by the tree``: the steps of episodes >= 2 that the structure chose
          (``active_steps``), over all their steps;
        - ``share repeating episode 2``: the episodes >= 2 of a run that take exactly as many
          steps as its episode 2 (the first replay of a stored path);
        - ``runs ever shorter than episode 2``: runs with an episode >= 3 shorter than their
          episode 2;
        - ``share of episodes with a step not chosen by the tree``: the episodes >= 2 in which
          the structure did not choose every step (the learner's own epsilon-greedy did).

    Raises
    ------
    UnknownNameError
        If a method has no rows for ``reading`` and ``domain``.
    InvalidSettingsError
        If ``optimum`` is not a positive number or the runs have fewer than 2 episodes.

    Examples
    --------
    >>> table = pd.DataFrame({"reading": "r", "domain": "d", "method": "est",
    ...                       "run": [0] * 3 + [1] * 3, "episode": [1, 2, 3] * 2,
    ...                       "steps": [90, 19, 19, 70, 16, 15],
    ...                       "active_steps": [0, 19, 19, 0, 15, 15]})
    >>> lock_in_table(table, "r", "d", ["est"], 15).loc["est"].round(2).tolist()
    [2.0, 1.0, 1.0, 0.99, 0.75, 1.0, 0.25]
    """
    if check_real("optimum", optimum, low=0.0) == 0:
        raise InvalidSettingsError(f"optimum must be > 0, got {optimum!r}")
    rows = {}
    for method in methods:
        steps = episode_matrix(results, reading, domain, method, "steps")
        if steps is None:
            raise UnknownNameError(f"no results for {reading}/{domain}/{method}")
        if steps.shape[1] < 2:
            raise InvalidSettingsError(
                f"{reading}/{domain}/{method} has {steps.shape[1]} episode per run; "
                "lock-in needs at least 2")
        active = episode_matrix(results, reading, domain, method, "active_steps")
        later = steps[:, 1:]
        rows[method] = {
            "runs": steps.shape[0],
            "never near optimal": int(np.isnan(first_near_optimal(steps, optimum)).sum()),
            "locked in": int(locked_in(steps, optimum).sum()),
            "share chosen by the tree": float(active[:, 1:].sum() / later.sum()),
            "share repeating episode 2": float((later == later[:, :1]).mean()),
            "runs ever shorter than episode 2":
                int((later[:, 1:] < later[:, :1]).any(axis=1).sum()),
            "share of episodes with a step not chosen by the tree":
                float((active[:, 1:] < later).mean()),
        }
    return pd.DataFrame.from_dict(rows, orient="index")


def lock_in_runs(results: pd.DataFrame, reading: str, domain: str, method: str,
                 optimum: float) -> pd.DataFrame:
    """One row per run of ``method``: how its steps after the first stored path compare with
    ``optimum`` (the per-run view of :func:`lock_in_table`).

    Parameters
    ----------
    results, reading, domain, optimum
        As in :func:`lock_in_table`.
    method : str

    Returns
    -------
    pandas.DataFrame
        Indexed by run, with the columns ``episode 2`` (the steps of the first replay),
        ``median of the last 10`` (steps), ``locked in`` (bool,
        :func:`fest.report.claims.rules.optimal.locked_in`) and ``first near-optimal episode``
        (:func:`fest.report.claims.first_near_optimal`, NaN for never).

    Raises
    ------
    UnknownNameError, InvalidSettingsError
        As :func:`lock_in_table`.

    Examples
    --------
    >>> table = pd.DataFrame({"reading": "r", "domain": "d", "method": "est",
    ...                       "run": [0] * 3 + [1] * 3, "episode": [1, 2, 3] * 2,
    ...                       "steps": [90, 19, 19, 70, 16, 15],
    ...                       "active_steps": [0, 19, 19, 0, 15, 15]})
    >>> lock_in_runs(table, "r", "d", "est", 15)["locked in"].tolist()
    [True, False]
    """
    lock_in_table(results, reading, domain, [method], optimum)  # checks the arguments
    steps = episode_matrix(results, reading, domain, method, "steps")
    assert steps is not None  # lock_in_table refuses a missing curve
    return pd.DataFrame({
        "episode 2": steps[:, 1],
        "median of the last 10": np.median(steps[:, -10:], axis=1),
        "locked in": locked_in(steps, optimum),
        "first near-optimal episode": first_near_optimal(steps, optimum),
    }).rename_axis("run")
