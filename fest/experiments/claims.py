"""The claims of Chapter 4, each decided by an explicit rule over a results table.

Every claim of the chapter is one entry of :data:`CLAIMS`: the thesis' words, the rule in
words, and the function that decides it from the per-run curves of a results table
(:func:`fest.experiments.runs.run` with ``reading``, ``domain`` and ``method`` columns). A
claim that does not hold is reported, never tuned away. Intervals are 95% percentile
bootstraps over runs (:mod:`fest.experiments.stats`).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import pandas as pd

import fest.domains
from fest.experiments.reproduction import Plan
from fest.experiments.stats import (
    N_BOOT,
    diff_ci,
    episode_matrix,
    mean_ci,
    per_run_mean,
    percentile_interval,
    ratio_ci,
    resample_means,
)
from fest.learning.agents import METHOD_LABELS
from fest.models import dp

__all__ = [
    "CLAIMS",
    "CLAIM_SEED",
    "MARGIN",
    "NEAR_OPTIMAL",
    "SIMILAR",
    "TRUNCATED",
    "VERDICTS",
    "Claim",
    "Finding",
    "claims_header",
    "claims_markdown",
    "evaluate_claims",
    "first_near_optimal",
    "measured_markdown",
    "measured_table",
    "shortest_steps",
]

#: The outcomes of a claim's rule.
VERDICTS = ("holds", "partly", "does not hold", "not measured")


#: Master seed of the claims' bootstrap (one stream per claim and reading).
CLAIM_SEED = 4


#: "Near optimal": mean steps at most this factor times the shortest path to the goal (it
#: leaves room for epsilon = 0.1 exploration around an optimal greedy policy).
NEAR_OPTIMAL = 1.25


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
    """A claim's verdict (one of :data:`VERDICTS`) and what was measured."""

    verdict: str
    measured: str


Evaluate = Callable[[pd.DataFrame, str, np.random.Generator], Finding]


@dataclass(frozen=True)
class Claim:
    """One claim of Chapter 4 and the rule that decides it.

    Attributes
    ----------
    id : str
    figures : str
        The figures or section it is about.
    thesis : str
        The thesis' words.
    rule : str
        The rule, in words (generated with ``evaluate`` from the same parameters).
    evaluate : callable (results, reading, rng) -> Finding
    """

    id: str
    figures: str
    thesis: str
    rule: str
    evaluate: Evaluate


def _window(first: int, last: int | None) -> str:
    if first < 0:
        return f"the last {-first} episodes"
    return f"episodes {first}-{last if last is not None else 'end'}"


def _label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def _verdict(parts: Sequence[bool]) -> str:
    if not parts:
        return "not measured"
    return "holds" if all(parts) else "partly" if any(parts) else "does not hold"


def _finding(parts: Sequence[bool], texts: Sequence[str], cases: int) -> Finding:
    """The verdict of the measured ``parts`` of ``cases``: "holds" needs every case measured."""
    verdict = _verdict(parts)
    if verdict == "holds" and len(parts) < cases:
        verdict = "partly"
    return Finding(verdict, "; ".join(texts))


Case = tuple[str, str, str]  # (domain, method a, method b)


#: What a case says when every episode of its curves hit max_steps (so no tree was built).
TRUNCATED = "every episode truncated at max_steps: not measured"


def _all_truncated(results: pd.DataFrame, reading: str, domain: str,
                   methods: Sequence[str]) -> bool:
    """True if the curves exist and every one of their episodes was truncated."""
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & results["method"].isin(methods)]
    return bool(len(rows)) and bool(rows["truncated"].astype(bool).all())


Decide = Callable[[str, str, str, np.ndarray, np.ndarray, np.random.Generator],
                  tuple[bool, str]]


def _pairwise(metric: str, cases: Sequence[Case], first: int, last: int | None,
              decide: Decide) -> Evaluate:
    """Evaluate ``decide(domain, a, b, x, y, rng)`` on the per-run means of every case."""
    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, a, b in cases:
            x = per_run_mean(results, reading, domain, a, metric, first, last)
            y = per_run_mean(results, reading, domain, b, metric, first, last)
            if x is None or y is None:
                texts.append(f"{domain}: not run")
            elif _all_truncated(results, reading, domain, (a, b)):
                texts.append(f"{domain}: {TRUNCATED}")
            else:
                ok, text = decide(domain, a, b, x, y, rng)
                parts.append(ok)
                texts.append(f"{domain}: {text}")
        return _finding(parts, texts, len(cases))

    return evaluate


