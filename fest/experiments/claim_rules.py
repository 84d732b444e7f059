"""The building blocks of the claims' rules: windows, paired comparisons, the one definition
of "approaches optimal", drops, stability, correlation and the pruning-threshold rules.

Each builder returns ``(rule, evaluate)``: the rule in words, generated from the same
parameters as ``evaluate(results, reading, rng) -> Finding``, which decides it from the
per-run curves of a results table. :mod:`fest.experiments.claims` puts them together into the
claims of Chapter 4; docs/ambiguities.md#claims gives every choice.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import pandas as pd

import fest.domains
from fest.experiments.reproduction import THRESHOLD_FACTORS, THRESHOLD_READING, threshold_label
from fest.experiments.stats import (
    Interval,
    diff_ci,
    episode_matrix,
    mean_ci,
    paired_diff_ci,
    paired_ratio_ci,
    per_run_mean,
    percentile_interval,
    ratio_ci,
    resample_means,
)
from fest.learning.agents import METHOD_LABELS
from fest.models import dp

__all__ = [
    "LOCK_IN_EXTRA",
    "MARGIN",
    "NEAR_OPTIMAL",
    "NO_BYTES",
    "SIGNIFICANT_DROP",
    "SIMILAR",
    "SIZE_DOMAINS",
    "SIZE_VARIES",
    "TREE_DOMAINS",
    "TRUNCATED",
    "VERDICTS",
    "VERDICT_MEANINGS",
    "Finding",
    "all_truncated",
    "approach_episode",
    "approaches_optimal",
    "drop_profile",
    "first_drop",
    "first_near_optimal",
    "first_tree_episode_optimal",
    "follows_size",
    "greater",
    "locked_in",
    "mean_curve_near_optimal",
    "method_label",
    "never_finished",
    "not_worse",
    "previous_unpaired",
    "prunes_later",
    "pruning_drop",
    "pruning_first_peak",
    "pruning_follows_thresholds",
    "q_not_optimal",
    "shortest_steps",
    "similar",
    "smaller_every_episode",
    "stable",
    "stable_max",
    "threshold_shape",
    "wet_more_often",
]

#: The domains of the size claims of Figs. 4.7-4.8, and those where EST and factored-EST are
#: compared (coffee, taxi, room).
SIZE_DOMAINS = ("taxi", "room")
#: The domains where EST and factored-EST are compared on every measure.
TREE_DOMAINS = ("coffee", "taxi", "room")

#: The outcomes of a claim's rule.
VERDICTS = ("holds", "partly", "does not hold", "not measured")

#: What each verdict word means (the claims page and ``fest reproduce`` print it).
VERDICT_MEANINGS = {
    "holds": "every case of the claim's rule holds",
    "partly": "some cases hold, some do not (or a case could not be measured)",
    "does not hold": "no case holds",
    "not measured": "the rule could not be evaluated (not run, every episode truncated, or "
                    "the quantity not recorded)",
}


#: "Near optimal": steps at most this factor times the shortest path to the goal (it
#: leaves room for epsilon = 0.1 exploration around an optimal greedy policy). "Approaches
#: optimal" has one definition (:func:`first_near_optimal`, :func:`approach_episode`).
NEAR_OPTIMAL = 1.25

#: A run is "locked in" on a longer path when the median steps of its last 10 episodes
#: exceed the shortest path by at least this many steps (on a grid a detour costs 2).
LOCK_IN_EXTRA = 2

#: A "significant" drop of the size: at least this fraction of the peak.
SIGNIFICANT_DROP = 0.10

#: Size "varies" over episodes 2-end when the mean curve's range is at least this fraction
#: of its mean; a flat curve cannot show that time follows size.
SIZE_VARIES = 0.20


#: "Nearly the same": the CI of a ratio of means lies within this band.
SIMILAR = (0.8, 1.25)


#: "As good as" / "no negative effect": worse by at most this fraction of the reference mean.
MARGIN = 0.10


@cache
def shortest_steps(domain: str) -> float:
    """Fewest steps from the start of ``domain`` to a terminal state (cached).

    See :func:`fest.models.dp.shortest_steps`.

    Examples
    --------
    >>> shortest_steps("taxi"), shortest_steps("taxi-loc")
    (18.0, 15.0)
    """
    return dp.shortest_steps(fest.domains.make(domain))


@dataclass(frozen=True)
class Finding:
    """A claim's verdict (one of :data:`VERDICTS`), what was measured, and the verdict of
    each domain the rule measured, in the rule's order (empty: not given per domain)."""

    verdict: str
    measured: str
    domains: tuple[tuple[str, str], ...] = ()

    def with_verdict(self, verdict: str) -> Finding:
        """The same finding with ``verdict`` overall and in every domain that had the old one."""
        return Finding(verdict, self.measured,
                       tuple((d, verdict if v == self.verdict else v) for d, v in self.domains))


def _single(domain: str, verdict: str, measured: str) -> Finding:
    """The finding of a rule about one domain."""
    return Finding(verdict, measured, ((domain, verdict),))


Evaluate = Callable[[pd.DataFrame, str, np.random.Generator], Finding]

