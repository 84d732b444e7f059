"""What every claim rule shares: the verdicts, the thresholds of the words, a finding and its tally.

Each rule builder of this package returns ``(rule, evaluate)``: the rule in words, generated from
the same parameters as ``evaluate(results, reading, rng) -> Finding``, which decides it from the
per-run curves of a results table. :mod:`fest.report.claims.catalogue` puts them together into the
claims of Chapter 4; docs/ambiguities.md#claims gives every choice.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import pandas as pd

import fest.domains
from fest.experiments.stats import (
    episode_matrix,
)
from fest.learning.methods import METHOD_LABELS
from fest.models import dp

__all__ = [
    "BYTE_METRICS",
    "LOCK_IN_EXTRA",
    "MARGIN",
    "NEAR_OPTIMAL",
    "NO_BYTES",
    "SIGNIFICANT_DROP",
    "SIMILAR",
    "SIZE_DOMAINS",
    "SIZE_VARIES",
    "TALLY_RULE",
    "TREE_DOMAINS",
    "TRUNCATED",
    "VERDICTS",
    "VERDICT_MEANINGS",
    "Finding",
    "all_truncated",
    "bytes_recorded",
    "episode_text",
    "finding_of",
    "how_compared",
    "method_label",
    "never_finished",
    "previous_unpaired",
    "run_indices",
    "same_runs",
    "shortest_steps",
    "single_finding",
    "tally",
    "verdict_of",
    "window_text",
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


def single_finding(domain: str, verdict: str, measured: str) -> Finding:
    """The finding of a rule about one domain."""
    return Finding(verdict, measured, ((domain, verdict),))


Evaluate = Callable[[pd.DataFrame, str, np.random.Generator], Finding]

def window_text(first: int, last: int | None) -> str:
    """The episodes of a window in words ("episodes 2-end", "the last 10 episodes")."""
    if first < 0:
        return f"the last {-first} episodes"
    return f"episodes {first}-{last if last is not None else 'end'}"


def method_label(method: str) -> str:
    """The label of ``method`` on the claims page ("EST", "factored-EST", ...)."""
    return METHOD_LABELS.get(method, method)


def verdict_of(parts: Sequence[bool]) -> str:
    """All true: "holds"; some: "partly"; none: "does not hold"; no part: "not measured"."""
    if not parts:
        return "not measured"
    return "holds" if all(parts) else "partly" if any(parts) else "does not hold"


def tally(parts: Sequence[bool], cases: int) -> str:
    """The verdict of the measured ``parts`` of ``cases``: "holds" needs every case measured."""
    verdict = verdict_of(parts)
    return "partly" if verdict == "holds" and len(parts) < cases else verdict


def finding_of(parts: Sequence[tuple[str, bool]], texts: Sequence[str],
             cases: Sequence[str]) -> Finding:
    """The finding of the measured ``parts`` ((domain, ok) per measured case) of ``cases``
    (the domain of every case): overall, and per domain by the same tally."""
    by_domain = tuple((d, tally([ok for e, ok in parts if e == d], list(cases).count(d)))
                      for d in dict.fromkeys(cases))
    return Finding(tally([ok for _, ok in parts], len(cases)), "; ".join(texts), by_domain)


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


def run_indices(results: pd.DataFrame, reading: str, domain: str, method: str) -> list[int]:
    """The sorted run indices of one curve of ``results``."""
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & (results["method"] == method)]
    return sorted(rows["run"].unique().tolist())


def same_runs(results: pd.DataFrame, reading: str, domain: str, a: str, b: str) -> bool:
    """True if both curves hold the same run indices (paired runs are compared run by run)."""
    return run_indices(results, reading, domain, a) == run_indices(results, reading, domain, b)


#: What a bytes case says when the run did not record bytes (``measure_bytes`` off).
NO_BYTES = "bytes not recorded: not measured"
#: The metrics in bytes: a structure's deep bytes and the bytes of its packed copy.
BYTE_METRICS = ("tree_bytes", "tree_packed_bytes")


def bytes_recorded(results: pd.DataFrame, reading: str, domain: str, methods: Sequence[str],
              metric: str) -> bool:
    """False for a bytes metric that these curves did not record (column absent or all 0)."""
    if metric not in BYTE_METRICS:
        return True
    if metric not in results.columns:
        return False
    rows = results[(results["reading"] == reading) & (results["domain"] == domain)
                   & results["method"].isin(methods)]
    return bool((rows[metric] > 0).any())


#: How a rule over several cases tallies its verdict (the words every such rule ends with).
TALLY_RULE = ("All: holds; some: partly; none: does not hold (holds needs every case measured, "
              "else partly)")


def how_compared(paired: bool) -> str:
    """How two methods' runs are compared, in words (paired differences or two samples)."""
    return ("the per-run difference on paired runs (independent samples if the runs are not "
            "paired)" if paired else "runs of each method resampled separately")


def previous_unpaired(builder: Callable[..., tuple[str, Evaluate]], *args: object,
                       **options: object) -> tuple[str, Evaluate]:
    """The rule as it was before paired comparisons: the same builder, unpaired."""
    return builder(*args, paired=False, **options)


def episode_text(episode: float) -> str:
    """An episode number in words ("never" when there is none)."""
    return "never" if not np.isfinite(episode) else f"{episode:g}"