def _cases_text(cases: Sequence[Case], sign: str) -> str:
    return ", ".join(f"{d}: {_label(a)} {sign} {_label(b)}" for d, a, b in cases)


_TALLY = ("All: holds; some: partly; none: does not hold (holds needs every case measured, "
          "else partly)")


def _greater(metric: str, cases: Sequence[Case], first: int = 2, last: int | None = None,
             unit: str = "") -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) - mean(b) (per-run means over the window) is above 0."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, '-')}: the 95% bootstrap CI of the difference of means is "
            f"above 0. {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> tuple[bool, str]:
        ci = diff_ci(x, y, rng)
        return ci.low > 0, f"{_label(a)} - {_label(b)} = {ci}{unit}"

    return rule, _pairwise(metric, cases, first, last, decide)


def _not_worse(metric: str, cases: Sequence[Case], first: int = 2,
               last: int | None = None) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) - mean(b) lies below MARGIN x mean(b) (a is not worse)."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, 'vs')}: the upper end of the 95% bootstrap CI of mean(a) - "
            f"mean(b) is at most {MARGIN:.0%} of mean(b). {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> tuple[bool, str]:
        ci, bound = diff_ci(x, y, rng), MARGIN * float(np.mean(y))
        return ci.high <= bound, f"{_label(a)} - {_label(b)} = {ci} (margin {bound:.3g})"

    return rule, _pairwise(metric, cases, first, last, decide)