def _window(first: int, last: int | None) -> str:
    if first < 0:
        return f"the last {-first} episodes"
    return f"episodes {first}-{last if last is not None else 'end'}"


def method_label(method: str) -> str:
    """The label of ``method`` on the claims page ("EST", "factored-EST", ...)."""
    return METHOD_LABELS.get(method, method)


def _verdict(parts: Sequence[bool]) -> str:
    if not parts:
        return "not measured"
    return "holds" if all(parts) else "partly" if any(parts) else "does not hold"


def _tally(parts: Sequence[bool], cases: int) -> str:
    """The verdict of the measured ``parts`` of ``cases``: "holds" needs every case measured."""
    verdict = _verdict(parts)
    return "partly" if verdict == "holds" and len(parts) < cases else verdict


def _finding(parts: Sequence[tuple[str, bool]], texts: Sequence[str],
             cases: Sequence[str]) -> Finding:
    """The finding of the measured ``parts`` ((domain, ok) per measured case) of ``cases``
    (the domain of every case): overall, and per domain by the same tally."""
    by_domain = tuple((d, _tally([ok for e, ok in parts if e == d], list(cases).count(d)))
                      for d in dict.fromkeys(cases))
    return Finding(_tally([ok for _, ok in parts], len(cases)), "; ".join(texts), by_domain)


Case = tuple[str, str, str]  # (domain, method a, method b)


#: What a case says when every episode of its curves hit max_steps (so no tree was built).
TRUNCATED = "every episode truncated at max_steps: not measured"


def never_finished(results: pd.DataFrame, reading: str, domain: str,
                   method: str) -> np.ndarray | None:
    """Per run (in run order), True if every episode hit max_steps: its tree stays empty.

    Examples
    --------
    >>> t = pd.DataFrame({"reading": "r", "domain": "d", "method": "est", "run": [0, 0, 1, 1],
    ...                   "episode": [1, 2, 1, 2], "truncated": [True, True, True, False]})
    >>> never_finished(t, "r", "d", "est").tolist()
    [True, False]
    """
    values = episode_matrix(results, reading, domain, method, "truncated")
    return None if values is None else values.astype(bool).all(axis=1)


def all_truncated(results: pd.DataFrame, reading: str, domain: str,
                   methods: Sequence[str]) -> bool:
    """True if the curves exist and every one of their episodes was truncated."""
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & results["method"].isin(methods)]
    return bool(len(rows)) and bool(rows["truncated"].astype(bool).all())


#: ``decide(domain, a, b, x, y, paired_rng, rng)``: ``paired_rng`` is None unless the two
#: curves hold the same runs.
Decide = Callable[[str, str, str, np.ndarray, np.ndarray, np.random.Generator | None,
                   np.random.Generator], tuple[bool, str]]


def _runs(results: pd.DataFrame, reading: str, domain: str, method: str) -> list[int]:
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & (results["method"] == method)]
    return sorted(rows["run"].unique().tolist())


def _paired(results: pd.DataFrame, reading: str, domain: str, a: str, b: str) -> bool:
    """True if both curves hold the same run indices (paired runs are compared run by run)."""
    return _runs(results, reading, domain, a) == _runs(results, reading, domain, b)


#: What a bytes case says when the run did not record bytes (``measure_bytes`` off).
NO_BYTES = "bytes not recorded: not measured"


def _recorded(results: pd.DataFrame, reading: str, domain: str, methods: Sequence[str],
              metric: str) -> bool:
    """False for a bytes metric that these curves did not record (column absent or all 0)."""
    if metric != "tree_bytes":
        return True
    if metric not in results.columns:
        return False
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & results["method"].isin(methods)]
    return bool((rows[metric] > 0).any())


def _pairwise(metric: str, cases: Sequence[Case], first: int, last: int | None,
              decide: Decide) -> Evaluate:
    """Evaluate ``decide(domain, a, b, x, y, rng)`` on the per-run means of every case.

    ``x`` and ``y`` are in run order; a decide function compares them run by run when the
    two curves hold the same runs (:func:`_paired`), else as independent samples.
    """
    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, a, b in cases:
            if not _recorded(results, reading, domain, (a, b), metric):
                texts.append(f"{domain}: {NO_BYTES}")
                continue
            x = per_run_mean(results, reading, domain, a, metric, first, last)
            y = per_run_mean(results, reading, domain, b, metric, first, last)
            if x is None or y is None:
                texts.append(f"{domain}: not run")
            elif all_truncated(results, reading, domain, (a, b)):
                texts.append(f"{domain}: {TRUNCATED}")
            else:
                paired = len(x) == len(y) and _paired(results, reading, domain, a, b)
                ok, text = decide(domain, a, b, x, y, rng if paired else None, rng)
                parts.append((domain, ok))
                texts.append(f"{domain}: {text}")
        return _finding(parts, texts, [d for d, _, _ in cases])

    return evaluate


