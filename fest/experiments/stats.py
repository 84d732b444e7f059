"""Statistics of results tables: curves as arrays, bootstrap bands and intervals over runs.

Every interval is a percentile bootstrap over runs (rows): runs are resampled with
replacement and the statistic recomputed on each resample; the randomness comes from a
``numpy.random.Generator`` passed in, so the same seed gives the same interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from fest.checks import check_int
from fest.errors import InvalidSettingsError, UnknownNameError

__all__ = ["N_BOOT", "Interval", "bootstrap_band", "bootstrap_means", "diff_ci",
           "episode_matrix", "mean_ci", "moving_average", "paired_diff_ci", "paired_ratio_ci",
           "per_run_mean", "percentile_interval", "ratio_ci", "resample_means"]

#: Bootstrap resamples of the claims' intervals.
N_BOOT = 2000


def bootstrap_band(values: np.ndarray, rng: np.random.Generator, level: float = 0.95,
                   n_boot: int = 2000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs and a percentile bootstrap confidence band of it, per column.

    Runs (rows) are resampled with replacement ``n_boot`` times; the band is the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` percentiles (numpy's linear interpolation)
    of the resampled means. Columns share the resampled rows, so a band is the band of a
    whole curve's runs.

    Parameters
    ----------
    values : ndarray, shape (runs, episodes)
    rng : numpy.random.Generator
        The resampling randomness (seeded by the caller: same seed, same band).
    level : float
        Coverage in (0, 1).
    n_boot : int
        Number of resamples, >= 1.

    Returns
    -------
    mean, low, high : ndarray, shape (episodes,)

    Raises
    ------
    InvalidSettingsError
        If ``values`` is not a non-empty finite 2-d array, or ``level`` / ``n_boot`` is out
        of range.

    Examples
    --------
    >>> mean, low, high = bootstrap_band(np.array([[1.0, 2.0], [3.0, 2.0]]),
    ...                                  np.random.default_rng(0))
    >>> mean.tolist(), bool(low[0] >= 1 and high[0] <= 3), [float(low[1]), float(high[1])]
    ([2.0, 2.0], True, [2.0, 2.0])
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.size == 0 or not np.isfinite(values).all():
        raise InvalidSettingsError(
            f"values must be a non-empty finite array of shape (runs, episodes), got shape "
            f"{values.shape}")
    if not 0 < level < 1:
        raise InvalidSettingsError(f"level must be in (0, 1), got {level!r}")
    check_int("n_boot", n_boot, minimum=1)
    means = bootstrap_means(values, rng, n_boot)
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(means, [tail, 100 - tail], axis=0)
    return values.mean(axis=0), low, high


def bootstrap_means(values: np.ndarray, rng: np.random.Generator, n_boot: int) -> np.ndarray:
    """Column means of ``n_boot`` resamples of the rows of ``values`` (with replacement).

    Resample ``b`` draws ``rng.integers(0, runs, size=(n_boot, runs))[b]``; every column of
    one resample uses the same rows.

    Parameters
    ----------
    values : ndarray, shape (runs, columns)
    rng : numpy.random.Generator
    n_boot : int

    Returns
    -------
    ndarray, shape (n_boot, columns)

    Examples
    --------
    >>> means = bootstrap_means(np.array([[1.0, 5.0], [3.0, 5.0]]), np.random.default_rng(0), 4)
    >>> means.shape, set(means[:, 0]) <= {1.0, 2.0, 3.0}, means[:, 1].tolist()
    ((4, 2), True, [5.0, 5.0, 5.0, 5.0])
    """
    n = values.shape[0]
    picks = rng.integers(0, n, size=(n_boot, n))
    # counts[b, i]: how often resample b drew run i; the resampled means are counts @ values / n
    counts = np.zeros((n_boot, n))
    np.add.at(counts, (np.arange(n_boot)[:, None], picks), 1.0)
    return counts @ values / n


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average of each row: column e is the mean of columns e-window+1..e.

    The first ``window - 1`` columns average the columns available so far.

    Raises
    ------
    InvalidSettingsError
        If ``window`` is not an integer >= 1.

    Examples
    --------
    >>> moving_average(np.array([[1.0, 3.0, 5.0, 7.0]]), 2).tolist()
    [[1.0, 2.0, 4.0, 6.0]]
    """
    check_int("window", window, minimum=1)
    values = np.asarray(values, dtype=float)
    total = np.cumsum(values, axis=1)
    total[:, window:] = total[:, window:] - total[:, :-window]
    counts = np.minimum(np.arange(1, values.shape[1] + 1), window)
    return total / counts


def episode_matrix(results: pd.DataFrame, reading: str, domain: str, method: str,
                   metric: str) -> np.ndarray | None:
    """One curve of the results table as an array of shape (runs, episodes), or None if absent.

    Raises
    ------
    UnknownNameError
        If ``metric`` is not a column.
    InvalidSettingsError
        If the curve's runs do not all have the same episodes (a corrupt or mixed table).

    Examples
    --------
    >>> table = pd.DataFrame({"reading": "r", "domain": "d", "method": "q",
    ...                       "run": [0, 0, 1, 1], "episode": [1, 2, 1, 2],
    ...                       "steps": [5, 3, 7, 1]})
    >>> episode_matrix(table, "r", "d", "q", "steps").tolist()
    [[5.0, 3.0], [7.0, 1.0]]
    >>> episode_matrix(table, "r", "d", "est", "steps") is None
    True
    """
    if metric not in results.columns:
        raise UnknownNameError(f"unknown metric {metric!r}; columns are {list(results.columns)}")
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & (results["method"] == method)]
    if rows.empty:
        return None
    episodes = rows.groupby("run")["episode"].apply(frozenset)
    if rows.duplicated(["run", "episode"]).any() or episodes.nunique() != 1:
        raise InvalidSettingsError(
            f"results for {reading}/{domain}/{method} do not hold one row per (run, episode) "
            "for the same episodes in every run")
    return rows.pivot(index="run", columns="episode", values=metric).to_numpy(dtype=float)


