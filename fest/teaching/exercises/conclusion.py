"""Exercise checks of the conclusion notebook (14): memory in two units, runs locked in."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from fest.errors import InvalidSettingsError
from fest.teaching.exercises.base import Case, Verdict, check_function

__all__ = ["check_locked_in_fn", "check_smaller_share"]

#: What the lock-in exercise calls a longer path: this many steps above the shortest one.
EXTRA = 2
#: The episodes at the end of a curve that the lock-in exercise looks at.
LAST = 10


def _run_means(results: pd.DataFrame, reading: str, domain: str, method: str, metric: str,
               first: int) -> pd.Series:
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & (results["method"] == method) & (results["episode"] >= first)]
    return rows.groupby("run")[metric].mean()


def _shares(results: pd.DataFrame, reading: str, domain: str, first: int) -> tuple[float, ...]:
    out = []
    for metric in ("tree_size", "tree_bytes"):
        est = _run_means(results, reading, domain, "est", metric, first)
        fest = _run_means(results, reading, domain, "fest", metric, first)
        fest = fest.reindex(est.index)
        out.append(float((fest < est).mean()))
    return tuple(out)


def check_smaller_share(results: pd.DataFrame, reading: str, domain: str,
                        answer: object) -> Verdict:
    """Exercise: in what share of the paired runs is factored-EST's structure smaller than
    EST's, in units and in bytes (a pair, units first)?

    Per run, the mean of ``tree_size`` (units) and of ``tree_bytes`` (bytes) over episodes 2
    to the end, for ``method == "fest"`` and ``"est"`` of ``reading`` and ``domain``; run i of
    one method is compared with run i of the other. The reference is computed from
    ``results`` with pandas.

    Raises
    ------
    InvalidSettingsError
        If ``results`` has no EST or factored-EST rows of ``reading`` and ``domain``.
    """
    name = "smaller share"
    expected = _shares(results, reading, domain, 2)
    if any(np.isnan(v) for v in expected):
        raise InvalidSettingsError(f"no EST and factored-EST results of {reading}/{domain}")
    try:
        got = tuple(float(v) for v in answer)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected a pair (share in units, share in bytes), got "
                       f"{answer!r}", "two numbers between 0 and 1, units first")
    if len(got) != 2:
        return Verdict(name, False, f"expected two shares, got {len(got)} numbers",
                       "a pair: (share in units, share in bytes)")
    if np.allclose(got, expected, atol=1e-9):
        return Verdict(name, True, f"the shares of {reading} runs on {domain} in which "
                       "factored-EST is smaller, in units and in bytes")
    runs = results.loc[(results["reading"] == reading) & (results["domain"] == domain),
                       "run"].nunique()
    hint = ("per run, average each metric over episodes 2 to the end for both methods, then "
            "count the runs in which factored-EST's mean is below EST's")
    if np.allclose(got, expected[::-1], atol=1e-9):
        hint = "units first, then bytes: the pair is the other way round"
    elif np.allclose(got, _shares(results, reading, domain, 1), atol=1e-9):
        hint = "episode 1 runs with an empty tree: leave it out (episodes 2 to the end)"
    elif np.allclose(got, [1 - v for v in expected], atol=1e-9):
        hint = "that is the share in which EST is the smaller one"
    elif np.allclose(got, [v * runs for v in expected], atol=1e-9):
        hint = f"a share, not a count: divide by the number of runs ({runs})"
    return Verdict(name, False, f"({got[0]:.4g}, {got[1]:.4g}) are not the shares of runs in "
                   "which factored-EST is smaller", hint)


def _locked(steps: np.ndarray, shortest: float, *, centre: Callable = np.median,
            last: int | None = LAST, extra: float = EXTRA, strict: bool = False) -> tuple:
    window = steps if last is None else steps[:, -last:]
    typical = centre(window, axis=1)
    hit = typical > shortest + extra if strict else typical >= shortest + extra
    return tuple(bool(v) for v in hit)


def _read_flags(out: object, case: Case) -> tuple:
    flags = np.asarray(out).ravel() if out is not None else np.array([])
    if flags.size != len(case.expected) or flags.dtype.kind not in "bi":
        raise ValueError(f"expected one True or False per run ({len(case.expected)} runs), "
                         f"got {out!r}")
    return tuple(bool(v) for v in flags)


def check_locked_in_fn(locked_in: Callable[[np.ndarray, float], object], n_cases: int = 20,
                       seed: int = 0) -> Verdict:
    """Exercise: write ``locked_in(steps, shortest)``: for a matrix of steps (one row per run,
    one column per episode), one True or False per run, True when the run's median number of
    steps over its last 10 episodes is at least the shortest path plus 2.

    The check runs it on ``n_cases`` seeded random sets of learning curves that end near the
    shortest path, a little above it or well above it. The rule is the one
    ``docs/claims.md`` reports as "locked in".

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    if not isinstance(n_cases, int) or isinstance(n_cases, bool) or n_cases < 1:
        raise InvalidSettingsError(f"n_cases must be an integer >= 1, got {n_cases!r}")
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n_cases):
        runs, episodes = int(rng.integers(4, 9)), int(rng.integers(14, 30))
        shortest = int(rng.integers(8, 20))
        # each run settles at the shortest path plus 0-4 steps, with spikes now and then
        settle = rng.integers(0, 5, size=(runs, 1))
        decay = 60 * 0.6 ** np.arange(episodes)
        spikes = rng.integers(0, 12, size=(runs, episodes)) * (rng.random((runs, episodes)) < 0.2)
        steps = (shortest + settle + decay + spikes).round()
        steps[:, :2] += rng.integers(0, 200, size=(runs, 2))
        expected = _locked(steps, shortest)
        cases.append(Case(f"random curves {i + 1} (shortest path {shortest})",
                          (steps.copy(), float(shortest)), expected, {
                              "the median, not the mean: one spike must not lock a run in":
                                  _locked(steps, shortest, centre=np.mean),
                              "at least the shortest path + 2: a median of exactly that counts":
                                  _locked(steps, shortest, strict=True),
                              "a longer path is the shortest path plus 2 steps or more":
                                  _locked(steps, shortest, extra=0),
                              "only the last 10 episodes: the first ones are still learning":
                                  _locked(steps, shortest, last=None),
                          }))
    return check_function(
        "locked in", lambda steps, shortest: locked_in(steps.copy(), shortest), cases,
        usage="call it as locked_in(steps, shortest) and return one True/False per run",
        read=_read_flags, what="the runs locked in on a longer path",
        otherwise="none of the usual slips explains it: work one run of a small matrix by hand",
        passed=f"the runs locked in on a longer path, on {n_cases} sets of curves",
        student=locked_in)