def _difference(x: np.ndarray, y: np.ndarray, paired_rng: np.random.Generator | None,
                rng: np.random.Generator, paired: bool) -> Interval:
    """mean(x) - mean(y): per-run differences when the runs are paired (and the rule says
    so), else independent samples."""
    if paired and paired_rng is not None:
        return paired_diff_ci(x, y, paired_rng)
    return diff_ci(x, y, rng)


def _ratio(x: np.ndarray, y: np.ndarray, paired_rng: np.random.Generator | None,
           rng: np.random.Generator, paired: bool) -> Interval:
    if paired and paired_rng is not None:
        return paired_ratio_ci(x, y, paired_rng)
    return ratio_ci(x, y, rng)


def _cases_text(cases: Sequence[Case], sign: str) -> str:
    return ", ".join(f"{d}: {method_label(a)} {sign} {method_label(b)}" for d, a, b in cases)


_TALLY = ("All: holds; some: partly; none: does not hold (holds needs every case measured, "
          "else partly)")


def _how(paired: bool) -> str:
    return ("the per-run difference on paired runs (independent samples if the runs are not "
            "paired)" if paired else "runs of each method resampled separately")


def _above_zero(paired: bool,
                text: Callable[[str, str, np.ndarray, np.ndarray, Interval], str]) -> Decide:
    """Decide "the CI of mean(a) - mean(b) is above 0", described by ``text``."""
    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               paired_rng: np.random.Generator | None,
               rng: np.random.Generator) -> tuple[bool, str]:
        ci = _difference(x, y, paired_rng, rng, paired)
        return ci.low > 0, text(a, b, x, y, ci)

    return decide


def greater(metric: str, cases: Sequence[Case], first: int = 2, last: int | None = None,
             unit: str = "", paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) - mean(b) (per-run means over the window) is above 0."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, '-')}: the 95% bootstrap CI of the difference of means "
            f"({_how(paired)}) is above 0. {_TALLY}")

    def text(a: str, b: str, x: np.ndarray, y: np.ndarray, ci: Interval) -> str:
        return f"{method_label(a)} - {method_label(b)} = {ci}{unit}"

    return rule, _pairwise(metric, cases, first, last, _above_zero(paired, text))


def not_worse(metric: str, cases: Sequence[Case], first: int = 2,
               last: int | None = None, paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) - mean(b) lies below MARGIN x mean(b) (a is not worse)."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, 'vs')}: the upper end of the 95% bootstrap CI of mean(a) - "
            f"mean(b) ({_how(paired)}) is at most {MARGIN:.0%} of mean(b). {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               paired_rng: np.random.Generator | None,
               rng: np.random.Generator) -> tuple[bool, str]:
        ci, bound = _difference(x, y, paired_rng, rng, paired), MARGIN * float(np.mean(y))
        return ci.high <= bound, (f"{method_label(a)} - {method_label(b)} = {ci} "
                                  f"(margin {bound:.3g})")

    return rule, _pairwise(metric, cases, first, last, decide)


def similar(metric: str, cases: Sequence[Case], first: int = 2,
             last: int | None = None, paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) / mean(b) lies within SIMILAR."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, '/')}: the 95% bootstrap CI of the ratio of means "
            f"({'the same runs resampled for both when paired' if paired else _how(False)}) "
            f"lies within [{SIMILAR[0]}, {SIMILAR[1]}]. {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               paired_rng: np.random.Generator | None,
               rng: np.random.Generator) -> tuple[bool, str]:
        if np.mean(y) <= 0:
            return bool(np.mean(x) <= 0), (f"{method_label(b)} mean 0, {method_label(a)} "
                                           f"{np.mean(x):.3g}")
        ci = _ratio(x, y, paired_rng, rng, paired)
        return (SIMILAR[0] <= ci.low and ci.high <= SIMILAR[1],
                f"{method_label(a)} / {method_label(b)} = {ci}")

    return rule, _pairwise(metric, cases, first, last, decide)


def previous_unpaired(builder: Callable[..., tuple[str, Evaluate]], *args: object,
                       **options: object) -> tuple[str, Evaluate]:
    """The rule as it was before paired comparisons: the same builder, unpaired."""
    return builder(*args, paired=False, **options)