def per_run_mean(results: pd.DataFrame, reading: str, domain: str, method: str, metric: str,
                 first: int = 2, last: int | None = None) -> np.ndarray | None:
    """Per-run mean of ``metric`` over episodes ``first..last`` of one curve.

    Parameters
    ----------
    results : pandas.DataFrame
        A results table (:func:`episode_matrix` reads it).
    reading, domain, method, metric : str
    first, last : int
        1-based, inclusive; ``last`` None: to the end. A negative ``first`` means the last
        ``-first`` episodes.

    Returns
    -------
    ndarray of shape (runs,), or None
        None if the curve is absent or the window is empty.

    Examples
    --------
    >>> t = pd.DataFrame({"reading": "w", "domain": "taxi", "method": "q", "run": [0, 0, 0],
    ...                   "episode": [1, 2, 3], "steps": [90, 20, 10]})
    >>> per_run_mean(t, "w", "taxi", "q", "steps").tolist(), per_run_mean(t, "w", "taxi", "q",
    ...                                                                 "steps", -1).tolist()
    ([15.0], [10.0])
    """
    values = episode_matrix(results, reading, domain, method, metric)
    if values is None:
        return None
    window = values[:, first:] if first < 0 else values[:, first - 1:last]
    return window.mean(axis=1) if window.shape[1] else None


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95% percentile bootstrap interval."""

    point: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.point:.3g} [{self.low:.3g}, {self.high:.3g}]"


def resample_means(values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """:data:`N_BOOT` resampled means of ``values`` (one row per run; columns kept).

    Returns
    -------
    ndarray, shape (N_BOOT, columns)
    """
    return bootstrap_means(np.asarray(values, dtype=float).reshape(len(values), -1), rng,
                           N_BOOT)


def percentile_interval(point: float, resampled: np.ndarray) -> Interval:
    """``point`` with the 2.5 and 97.5 percentiles of ``resampled`` (a 95% interval)."""
    low, high = np.percentile(resampled, [2.5, 97.5])
    return Interval(float(point), float(low), float(high))


def mean_ci(a: np.ndarray, rng: np.random.Generator) -> Interval:
    """Mean of ``a`` (one value per run) with its bootstrap interval.

    Examples
    --------
    >>> ci = mean_ci(np.array([1.0, 2.0, 3.0]), np.random.default_rng(0))
    >>> ci.point, 1 <= ci.low <= 2 <= ci.high <= 3
    (2.0, True)
    """
    return percentile_interval(np.mean(a), resample_means(a, rng)[:, 0])


def diff_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> Interval:
    """``mean(a) - mean(b)`` of two independent samples of runs, runs of each resampled.

    Examples
    --------
    >>> ci = diff_ci(np.array([5.0, 6.0, 7.0]), np.array([1.0, 2.0]), np.random.default_rng(0))
    >>> ci.point, ci.low > 0
    (4.5, True)
    """
    resampled = resample_means(a, rng)[:, 0] - resample_means(b, rng)[:, 0]
    return percentile_interval(np.mean(a) - np.mean(b), resampled)


def ratio_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> Interval:
    """``mean(a) / mean(b)`` of two independent samples (``b``'s mean must be positive).

    Raises
    ------
    InvalidSettingsError
        If ``b`` has a mean <= 0.
    """
    if np.mean(b) <= 0:
        raise InvalidSettingsError(f"ratio of means needs a positive denominator, got "
                                   f"{np.mean(b)!r}")
    resampled = resample_means(a, rng)[:, 0] / np.maximum(resample_means(b, rng)[:, 0], 1e-300)
    return percentile_interval(np.mean(a) / np.mean(b), resampled)


def paired_diff_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> Interval:
    """``mean(a - b)`` of paired runs (run i of ``a`` with run i of ``b``), runs resampled.

    The paired bootstrap of the per-run difference: luck shared by both members of a pair
    (the same environment and agent streams) cancels. For independent samples of equal size
    it has the spread of :func:`diff_ci`.

    Raises
    ------
    InvalidSettingsError
        If ``a`` and ``b`` differ in length.

    Examples
    --------
    >>> a, b = np.array([10.0, 20.0, 30.0]), np.array([9.0, 19.0, 29.0])
    >>> ci = paired_diff_ci(a, b, np.random.default_rng(0))
    >>> (ci.point, ci.low, ci.high) == (1.0, 1.0, 1.0)
    True
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InvalidSettingsError(f"paired samples need equal lengths, got {len(a)} and "
                                   f"{len(b)}")
    return mean_ci(a - b, rng)


def paired_ratio_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> Interval:
    """``mean(a) / mean(b)`` of paired runs, the same runs resampled for both.

    Raises
    ------
    InvalidSettingsError
        If the lengths differ or ``b`` has a mean <= 0.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InvalidSettingsError(f"paired samples need equal lengths, got {len(a)} and "
                                   f"{len(b)}")
    if np.mean(b) <= 0:
        raise InvalidSettingsError(f"ratio of means needs a positive denominator, got "
                                   f"{np.mean(b)!r}")
    means = resample_means(np.column_stack([a, b]), rng)
    return percentile_interval(np.mean(a) / np.mean(b),
                               means[:, 0] / np.maximum(means[:, 1], 1e-300))
