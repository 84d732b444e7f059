"""Rules that compare two methods run by run: greater, not worse, similar, smaller in every
episode, wet more often.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from fest.experiments.stats import (
    Interval,
    diff_ci,
    episode_matrix,
    paired_diff_ci,
    paired_ratio_ci,
    per_run_mean,
    ratio_ci,
    resample_means,
)
from fest.report.claims.rules.base import (
    BYTE_METRICS,
    MARGIN,
    NO_BYTES,
    SIMILAR,
    TALLY_RULE,
    TRUNCATED,
    Case,
    Decide,
    Evaluate,
    Finding,
    all_truncated,
    bytes_recorded,
    finding_of,
    how_compared,
    method_label,
    same_runs,
    single_finding,
    window_text,
)

__all__ = ["greater", "not_worse", "similar", "smaller_every_episode", "wet_more_often"]


def _pairwise(metric: str, cases: Sequence[Case], first: int, last: int | None,
              decide: Decide) -> Evaluate:
    """Evaluate ``decide(domain, a, b, x, y, rng)`` on the per-run means of every case.

    ``x`` and ``y`` are in run order; a decide function compares them run by run when the
    two curves hold the same runs (:func:`same_runs`), else as independent samples.
    """
    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, a, b in cases:
            if not bytes_recorded(results, reading, domain, (a, b), metric):
                texts.append(f"{domain}: {NO_BYTES}")
                continue
            x = per_run_mean(results, reading, domain, a, metric, first, last)
            y = per_run_mean(results, reading, domain, b, metric, first, last)
            if x is None or y is None:
                texts.append(f"{domain}: not run")
            elif all_truncated(results, reading, domain, (a, b)):
                texts.append(f"{domain}: {TRUNCATED}")
            else:
                paired = len(x) == len(y) and same_runs(results, reading, domain, a, b)
                ok, text = decide(domain, a, b, x, y, rng if paired else None, rng)
                parts.append((domain, ok))
                texts.append(f"{domain}: {text}")
        return finding_of(parts, texts, [d for d, _, _ in cases])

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
    rule = (f"{metric}, mean over {window_text(first, last)} per run; for each of "
            f"{_cases_text(cases, '-')}: the 95% bootstrap CI of the difference of means "
            f"({how_compared(paired)}) is above 0. {TALLY_RULE}")

    def text(a: str, b: str, x: np.ndarray, y: np.ndarray, ci: Interval) -> str:
        return f"{method_label(a)} - {method_label(b)} = {ci}{unit}"

    return rule, _pairwise(metric, cases, first, last, _above_zero(paired, text))


def not_worse(metric: str, cases: Sequence[Case], first: int = 2,
               last: int | None = None, paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) - mean(b) lies below MARGIN x mean(b) (a is not worse)."""
    rule = (f"{metric}, mean over {window_text(first, last)} per run; for each of "
            f"{_cases_text(cases, 'vs')}: the upper end of the 95% bootstrap CI of mean(a) - "
            f"mean(b) ({how_compared(paired)}) is at most {MARGIN:.0%} of mean(b). {TALLY_RULE}")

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
    rule = (f"{metric}, mean over {window_text(first, last)} per run; for each of "
            f"{_cases_text(cases, '/')}: the 95% bootstrap CI of the ratio of means "
            f"({'the same runs resampled for both when paired' if paired else how_compared(False)})"
            " "
            f"lies within [{SIMILAR[0]}, {SIMILAR[1]}]. {TALLY_RULE}")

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


def smaller_every_episode(domain: str, metric: str = "tree_size", first: int = 2,
                           paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: EST minus factored-EST is above 0 in every episode of the window."""
    unit = "bytes" if metric in BYTE_METRICS else "units"
    rule = (f"{domain} {metric}: for every episode {window_text(first, None)}, the 95% bootstrap "
            f"CI of mean EST - mean factored-EST ({how_compared(paired)}) is above 0. Every "
            "episode: holds; at least half: partly; fewer: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        if not bytes_recorded(results, reading, domain, ("est", "fest"), metric):
            return single_finding(domain, "not measured", f"{domain}: {NO_BYTES}")
        est = episode_matrix(results, reading, domain, "est", metric)
        fest = episode_matrix(results, reading, domain, "fest", metric)
        if est is None or fest is None:
            return single_finding(domain, "not measured", f"{domain}: not run")
        if all_truncated(results, reading, domain, ("est", "fest")):
            return single_finding(domain, "not measured", f"{domain}: {TRUNCATED}")
        est, fest = est[:, first - 1:], fest[:, first - 1:]
        if paired and est.shape == fest.shape and same_runs(results, reading, domain, "est",
                                                          "fest"):
            diff = resample_means(est - fest, rng)
        else:
            diff = resample_means(est, rng) - resample_means(fest, rng)
        below = np.percentile(diff, 2.5, axis=0) > 0
        share = float(below.mean())
        verdict = "holds" if below.all() else "partly" if share >= 0.5 else "does not hold"
        return single_finding(domain, verdict,
                              f"factored-EST smaller in {below.sum()} of {below.size} "
                                f"episodes; last episode EST {est[:, -1].mean():.4g}, "
                                f"factored-EST {fest[:, -1].mean():.4g} {unit}")

    return rule, evaluate


def wet_more_often(domain: str, methods: Sequence[str],
                    paired: bool = True) -> tuple[str, Evaluate]:
    """Rule: the EST versions deliver wet more often than Q-learning."""
    cases = [(domain, m, "q") for m in methods]
    rule = (f"{domain}: share of episodes 2-end delivered wet (reward 0.9: 0 < reward < 0.95) "
            f"per run; for each of {_cases_text(cases, '-')}: the 95% bootstrap CI of the "
            f"difference of shares ({how_compared(paired)}) is above 0. {TALLY_RULE}")

    def text(a: str, b: str, x: np.ndarray, y: np.ndarray, ci: Interval) -> str:
        return (f"{method_label(a)} wet {np.mean(x):.0%} - {method_label(b)} "
                f"{np.mean(y):.0%} = {ci}")

    pairwise = _pairwise("wet", cases, 2, None, _above_zero(paired, text))

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        wet = (results["reward"] > 0) & (results["reward"] < 0.95)
        return pairwise(results.assign(wet=wet.astype(float)), reading, rng)

    return rule, evaluate