def mean_curve_near_optimal(domain: str, methods: Sequence[str], low: int,
                             high: int) -> tuple[str, Evaluate]:
    """Previous rule: the first episode >= 2 whose *mean* steps are near optimal is in
    [low, high] (replaced by the per-run definition, :func:`_approaches_optimal`)."""
    rule = (f"{domain}: the first episode >= 2 whose mean steps over runs are at most "
            f"{NEAR_OPTIMAL} x the shortest path (breadth-first search on the model) is in "
            f"{low}..{high}, for each of {', '.join(map(method_label, methods))}. All: holds; "
            "some, or reached outside the range: partly; never reached: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        best = shortest_steps(domain)
        parts, texts, reached = [], [], []
        for method in methods:
            values = episode_matrix(results, reading, domain, method, "steps")
            if values is None:
                texts.append(f"{method_label(method)}: not run")
                continue
            mean = values.mean(axis=0)
            near = [e + 1 for e in range(1, len(mean)) if mean[e] <= NEAR_OPTIMAL * best]
            first = near[0] if near else None
            parts.append((domain, first is not None and low <= first <= high))
            reached.append(first is not None)
            texts.append(f"{method_label(method)}: first near-optimal episode {first or 'never'} "
                         f"(shortest path {best:g})")
        found = _finding(parts, texts, [domain] * len(methods))
        if found.verdict == "does not hold" and any(reached):
            return found.with_verdict("partly")
        return found

    return rule, evaluate


def approaches_optimal(domain: str, methods: Sequence[str], low: int,
                        high: int) -> tuple[str, Evaluate]:
    """Rule: the median over runs of the per-run first near-optimal episode is in [low, high]."""
    rule = (f"{domain}: per run, the first episode >= 2 with steps at most {NEAR_OPTIMAL} x "
            "the shortest path (breadth-first search on the model), a run that never gets "
            f"there counting as never; the median over runs is in {low}..{high}, for each of "
            f"{', '.join(map(method_label, methods))}. All: holds; some, or reached outside the "
            "range: partly; median never: does not hold. Also reported: the runs never near "
            "optimal (and those that never finish an episode), and the runs that finish and "
            f"are locked in on a longer path (median steps of the last 10 episodes >= shortest "
            f"path + {LOCK_IN_EXTRA}; such a run may still count as near optimal)")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        best = shortest_steps(domain)
        parts, texts, reached = [], [], []
        for method in methods:
            values = episode_matrix(results, reading, domain, method, "steps")
            if values is None:
                texts.append(f"{method_label(method)}: not run")
                continue
            first = first_near_optimal(values, best)
            median = approach_episode(first)
            parts.append((domain, bool(low <= median <= high)))
            reached.append(bool(np.isfinite(median)))
            empty = never_finished(results, reading, domain, method)
            stuck = locked_in(values, best) & ~empty
            texts.append(f"{method_label(method)}: median first near-optimal episode "
                         f"{_episode_text(median)}, never {int(np.isnan(first).sum())} of "
                         f"{len(first)} runs"
                         + (f" ({int(empty.sum())} never finish an episode)" if empty.any()
                            else "")
                         + f", locked in {int(stuck.sum())}")
        found = _finding(parts, [*texts, f"shortest path {best:g}"], [domain] * len(methods))
        if found.verdict == "does not hold" and any(reached):
            return found.with_verdict("partly")
        return found

    return rule, evaluate


def _episode_text(episode: float) -> str:
    return "never" if not np.isfinite(episode) else f"{episode:g}"


def q_not_optimal(domain: str) -> tuple[str, Evaluate]:
    """Rule: Q-learning's last 5 episodes stay above the near-optimal bound."""
    rule = (f"{domain}: Q-learning's mean steps over the last 5 episodes per run; the lower "
            f"end of its 95% bootstrap CI is above {NEAR_OPTIMAL} x the shortest path")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        x = per_run_mean(results, reading, domain, "q", "steps", -5)
        if x is None:
            return _single(domain, "not measured", f"{domain}: not run")
        ci, best = mean_ci(x, rng), shortest_steps(domain)
        return _single(domain, _verdict([ci.low > NEAR_OPTIMAL * best]),
                       f"Q-learning, last 5 episodes: {ci} steps; shortest path {best:g}")

    return rule, evaluate


def first_tree_episode_optimal(domain: str, methods: Sequence[str]) -> tuple[str, Evaluate]:
    """Rule: episode 2 (the first with a tree) is near optimal, for each method."""
    rule = (f"{domain}: steps in episode 2 (the first with a tree: "
            "docs/ambiguities.md#first-episode); the upper "
            f"end of the 95% bootstrap CI of the mean is at most {NEAR_OPTIMAL} x the shortest "
            f"path, for each of {', '.join(map(method_label, methods))}. Episode 1 is reported")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        best = shortest_steps(domain)
        parts, texts = [], []
        for method in methods:
            first = per_run_mean(results, reading, domain, method, "steps", 1, 1)
            second = per_run_mean(results, reading, domain, method, "steps", 2, 2)
            if first is None or second is None:
                texts.append(f"{method_label(method)}: not run")
                continue
            ci = mean_ci(second, rng)
            parts.append((domain, ci.high <= NEAR_OPTIMAL * best))
            texts.append(f"{method_label(method)}: episode 1 {np.mean(first):.3g}, episode 2 {ci} "
                         f"steps")
        return _finding(parts, [*texts, f"shortest path {best:g}"], [domain] * len(methods))

    return rule, evaluate


def smaller_every_episode(domain: str, metric: str = "tree_size", first: int = 2,
                           paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: EST minus factored-EST is above 0 in every episode of the window."""
    unit = "bytes" if metric == "tree_bytes" else "units"
    rule = (f"{domain} {metric}: for every episode {_window(first, None)}, the 95% bootstrap "
            f"CI of mean EST - mean factored-EST ({_how(paired)}) is above 0. Every episode: "
            "holds; at least half: partly; fewer: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        if not _recorded(results, reading, domain, ("est", "fest"), metric):
            return _single(domain, "not measured", f"{domain}: {NO_BYTES}")
        est = episode_matrix(results, reading, domain, "est", metric)
        fest = episode_matrix(results, reading, domain, "fest", metric)
        if est is None or fest is None:
            return _single(domain, "not measured", f"{domain}: not run")
        if all_truncated(results, reading, domain, ("est", "fest")):
            return _single(domain, "not measured", f"{domain}: {TRUNCATED}")
        est, fest = est[:, first - 1:], fest[:, first - 1:]
        if paired and est.shape == fest.shape and _paired(results, reading, domain, "est",
                                                          "fest"):
            diff = resample_means(est - fest, rng)
        else:
            diff = resample_means(est, rng) - resample_means(fest, rng)
        below = np.percentile(diff, 2.5, axis=0) > 0
        share = float(below.mean())
        verdict = "holds" if below.all() else "partly" if share >= 0.5 else "does not hold"
        return _single(domain, verdict, f"factored-EST smaller in {below.sum()} of {below.size} "
                                f"episodes; last episode EST {est[:, -1].mean():.4g}, "
                                f"factored-EST {fest[:, -1].mean():.4g} {unit}")

    return rule, evaluate


def _size_curves(results: pd.DataFrame, reading: str, cases: Sequence[tuple[str, str]],
                 texts: list[str]) -> Iterator[tuple[str, str, np.ndarray]]:
    """The tree_size curve of each (domain, method) case that can be measured; a case not
    run or truncated throughout adds its reason to ``texts`` instead."""
    for domain, method in cases:
        values = episode_matrix(results, reading, domain, method, "tree_size")
        if values is None or all_truncated(results, reading, domain, (method,)):
            texts.append(f"{domain} {method_label(method)}: "
                         + ("not run" if values is None else TRUNCATED))
            continue
        yield domain, method, values


def pruning_drop(cases: Sequence[tuple[str, str]], latest_peak: int) -> tuple[str, Evaluate]:
    """Previous rule: the global maximum of the mean size and the drop to the last episode."""
    rule = ("tree_size; for each of " + ", ".join(f"{d} {method_label(m)}" for d, m in cases)
            + f": the mean size peaks at an episode <= {latest_peak} and the 95% bootstrap CI "
              "of (size at the peak episode - size at the last episode), paired within runs, "
              "is above 0. All: holds; some: partly; none: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts: list[tuple[str, bool]] = []
        texts: list[str] = []
        for domain, method, values in _size_curves(results, reading, cases, texts):
            peak = int(np.argmax(values.mean(axis=0)))
            ci = mean_ci(values[:, peak] - values[:, -1], rng)
            parts.append((domain, peak + 1 <= latest_peak and ci.low > 0))
            texts.append(f"{domain} {method_label(method)}: peak at episode {peak + 1}, "
                         "drop to the "
                         f"end {ci}")
        return _finding(parts, texts, [d for d, _ in cases])

    return rule, evaluate


def first_drop(sizes: np.ndarray, depth: float = SIGNIFICANT_DROP) -> np.ndarray:
    """Per run, the first episode ``e >= 2`` whose size is below ``(1 - depth)`` x the largest
    size before it: the first (significant) drop after the first peak.

    Sizes are recorded after each episode's update, so this is a net drop: pruning in an
    episode that also adds more is not seen. With ``depth`` 0 it is the first episode smaller
    than the one before it.

    Returns
    -------
    ndarray, shape (runs,)
        Episode numbers (1-based), NaN for a run whose size never drops that far.

    Examples
    --------
    >>> first_drop(np.array([[5, 9, 8.5, 7, 8], [5, 6, 7, 8, 9]])).tolist()
    [4.0, nan]
    >>> first_drop(np.array([[5, 9, 8.5, 7, 8]]), depth=0).tolist()
    [3.0]
    """
    sizes = np.asarray(sizes, dtype=float)
    peak = np.maximum.accumulate(sizes, axis=1)[:, :-1]
    drop = sizes[:, 1:] < (1 - depth) * peak
    return np.where(drop.any(axis=1), drop.argmax(axis=1) + 2.0, np.nan)


def pruning_first_peak(cases: Sequence[tuple[str, str]],
                        latest_drop: int) -> tuple[str, Evaluate]:
    """Rule: the median first significant drop is at episode <= ``latest_drop``."""
    rule = ("tree_size, per run: the first significant drop, the first episode e >= 2 whose "
            f"size is at least {SIGNIFICANT_DROP:.0%} below the largest size before it (the "
            "first peak); for each of "
            + ", ".join(f"{d} {method_label(m)}" for d, m in cases)
            + f": the median over runs (a run that never drops so far counts as never) is at "
              f"episode <= {latest_drop}, i.e. pruning shows before the 5th episode. All: "
              "holds; some: partly; none: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts: list[tuple[str, bool]] = []
        texts: list[str] = []
        for domain, method, values in _size_curves(results, reading, cases, texts):
            drops = first_drop(values)
            median = approach_episode(drops)
            parts.append((domain, bool(median <= latest_drop)))
            texts.append(f"{domain} {method_label(method)}: median first significant drop at "
                         f"episode {_episode_text(median)}, never in "
                         f"{int(np.isnan(drops).sum())} of {len(drops)} runs")
        return _finding(parts, texts, [d for d, _ in cases])

    return rule, evaluate


def prunes_later(domain: str) -> tuple[str, Evaluate]:
    """Rule: EST's first significant drop comes later than factored-EST's (paired)."""
    episodes_note = "a run whose size never drops so far counts as episodes + 1"
    rule = (f"{domain} tree_size, per run: the first significant drop (the first episode "
            f"e >= 2 at least {SIGNIFICANT_DROP:.0%} below the largest size before it; "
            f"{episodes_note}); the 95% bootstrap CI of the mean of "
            "EST's minus factored-EST's (paired runs: the per-run difference) is above 0")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        est = episode_matrix(results, reading, domain, "est", "tree_size")
        fest = episode_matrix(results, reading, domain, "fest", "tree_size")
        if est is None or fest is None:
            return _single(domain, "not measured", f"{domain}: not run")
        if all_truncated(results, reading, domain, ("est", "fest")):
            return _single(domain, "not measured", f"{domain}: {TRUNCATED}")
        late = est.shape[1] + 1.0
        drops_a, drops_b = first_drop(est), first_drop(fest)
        if np.isnan(drops_a).all() and np.isnan(drops_b).all():
            return _single(domain, "not measured", f"{domain}: no run of either structure drops "
                                           f"{SIGNIFICANT_DROP:.0%} below its peak")
        a, b = np.nan_to_num(drops_a, nan=late), np.nan_to_num(drops_b, nan=late)
        paired = len(a) == len(b) and _paired(results, reading, domain, "est", "fest")
        ci = paired_diff_ci(a, b, rng) if paired else diff_ci(a, b, rng)
        return _single(domain, _verdict([ci.low > 0]),
                       f"{domain}: first significant drop, EST {np.median(a):g} vs "
                       f"factored-EST "
                       f"{np.median(b):g} (medians); EST - factored-EST = {ci} episodes")

    return rule, evaluate


def _size_curve(results: pd.DataFrame, reading: str, domain: str, method: str,
                episodes: int) -> tuple[np.ndarray | None, Finding | None]:
    """One tree_size curve with at least ``episodes`` episodes and None, or None and the
    finding that says why not."""
    values = episode_matrix(results, reading, domain, method, "tree_size")
    if values is None or values.shape[1] < episodes:
        return None, _single(domain, "not measured", f"{domain}: not run")
    if all_truncated(results, reading, domain, (method,)):
        return None, _single(domain, "not measured", f"{domain}: {TRUNCATED}")
    return values, None


def stable_max(domain: str, method: str, start: int, tolerance: float) -> tuple[str, Evaluate]:
    """Rule: the largest episode-to-episode change of the mean size from ``start`` on is small."""
    rule = (f"{domain} {method_label(method)}: the largest relative change of the mean size "
            "from one "
            f"episode to the next from episode {start} on, max over e > {start} of "
            f"|m(e) - m(e-1)| / m(e-1), runs resampled; the upper end of its 95% bootstrap CI "
            f"is at most {tolerance:.0%}")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        values, missing = _size_curve(results, reading, domain, method, start + 1)
        if missing is not None:
            return missing

        def changes(means: np.ndarray) -> np.ndarray:
            m = means[:, start - 1:]
            return np.abs(np.diff(m, axis=1)) / np.maximum(m[:, :-1], 1)

        curve = changes(values.mean(axis=0)[None])[0]
        ci = percentile_interval(float(curve.max()),
                                 changes(resample_means(values, rng)).max(axis=1))
        where = int(np.argmax(curve)) + start + 1
        return _single(domain, _verdict([ci.high <= tolerance]),
                       f"largest relative change of the mean size from episode {start}: {ci} "
                       f"(at episode {where})")

    return rule, evaluate


def stable(domain: str, method: str, start: int, tolerance: float) -> tuple[str, Evaluate]:
    """Previous rule: the mean over episodes of the per-run relative change."""
    rule = (f"{domain} {method_label(method)}: per run, the mean over episodes {start}-end of "
            f"|size(e) - size(e-1)| / max(size(e-1), 1); the upper end of the 95% bootstrap CI "
            f"of its mean over runs is at most {tolerance:.0%}")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        values, missing = _size_curve(results, reading, domain, method, start)
        if missing is not None:
            return missing
        before, after = values[:, start - 2:-1], values[:, start - 1:]
        change = (np.abs(after - before) / np.maximum(before, 1)).mean(axis=1)
        ci = mean_ci(change, rng)
        return _single(domain, _verdict([ci.high <= tolerance]),
                       f"mean relative change per episode from episode {start}: {ci}")

    return rule, evaluate


def follows_size(cases: Sequence[tuple[str, str]], threshold: float, first: int = 2,
                  varies: float = SIZE_VARIES) -> tuple[str, Evaluate]:
    """Rule: update time correlates with size over episodes ``first``-end, where size varies."""
    flat = (f" over episodes {first}-end, only where the mean size varies (its range at least "
            f"{varies:.0%} of its mean; a flat curve is not measured)" if varies > 0 else
            f" over episodes {first}-end")
    rule = ("for each of " + ", ".join(f"{d} {method_label(m)}" for d, m in cases)
            + ": the Pearson correlation over episodes between mean update time and mean size"
            + flat + ", runs resampled (same runs for both); the lower end of its 95% "
            f"bootstrap CI is above {threshold}. All: holds; some: partly; none: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, method in cases:
            size = episode_matrix(results, reading, domain, method, "tree_size")
            seconds = episode_matrix(results, reading, domain, method, "update_seconds")
            if size is None or seconds is None or all_truncated(results, reading, domain,
                                                                 (method,)):
                texts.append(f"{domain} {method_label(method)}: "
                             + ("not run" if size is None else TRUNCATED))
                continue
            size, seconds = size[:, first - 1:], seconds[:, first - 1:]
            curve = size.mean(axis=0)
            spread = float((curve.max() - curve.min()) / max(curve.mean(), 1e-300))
            if spread < varies:
                texts.append(f"{domain} {method_label(method)}: size flat (range {spread:.0%} of "
                             "its mean): not measured")
                continue
            episodes = size.shape[1]
            means = resample_means(np.hstack([size, seconds]), rng)
            r = _pearson(means[:, :episodes], means[:, episodes:])
            point = _pearson(curve[None], seconds.mean(axis=0)[None])[0]
            ci = percentile_interval(point, r)
            parts.append((domain, ci.low > threshold))
            texts.append(f"{domain} {method_label(method)}: r = {ci}")
        return _finding(parts, texts, [d for d, _ in cases])

    return rule, evaluate


def _pearson(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row-wise Pearson correlation of two (rows, n) arrays; 0 where a row is constant."""
    dx, dy = x - x.mean(axis=1, keepdims=True), y - y.mean(axis=1, keepdims=True)
    norm = np.sqrt((dx ** 2).sum(axis=1) * (dy ** 2).sum(axis=1))
    return np.divide((dx * dy).sum(axis=1), norm, out=np.zeros(len(x)), where=norm > 0)


def wet_more_often(domain: str, methods: Sequence[str],
                    paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the EST versions deliver wet more often than Q-learning."""
    cases = [(domain, m, "q") for m in methods]
    rule = (f"{domain}: share of episodes 2-end delivered wet (reward 0.9: 0 < reward < 0.95) "
            f"per run; for each of {_cases_text(cases, '-')}: the 95% bootstrap CI of the "
            f"difference of shares ({_how(paired)}) is above 0. {_TALLY}")

    def text(a: str, b: str, x: np.ndarray, y: np.ndarray, ci: Interval) -> str:
        return (f"{method_label(a)} wet {np.mean(x):.0%} - {method_label(b)} "
                f"{np.mean(y):.0%} = {ci}")

    pairwise = _pairwise("wet", cases, 2, None, _above_zero(paired, text))

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        wet = (results["reward"] > 0) & (results["reward"] < 0.95)
        return pairwise(results.assign(wet=wet.astype(float)), reading, rng)

    return rule, evaluate


def _threshold_curves(results: pd.DataFrame, reading: str, domain: str, method: str,
                      metric: str) -> dict[float, np.ndarray] | None:
    """The curves of the pruning-threshold sweep by factor, or None if one is missing."""
    curves = {}
    for factor in THRESHOLD_FACTORS:
        values = episode_matrix(results, threshold_label(reading, factor), domain, method,
                                metric)
        if values is None:
            return None
        curves[factor] = values
    return curves


_LOW, _HIGH = min(THRESHOLD_FACTORS), max(THRESHOLD_FACTORS)


def pruning_follows_thresholds(cases: Sequence[tuple[str, str]]) -> tuple[str, Evaluate]:
    """Rule: the mean size falls as the pruning thresholds rise (paired)."""
    pairs = ", ".join(f"(x{a:g}, x{b:g})" for a, b in itertools.pairwise(THRESHOLD_FACTORS))
    rule = (f"tree_size, mean over episodes 2-end per run, with psi_threshold and xi_threshold "
            f"both scaled by {', '.join(f'x{f:g}' for f in THRESHOLD_FACTORS)} (run under the "
            f"{THRESHOLD_READING} reading); for each of "
            + ", ".join(f"{d} {method_label(m)}" for d, m in cases)
            + f": the size falls as the thresholds rise: for each pair {pairs}, the 95% "
              "bootstrap CI of the per-run difference, size at the lower factor - size at the "
              f"higher (paired runs), is above 0. {_TALLY}. The mean over episodes counts how "
              "long the pruned parts were kept as well as how much was pruned; the last "
              "episode's sizes are reported next to it")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, method in cases:
            curves = _threshold_curves(results, reading, domain, method, "tree_size")
            if curves is None:
                texts.append(f"{domain} {method_label(method)}: not run")
                continue
            means = {f: v[:, 1:].mean(axis=1) for f, v in curves.items()}
            steps = []
            ok = True
            for low, high in itertools.pairwise(THRESHOLD_FACTORS):
                ci = paired_diff_ci(means[low], means[high], rng)
                ok = ok and ci.low > 0
                steps.append(f"x{low:g} - x{high:g} = {ci}")
            parts.append((domain, ok))
            last = "/".join(f"{curves[f][:, -1].mean():.0f}" for f in THRESHOLD_FACTORS)
            texts.append(f"{domain} {method_label(method)}: " + ", ".join(steps)
                         + f" (last episode {last} units)")
        return _finding(parts, texts, [d for d, _ in cases])

    return rule, evaluate


def drop_profile(sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per run: the share of episode-to-episode changes that are net drops and the largest
    relative one-episode drop (pass episodes 2-end to leave episode 1 out)."""
    before, after = sizes[:, :-1], sizes[:, 1:]
    drop = np.maximum(before - after, 0) / np.maximum(before, 1)
    return (after < before).mean(axis=1), drop.max(axis=1)


def threshold_shape(cases: Sequence[tuple[str, str]]) -> tuple[str, Evaluate]:
    """Rule: higher thresholds prune in more episodes, with smaller single drops."""
    rule = (f"tree_size per run over episodes 2-end, thresholds x{_HIGH:g} against x{_LOW:g} "
            f"(the {THRESHOLD_READING} reading): 'continuous pruning with small changes' at "
            "the higher thresholds is a larger share of episodes with a net drop and a smaller "
            "largest one-episode drop (relative to the size before it); for each of "
            + ", ".join(f"{d} {method_label(m)}" for d, m in cases)
            + ": both paired 95% bootstrap CIs (share at high - share at low; largest drop at "
              f"low - at high) are above 0. {_TALLY}")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, method in cases:
            curves = _threshold_curves(results, reading, domain, method, "tree_size")
            if curves is None:
                texts.append(f"{domain} {method_label(method)}: not run")
                continue
            share_low, sharp_low = drop_profile(curves[_LOW][:, 1:])
            share_high, sharp_high = drop_profile(curves[_HIGH][:, 1:])
            share = paired_diff_ci(share_high, share_low, rng)
            sharp = paired_diff_ci(sharp_low, sharp_high, rng)
            parts.append((domain, share.low > 0 and sharp.low > 0))
            texts.append(f"{domain} {method_label(method)}: dropping episodes x{_HIGH:g} "
                         f"{share_high.mean():.0%} vs x{_LOW:g} {share_low.mean():.0%} "
                         f"(difference {share}); largest drop x{_LOW:g} {sharp_low.mean():.0%} "
                         f"vs x{_HIGH:g} {sharp_high.mean():.0%} (difference {sharp})")
        return _finding(parts, texts, [d for d, _ in cases])

    return rule, evaluate


def first_near_optimal(steps: np.ndarray, best: float, first: int = 2) -> np.ndarray:
    """Per run, the first episode >= ``first`` whose steps are at most :data:`NEAR_OPTIMAL` x
    ``best``: the one definition of "approaches optimal" of every claim, table and notebook.

    Episode 1 is left out (EST and factored-EST run it with an empty tree, and the thesis'
    plots omit it); :func:`approach_episode` summarises the runs.

    Parameters
    ----------
    steps : ndarray, shape (runs, episodes)
    best : float
        The shortest path (:func:`shortest_steps`).
    first : int
        The first episode counted (1-based; default 2).

    Returns
    -------
    ndarray, shape (runs,)
        Episode numbers (1-based), NaN for a run that never gets there.

    Examples
    --------
    >>> first_near_optimal(np.array([[15, 40, 18, 15], [50, 30, 25, 26]]), 15).tolist()
    [3.0, nan]
    """
    near = np.asarray(steps, dtype=float)[:, first - 1:] <= NEAR_OPTIMAL * best
    return np.where(near.any(axis=1), near.argmax(axis=1) + float(first), np.nan)


def approach_episode(first: np.ndarray) -> float:
    """The median over runs of per-run episodes (:func:`first_near_optimal`,
    :func:`first_drop`), a run that never gets there counting as never (infinite).

    Examples
    --------
    >>> approach_episode(np.array([2.0, 4.0, np.nan])), approach_episode(np.array([2.0, np.nan]))
    (4.0, inf)
    """
    values = np.where(np.isnan(first), np.inf, np.asarray(first, dtype=float))
    ordered = np.sort(values)
    n = len(ordered)
    if n == 0:
        return float("inf")
    if n % 2:
        return float(ordered[n // 2])
    low, high = ordered[n // 2 - 1], ordered[n // 2]
    return float(high) if np.isinf(high) else float((low + high) / 2)


def locked_in(steps: np.ndarray, best: float, last: int = 10) -> np.ndarray:
    """Per run, True if the median steps of the last ``last`` episodes are at least
    :data:`LOCK_IN_EXTRA` above ``best``: the run keeps following a longer path.

    Examples
    --------
    >>> locked_in(np.array([[30, 18, 19], [30, 20, 22]]), 18, last=2).tolist()
    [False, True]
    """
    return np.median(np.asarray(steps, dtype=float)[:, -last:], axis=1) >= best + LOCK_IN_EXTRA