def _similar(metric: str, cases: Sequence[Case], first: int = 2,
             last: int | None = None) -> tuple[str, Evaluate]:
    """Rule: the CI of mean(a) / mean(b) lies within SIMILAR."""
    rule = (f"{metric}, mean over {_window(first, last)} per run; for each of "
            f"{_cases_text(cases, '/')}: the 95% bootstrap CI of the ratio of means lies within "
            f"[{SIMILAR[0]}, {SIMILAR[1]}]. {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> tuple[bool, str]:
        if np.mean(y) <= 0:
            return bool(np.mean(x) <= 0), f"{_label(b)} mean 0, {_label(a)} {np.mean(x):.3g}"
        ci = ratio_ci(x, y, rng)
        return (SIMILAR[0] <= ci.low and ci.high <= SIMILAR[1],
                f"{_label(a)} / {_label(b)} = {ci}")

    return rule, _pairwise(metric, cases, first, last, decide)


def _first_near_optimal(domain: str, methods: Sequence[str], low: int,
                        high: int) -> tuple[str, Evaluate]:
    """Rule: the first episode >= 2 whose mean steps are near optimal lies in [low, high]."""
    rule = (f"{domain}: the first episode >= 2 whose mean steps over runs are at most "
            f"{NEAR_OPTIMAL} x the shortest path (breadth-first search on the model) is in "
            f"{low}..{high}, for each of {', '.join(map(_label, methods))}. All: holds; "
            "some, or reached outside the range: partly; never reached: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        best = shortest_steps(domain)
        parts, texts, reached = [], [], []
        for method in methods:
            values = episode_matrix(results, reading, domain, method, "steps")
            if values is None:
                texts.append(f"{_label(method)}: not run")
                continue
            mean = values.mean(axis=0)
            near = [e + 1 for e in range(1, len(mean)) if mean[e] <= NEAR_OPTIMAL * best]
            first = near[0] if near else None
            parts.append(first is not None and low <= first <= high)
            reached.append(first is not None)
            texts.append(f"{_label(method)}: first near-optimal episode {first or 'never'} "
                         f"(shortest path {best:g})")
        found = _finding(parts, texts, len(methods))
        if found.verdict == "does not hold" and any(reached):
            return Finding("partly", found.measured)
        return found

    return rule, evaluate


def _q_not_optimal(domain: str) -> tuple[str, Evaluate]:
    rule = (f"{domain}: Q-learning's mean steps over the last 5 episodes per run; the lower "
            f"end of its 95% bootstrap CI is above {NEAR_OPTIMAL} x the shortest path")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        x = per_run_mean(results, reading, domain, "q", "steps", -5)
        if x is None:
            return Finding("not measured", f"{domain}: not run")
        ci, best = mean_ci(x, rng), shortest_steps(domain)
        return Finding(_verdict([ci.low > NEAR_OPTIMAL * best]),
                       f"Q-learning, last 5 episodes: {ci} steps; shortest path {best:g}")

    return rule, evaluate


def _first_tree_episode_optimal(domain: str, methods: Sequence[str]) -> tuple[str, Evaluate]:
    rule = (f"{domain}: steps in episode 2 (the first with a tree: "
            "docs/ambiguities.md#first-episode); the upper "
            f"end of the 95% bootstrap CI of the mean is at most {NEAR_OPTIMAL} x the shortest "
            f"path, for each of {', '.join(map(_label, methods))}. Episode 1 is reported")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        best = shortest_steps(domain)
        parts, texts = [], []
        for method in methods:
            first = per_run_mean(results, reading, domain, method, "steps", 1, 1)
            second = per_run_mean(results, reading, domain, method, "steps", 2, 2)
            if first is None or second is None:
                texts.append(f"{_label(method)}: not run")
                continue
            ci = mean_ci(second, rng)
            parts.append(ci.high <= NEAR_OPTIMAL * best)
            texts.append(f"{_label(method)}: episode 1 {np.mean(first):.3g}, episode 2 {ci} "
                         f"steps")
        return _finding(parts, [*texts, f"shortest path {best:g}"], len(methods))

    return rule, evaluate


def _smaller_every_episode(domain: str) -> tuple[str, Evaluate]:
    rule = (f"{domain}: for every episode, the 95% bootstrap CI of mean EST size - mean "
            "factored-EST size is above 0. Every episode: holds; at least half: partly; "
            "fewer: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        est = episode_matrix(results, reading, domain, "est", "tree_size")
        fest = episode_matrix(results, reading, domain, "fest", "tree_size")
        if est is None or fest is None:
            return Finding("not measured", f"{domain}: not run")
        if _all_truncated(results, reading, domain, ("est", "fest")):
            return Finding("not measured", f"{domain}: {TRUNCATED}")
        diff = resample_means(est, rng) - resample_means(fest, rng)
        below = np.percentile(diff, 2.5, axis=0) > 0
        share = float(below.mean())
        verdict = "holds" if below.all() else "partly" if share >= 0.5 else "does not hold"
        return Finding(verdict, f"factored-EST smaller in {below.sum()} of {below.size} "
                                f"episodes; last episode EST {est[:, -1].mean():.4g}, "
                                f"factored-EST {fest[:, -1].mean():.4g} units")

    return rule, evaluate


def _pruning_drop(cases: Sequence[tuple[str, str]], latest_peak: int) -> tuple[str, Evaluate]:
    rule = ("tree_size; for each of " + ", ".join(f"{d} {_label(m)}" for d, m in cases)
            + f": the mean size peaks at an episode <= {latest_peak} and the 95% bootstrap CI "
              "of (size at the peak episode - size at the last episode), paired within runs, "
              "is above 0. All: holds; some: partly; none: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, method in cases:
            values = episode_matrix(results, reading, domain, method, "tree_size")
            if values is None or _all_truncated(results, reading, domain, (method,)):
                texts.append(f"{domain} {_label(method)}: "
                             + ("not run" if values is None else TRUNCATED))
                continue
            peak = int(np.argmax(values.mean(axis=0)))
            ci = mean_ci(values[:, peak] - values[:, -1], rng)
            parts.append(peak + 1 <= latest_peak and ci.low > 0)
            texts.append(f"{domain} {_label(method)}: peak at episode {peak + 1}, drop to the "
                         f"end {ci}")
        return _finding(parts, texts, len(cases))

    return rule, evaluate


def _stable(domain: str, method: str, start: int, tolerance: float) -> tuple[str, Evaluate]:
    rule = (f"{domain} {_label(method)}: per run, the mean over episodes {start}-end of "
            f"|size(e) - size(e-1)| / max(size(e-1), 1); the upper end of the 95% bootstrap CI "
            f"of its mean over runs is at most {tolerance:.0%}")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        values = episode_matrix(results, reading, domain, method, "tree_size")
        if values is None or values.shape[1] < start:
            return Finding("not measured", f"{domain}: not run")
        if _all_truncated(results, reading, domain, (method,)):
            return Finding("not measured", f"{domain}: {TRUNCATED}")
        before, after = values[:, start - 2:-1], values[:, start - 1:]
        change = (np.abs(after - before) / np.maximum(before, 1)).mean(axis=1)
        ci = mean_ci(change, rng)
        return Finding(_verdict([ci.high <= tolerance]),
                       f"mean relative change per episode from episode {start}: {ci}")

    return rule, evaluate


def _follows_size(cases: Sequence[tuple[str, str]], threshold: float) -> tuple[str, Evaluate]:
    rule = ("for each of " + ", ".join(f"{d} {_label(m)}" for d, m in cases)
            + ": the Pearson correlation over episodes between mean update time and mean size, "
              f"runs resampled (same runs for both); the lower end of its 95% bootstrap CI is "
              f"above {threshold}. All: holds; some: partly; none: does not hold")

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        parts, texts = [], []
        for domain, method in cases:
            size = episode_matrix(results, reading, domain, method, "tree_size")
            seconds = episode_matrix(results, reading, domain, method, "update_seconds")
            if size is None or seconds is None or _all_truncated(results, reading, domain,
                                                                 (method,)):
                texts.append(f"{domain} {_label(method)}: "
                             + ("not run" if size is None else TRUNCATED))
                continue
            episodes = size.shape[1]
            means = resample_means(np.hstack([size, seconds]), rng)
            r = _pearson(means[:, :episodes], means[:, episodes:])
            point = _pearson(size.mean(axis=0)[None], seconds.mean(axis=0)[None])[0]
            ci = percentile_interval(point, r)
            parts.append(ci.low > threshold)
            texts.append(f"{domain} {_label(method)}: r = {ci}")
        return _finding(parts, texts, len(cases))

    return rule, evaluate


def _pearson(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row-wise Pearson correlation of two (rows, n) arrays; 0 where a row is constant."""
    dx, dy = x - x.mean(axis=1, keepdims=True), y - y.mean(axis=1, keepdims=True)
    norm = np.sqrt((dx ** 2).sum(axis=1) * (dy ** 2).sum(axis=1))
    return np.divide((dx * dy).sum(axis=1), norm, out=np.zeros(len(x)), where=norm > 0)


def _wet_more_often(domain: str, methods: Sequence[str]) -> tuple[str, Evaluate]:
    cases = [(domain, m, "q") for m in methods]
    rule = (f"{domain}: share of episodes 2-end delivered wet (reward 0.9: 0 < reward < 0.95) "
            f"per run; for each of {_cases_text(cases, '-')}: the 95% bootstrap CI of the "
            f"difference of shares is above 0. {_TALLY}")

    def decide(domain: str, a: str, b: str, x: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> tuple[bool, str]:
        ci = diff_ci(x, y, rng)
        return ci.low > 0, f"{_label(a)} wet {np.mean(x):.0%} - {_label(b)} {np.mean(y):.0%} = {ci}"

    pairwise = _pairwise("wet", cases, 2, None, decide)

    def evaluate(results: pd.DataFrame, reading: str, rng: np.random.Generator) -> Finding:
        wet = (results["reward"] > 0) & (results["reward"] < 0.95)
        return pairwise(results.assign(wet=wet.astype(float)), reading, rng)

    return rule, evaluate


_SIZE_DOMAINS = ("taxi", "room")


_ALL = ("coffee", "taxi", "room")


#: The claims of Chapter 4, in the order of the chapter.
CLAIMS: tuple[Claim, ...] = (
    Claim("steps-taxi-room", "4.4, 4.5",
          "The results of taxi and room domains show the advantage of EST more clearly.",
          *_greater("steps", [(d, "q", m) for d in _SIZE_DOMAINS for m in ("est", "fest")])),
    Claim("steps-coffee-early", "4.3",
          "In all of the problem instances, using one of the EST versions on top of the RL "
          "algorithm speeds up the learning rate.",
          *_greater("steps", [("coffee", "q", m) for m in ("est", "fest")], 2, 6)),
    Claim("coffee-q-by-7th", "4.3",
          "in coffee-robot domain, Q-learning also performs as good as other cases by the 7th "
          "step.", *_not_worse("steps", [("coffee", "q", m) for m in ("est", "fest")], 7)),
    Claim("taxi-est-optimal-soon", "4.4",
          "determinism in taxi domain leads to finding an optimal policy in a very short time "
          "with EST and factored-EST", *_first_near_optimal("taxi", ("est", "fest"), 2, 5)),
    Claim("taxi-q-not-optimal", "4.4",
          "Q-learning algorithm cannot achieve it even after 50th episode.",
          *_q_not_optimal("taxi")),
    Claim("coffee-fest-smaller", "4.6",
          "In coffee-robot domain ... factored-EST performs better than EST in all of the "
          "episodes.", *_smaller_every_episode("coffee")),
    Claim("fest-larger-early", "4.7, 4.8",
          "in other two domains, factored-EST uses more memory in the early episodes.",
          *_greater("tree_size", [(d, "fest", "est") for d in _SIZE_DOMAINS], 1, 5)),
    Claim("fest-smaller-after-pruning", "4.7, 4.8",
          "After pruning starts, ... factored-EST outperforms EST in a short time.",
          *_greater("tree_size", [(d, "est", "fest") for d in _SIZE_DOMAINS], -10)),
    Claim("pruning-drop-before-5th", "4.7, 4.8, 4.10, 4.11",
          "After pruning starts, unnecessary parts are deleted from the trees which causes a "
          "significant drop in both plots; ... the first pruning operation starts before the "
          "5th episode.",
          *_pruning_drop([(d, m) for d in _SIZE_DOMAINS for m in ("est", "fest")], 5)),
    Claim("taxi-fest-stable-by-5th", "4.7",
          "the structure of the factored-EST becomes stable before the 5th episode.",
          *_stable("taxi", "fest", 5, 0.05)),
    Claim("taxi-sizes-similar-after-15", "4.7",
          "both factored-EST and EST use nearly the same amount of memory after 15th step",
          *_similar("tree_size", [("taxi", "fest", "est")], 15)),
    Claim("fest-update-slower", "4.9-4.11",
          "All these extra processes result in more time consumption than classical EST "
          "algorithm.",
          *_greater("update_seconds", [(d, "fest", "est") for d in _ALL], 1, None, " s")),
    Claim("update-time-follows-size", "4.9-4.11",
          "time consumption is directly proportional to the size of the tree.",
          *_follows_size([(d, m) for d in _ALL for m in ("est", "fest")], 0.5)),
    Claim("taxi-update-times-converge", "4.10",
          "in taxi domain, in a short time, results of both versions become very similar.",
          *_similar("update_seconds", [("taxi", "fest", "est")], 11)),
    Claim("coffee-q-more-reward", "4.12",
          "In coffee-robot domain, Q-learning algorithm performs better than EST versions.",
          *_greater("reward_per_step", [("coffee", "q", m) for m in ("est", "fest")])),
    Claim("coffee-est-gets-wet", "4.12",
          "EST versions first find a solution without taking the umbrella and the robot gets "
          "wet while delivering the coffee.", *_wet_more_often("coffee", ("est", "fest"))),
    Claim("taxi-est-more-reward", "4.13",
          "since EST and factored-EST finish the task in fewer number of steps, average reward "
          "per step results are better than Q-learning algorithm.",
          *_greater("reward_per_step", [("taxi", m, "q") for m in ("est", "fest")])),
    Claim("room-shorter-more-reward", "4.14",
          "finding a shorter path increases average rewards per step.",
          *_greater("reward_per_step", [("room", m, "q") for m in ("est", "fest")])),
    Claim("active-steps-similar", "4.15-4.17",
          "In all of the problems, both EST and factored-EST contribute to the solutions in "
          "nearly the same number of steps.",
          *_similar("active_steps", [(d, "fest", "est") for d in _ALL])),
    Claim("hexq-better-than-q", "4.21", "HEXQ performs better than Q-learning",
          *_greater("steps", [("taxi-loc", "q", "hexq")])),
    Claim("hexq-about-10-episodes", "4.21",
          "it takes approximately 10 episodes to approach optimal solution.",
          *_first_near_optimal("taxi-loc", ("hexq",), 5, 15)),
    Claim("taxi-loc-est-first-episode", "4.21",
          "EST and factored-EST eliminate the unnecessary steps from the first history and "
          "finds the desired solution in the first episode.",
          *_first_tree_episode_optimal("taxi-loc", ("est", "fest"))),
    Claim("fest-no-slower-learning", "4.3-4.5, Sec. 4.3",
          "there is no negative effect of factored-EST implementation on learning rate",
          *_not_worse("steps", [(d, "fest", "est") for d in _ALL])),
    Claim("fest-less-memory", "4.6-4.8, Sec. 4.3",
          "The results show that, factored-EST outperforms EST in memory usage.",
          *_greater("tree_size", [(d, "est", "fest") for d in _ALL], 1)),
)


def evaluate_claims(results: pd.DataFrame, claims: Sequence[Claim] = CLAIMS,
                    readings: Sequence[str] | None = None) -> pd.DataFrame:
    """Decide every claim under every reading of ``results``.

    Each (claim, reading) has its own bootstrap stream, seeded from :data:`CLAIM_SEED` and
    the CRC-32 of both names: same results, same table.

    Returns
    -------
    pandas.DataFrame
        One row per (claim, reading): ``claim, figures, thesis, rule, reading, measured,
        verdict``.
    """
    names = sorted(results["reading"].unique()) if readings is None else list(readings)
    rows = []
    for claim in claims:
        for reading in names:
            rng = np.random.default_rng([CLAIM_SEED, zlib.crc32(claim.id.encode()),
                                         zlib.crc32(reading.encode())])
            found = claim.evaluate(results, reading, rng)
            rows.append({"claim": claim.id, "figures": claim.figures, "thesis": claim.thesis,
                         "rule": claim.rule, "reading": reading, "measured": found.measured,
                         "verdict": found.verdict})
    return pd.DataFrame(rows, columns=["claim", "figures", "thesis", "rule", "reading",
                                       "measured", "verdict"])


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def claims_markdown(table: pd.DataFrame, header: str) -> str:
    """The claims table as markdown: one row per claim, measured and verdict per reading."""
    readings = list(dict.fromkeys(table["reading"]))
    columns = ["claim", "figures", "thesis", "rule"]
    for reading in readings:
        columns += [f"measured ({reading})", f"verdict ({reading})"]
    lines = [header, "", "| " + " | ".join(columns) + " |",
             "| " + " | ".join("---" for _ in columns) + " |"]
    for claim, rows in table.groupby("claim", sort=False):
        first = rows.iloc[0]
        cells = [f"`{claim}`", first["figures"], f"“{first['thesis']}”", first["rule"]]
        for reading in readings:
            row = rows[rows["reading"] == reading]
            cells += ([row.iloc[0]["measured"], f"**{row.iloc[0]['verdict']}**"]
                      if len(row) else ["", "not measured"])
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def first_near_optimal(steps: np.ndarray, best: float) -> np.ndarray:
    """Per run, the first episode whose steps are at most :data:`NEAR_OPTIMAL` x ``best``.

    Parameters
    ----------
    steps : ndarray, shape (runs, episodes)
    best : float
        The shortest path (:func:`shortest_steps`).

    Returns
    -------
    ndarray, shape (runs,)
        Episode numbers (1-based), NaN for a run that never gets there.

    Examples
    --------
    >>> first_near_optimal(np.array([[40, 18, 15], [50, 30, 25]]), 15).tolist()
    [2.0, nan]
    """
    near = np.asarray(steps, dtype=float) <= NEAR_OPTIMAL * best
    return np.where(near.any(axis=1), near.argmax(axis=1) + 1.0, np.nan)


def measured_table(results: pd.DataFrame, methods: Sequence[str], last: int = 10,
                   domains: Sequence[str] | None = None) -> pd.DataFrame:
    """What is measured where the thesis states no claim (SPITI and TeXDYNA next to the rest).

    Per (reading, domain, method): the runs, the first episode within :data:`NEAR_OPTIMAL` x
    the shortest path per run as median [IQR] over the runs that reach it (and how many
    never do), and the mean steps of the last ``last`` episodes with their 95% bootstrap CI
    over runs (seeded from :data:`CLAIM_SEED`).

    Returns
    -------
    pandas.DataFrame
        Columns ``reading, domain, method, runs, first_near_optimal, never, last_steps,
        last_ci``.
    """
    rows = []
    names = sorted(results["reading"].unique()) if len(results) else []
    domains = sorted(results["domain"].unique()) if domains is None else list(domains)
    for reading in names:
        for domain in domains:
            for method in methods:
                values = episode_matrix(results, reading, domain, method, "steps")
                if values is None:
                    continue
                first = first_near_optimal(values, shortest_steps(domain))
                hit = first[~np.isnan(first)]
                quartiles = np.percentile(hit, [25, 50, 75]) if len(hit) else None
                tail = values[:, -last:].mean(axis=1)
                rng = np.random.default_rng([CLAIM_SEED, zlib.crc32(domain.encode()),
                                             zlib.crc32(method.encode())])
                ci = mean_ci(tail, rng)
                rows.append({
                    "reading": reading, "domain": domain, "method": method,
                    "runs": values.shape[0],
                    "first_near_optimal": "never" if quartiles is None else
                    f"{quartiles[1]:g} [{quartiles[0]:g}, {quartiles[2]:g}]",
                    "never": int(np.isnan(first).sum()),
                    "last_steps": float(tail.mean()),
                    "last_ci": f"[{ci.low:.1f}, {ci.high:.1f}]"})
    return pd.DataFrame(rows, columns=["reading", "domain", "method", "runs",
                                       "first_near_optimal", "never", "last_steps", "last_ci"])


def measured_markdown(table: pd.DataFrame, last: int = 10) -> str:
    """:func:`measured_table` as a markdown section ("" when it is empty)."""
    if not len(table):
        return ""
    lines = ["", "## Measured: no claim in the thesis", "",
             "SPITI and TeXDYNA (Sec. 2.4.2, 2.4.2.2, Alg. 7) are background in the thesis; no "
             "claim of Chapter 4 is about them. Per run, the first episode with steps at most "
             f"{NEAR_OPTIMAL} x the shortest path, median [IQR] over the runs that reach it; "
             f"mean steps of the last {last} episodes, 95% bootstrap CI over runs.", "",
             "| reading | domain | method | runs | first near-optimal episode | runs never | "
             f"mean steps, last {last} | CI |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in table.itertuples(index=False):
        lines.append(f"| {row.reading} | {row.domain} | {_label(row.method)} | {row.runs} | "
                     f"{row.first_near_optimal} | {row.never} | {row.last_steps:.1f} | "
                     f"{row.last_ci} |")
    return "\n".join(lines) + "\n"


def claims_header(plan: Plan, size: str, readings: Sequence[str]) -> str:
    """The header of a claims page: what was run, with which settings, and how it was decided."""
    lines = [f"# Claims of Chapter 4: {size} reproduction", "",
             "Generated by `fest reproduce`"
             + (" from the full results (do not edit)." if size == "full" else
                " (not the full size: `docs/claims.md` comes from full results only)."),
             "",
             f"- {plan.runs} runs x {plan.episodes} episodes per (reading, domain, method), "
             f"seed {plan.seed}; rules and intervals: `fest.experiments.claims.CLAIMS`, "
             f"95% percentile bootstrap over runs ({N_BOOT} resamples).",
             "- Episode 1 runs with an empty tree; the thesis omits it from its plots "
             "(docs/ambiguities.md#first-episode); windows starting at episode 2 leave it out.",
             "- Timing claims are wall-clock times of this machine."]
    for reading in readings:
        s = plan.settings(reading)
        cap = " (capped for this size)" if reading in plan.max_steps else ""
        lines.append(f"- reading `{reading}`: lambda {s.lambda_}, decay every "
                     f"{s.decay_every}, max_steps {s.max_steps:,}{cap}.")
    lines.append("- Figs. 4.18-4.20 (active milliseconds) carry no claim in the thesis.")
    return "\n".join(lines)
