"""``fest reproduce``: the experiments of Chapter 4, its figures and its claims table.

The experiments of Sec. 4.1 ("100 experiments are run with 50 episodes") are run for every
reading of Table 4.1 in :data:`fest.settings.READINGS` (THESIS-NOTES 1, 3): coffee, taxi and
room with Q-learning, EST and factored-EST, and taxi-loc with HEXQ as well for Fig. 4.21
(when ``fest.learning.agents.METHODS`` has "hexq"). Then every figure of Chapter 4 is drawn
(:mod:`fest.teaching.figures`) and every claim of the chapter is decided by an explicit rule
(:data:`CLAIMS`): a claim that does not hold is reported, never tuned away.

Sizes (:data:`PLANS`): "full" is the thesis' 100 runs x 50 episodes; "quick" (``make run``)
is 10 runs x 50 episodes with the literal reading's ``max_steps`` capped (its lambda 0.9 makes
taxi episodes run to the 10,000-step limit); any other size is "custom". Each size has its
own folders, ``data/results/<size>/`` and ``data/figures/<size>/``; the claims of the full
size go to ``docs/claims.md``, the others' to their results folder. Output of one size never
goes into another's folder (:func:`check_separate`). Full and custom runs are resumable (one
file per run, :func:`fest.experiments.runs.sweep`); quick runs are computed afresh each time.

The value-iteration summary of the domains (``fest.cli.solve_domain``: each domain's optimal
start-state value) is part of the output, as before.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fest.errors import InvalidSettingsError, ResultsError
from fest.settings import READINGS, Settings
from fest.teaching.figures import METHOD_LABELS, bootstrap_means, episode_matrix, write_figures

__all__ = [
    "CHAPTER4_DOMAINS",
    "CLAIMS",
    "PLANS",
    "VERDICTS",
    "Claim",
    "Finding",
    "Interval",
    "Plan",
    "add_arguments",
    "check_separate",
    "claims_markdown",
    "diff_ci",
    "evaluate_claims",
    "export_notebook_results",
    "folders",
    "load_results",
    "main",
    "mean_ci",
    "per_run_mean",
    "plan_jobs",
    "ratio_ci",
    "reproduce",
    "run_jobs",
    "save_results",
    "shortest_steps",
]

#: The domains of Chapter 4; taxi-loc is only for Fig. 4.21 (HEXQ).
CHAPTER4_DOMAINS = ("coffee", "taxi", "room", "taxi-loc")
#: Methods run on every Chapter 4 domain.
BASE_METHODS = ("q", "est", "fest")
#: The outcomes of a claim's rule.
VERDICTS = ("holds", "partly", "does not hold", "not measured")
#: Resamples of every bootstrap of the claims, and the seed of their streams.
N_BOOT = 2000
CLAIM_SEED = 4
#: "Near optimal": mean steps at most this factor times the shortest path to the goal (it
#: leaves room for epsilon = 0.1 exploration around an optimal greedy policy).
NEAR_OPTIMAL = 1.25
#: "Nearly the same": the CI of a ratio of means lies within this band.
SIMILAR = (0.8, 1.25)
#: "As good as" / "no negative effect": worse by at most this fraction of the reference mean.
MARGIN = 0.10
#: Where the notebook's committed quick-size results live.
NOTEBOOK_RESULTS = Path("data", "results", "notebook", "results.csv")
RESULTS_FILE = "results.csv.gz"
META_FILE = "meta.json"


@dataclass(frozen=True)
class Plan:
    """How big a reproduction is.

    Attributes
    ----------
    runs, episodes : int
    seed : int
    max_steps : mapping reading -> int
        Caps of ``Settings.max_steps`` per reading (a reading not listed keeps its own).

    Examples
    --------
    >>> PLANS["quick"].size, PLANS["full"].size, Plan(runs=3, episodes=5).size
    ('quick', 'full', 'custom')
    >>> PLANS["quick"].settings("literal").max_steps
    300
    """

    runs: int
    episodes: int
    seed: int = 0
    max_steps: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("runs", "episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidSettingsError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidSettingsError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "max_steps", dict(self.max_steps))

    @property
    def size(self) -> str:
        """'quick' or 'full' if this is that plan (seed aside), else 'custom'."""
        for name in ("quick", "full"):
            known = PLANS[name]
            if (self.runs, self.episodes, self.max_steps) == \
                    (known.runs, known.episodes, known.max_steps):
                return name
        return "custom"

    def settings(self, reading: str) -> Settings:
        """The settings of ``reading`` with this plan's cap applied."""
        if reading not in READINGS:
            raise InvalidSettingsError(
                f"unknown reading {reading!r}; expected one of {sorted(READINGS)}")
        settings = READINGS[reading]
        cap = self.max_steps.get(reading)
        return settings if cap is None else settings.replace(max_steps=min(cap,
                                                                           settings.max_steps))


#: The thesis' size and the quick one (a 300-step cap keeps the literal taxi runs in budget).
PLANS = {"full": Plan(runs=100, episodes=50),
         "quick": Plan(runs=10, episodes=50, max_steps={"literal": 300})}


def _has_hexq() -> bool:
    from fest.learning.agents import METHODS

    return "hexq" in METHODS


def plan_jobs(plan: Plan, domains: Iterable[str] = CHAPTER4_DOMAINS,
              readings: Iterable[str] = tuple(READINGS), hexq: bool | None = None) -> list[Any]:
    """The sweep jobs of a reproduction: (reading, domain, method) in that nesting order.

    coffee, taxi and room get Q, EST and factored-EST; taxi-loc (Fig. 4.21) gets them and
    HEXQ, and is left out when HEXQ is not available (``hexq`` default: whether
    ``fest.learning.agents.METHODS`` has it). Other domains are ignored.

    Returns
    -------
    list of fest.experiments.runs.Job

    Examples
    --------
    >>> jobs = plan_jobs(Plan(runs=2, episodes=3), ["taxi", "example"], ["working"], hexq=False)
    >>> [(j.reading, j.domain, j.method) for j in jobs]
    [('working', 'taxi', 'q'), ('working', 'taxi', 'est'), ('working', 'taxi', 'fest')]
    """
    from fest.experiments.runs import Job

    hexq = _has_hexq() if hexq is None else hexq
    jobs = []
    for reading in readings:
        settings = plan.settings(reading)
        for domain in (d for d in CHAPTER4_DOMAINS if d in set(domains)):
            if domain == "taxi-loc" and not hexq:
                continue
            methods = (*BASE_METHODS, "hexq") if domain == "taxi-loc" else BASE_METHODS
            jobs += [Job(domain, m, plan.runs, plan.episodes, plan.seed, settings,
                         reading=reading) for m in methods]
    return jobs


def run_jobs(jobs: Sequence[Any], out: Path, workers: int = 1,
             progress: bool = False) -> pd.DataFrame:
    """Run ``jobs`` with :func:`fest.experiments.runs.sweep` into ``out``; add ``max_steps``.

    Returns
    -------
    pandas.DataFrame
        The sweep's table (``reading, domain, options, method`` and the run columns) with a
        ``max_steps`` column: the cap each row ran under.
    """
    from fest.experiments.runs import sweep

    table = sweep(jobs, out=out, workers=workers, progress=progress)
    caps = {job.reading: job.settings.max_steps for job in jobs}
    return table.assign(max_steps=table["reading"].map(caps))


def folders(size: str, root: Path = Path(".")) -> dict[str, Path]:
    """Output locations of a size: ``results``, ``figures`` and the ``claims`` file.

    Examples
    --------
    >>> {k: v.as_posix() for k, v in folders("quick").items()}
    {'results': 'data/results/quick', 'figures': 'data/figures/quick', 'claims': 'data/results/quick/claims.md'}
    >>> folders("full")["claims"].as_posix()
    'docs/claims.md'
    """  # noqa: E501
    results = root / "data" / "results" / size
    claims = root / "docs" / "claims.md" if size == "full" else results / "claims.md"
    return {"results": results, "figures": root / "data" / "figures" / size, "claims": claims}


def check_separate(size: str, paths: Iterable[Path]) -> None:
    """Refuse output paths that lie in another size's folder (a folder named after it).

    Raises
    ------
    InvalidSettingsError
        If a path has a component named like another size ("quick", "full", "custom").

    Examples
    --------
    >>> check_separate("quick", [Path("data/results/quick")])
    >>> check_separate("quick", [Path("data/results/full")])
    Traceback (most recent call last):
    ...
    fest.errors.InvalidSettingsError: quick output must not go into data/results/full (a 'full' folder); choose another folder
    """  # noqa: E501
    others = {"quick", "full", "custom"} - {size}
    for path in paths:
        clash = others & set(Path(path).parts)
        if clash:
            raise InvalidSettingsError(
                f"{size} output must not go into {Path(path).as_posix()} (a "
                f"{sorted(clash)[0]!r} folder); choose another folder")


def save_results(results: pd.DataFrame, out: Path, meta: Mapping[str, Any]) -> Path:
    """Write the combined table (gzip CSV, reproducible bytes) and its ``meta.json`` into ``out``.

    Returns
    -------
    Path
        The table's file.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    results.to_csv(path, index=False, compression={"method": "gzip", "mtime": 0})
    (out / META_FILE).write_text(json.dumps(dict(meta), indent=2, sort_keys=True) + "\n",
                                 encoding="utf-8")
    return path


def load_results(out: Path, size: str | None = None) -> pd.DataFrame:
    """Read what :func:`save_results` wrote; with ``size``, check it is that size's output.

    Raises
    ------
    ResultsError
        If the files are missing or ``meta.json`` names another size.
    """
    path, meta_path = Path(out) / RESULTS_FILE, Path(out) / META_FILE
    if not path.exists() or not meta_path.exists():
        raise ResultsError(f"no results in {out}: expected {RESULTS_FILE} and {META_FILE}")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    if size is not None and meta.get("size") != size:
        raise ResultsError(
            f"{out} holds {meta.get('size')!r} results, not {size!r}: sizes are never mixed")
    return pd.read_csv(path, keep_default_na=False)


def export_notebook_results(results: pd.DataFrame, path: Path = NOTEBOOK_RESULTS) -> Path:
    """Write the committed results of notebook 09: the table, floats to 4 significant digits.

    Returns
    -------
    Path
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    results.to_csv(path, index=False, float_format="%.4g")
    return path


@cache
def shortest_steps(domain: str) -> float:
    """Fewest steps from the start to a terminal state, by breadth-first search on the model.

    For a deterministic domain (taxi, taxi-loc) this is the step count of the optimal
    policy; several start states are weighted by their probability.

    Raises
    ------
    InvalidSettingsError
        If no terminal state is reachable from a start state.

    Examples
    --------
    >>> shortest_steps("taxi"), shortest_steps("taxi-loc")
    (18.0, 15.0)
    """
    import fest

    env = fest.make(domain)
    mdp = env.to_mdp()
    reachable = (mdp.P > 0).any(axis=0)
    total = 0.0
    for obs, p in env.initial_distribution():
        start = env.state_index(obs)
        seen, frontier, steps = {start}, [start], 0
        while frontier and not mdp.terminal[frontier].any():
            steps += 1
            frontier = sorted({int(t) for s in frontier for t in np.flatnonzero(reachable[s])}
                              - seen)
            seen.update(frontier)
        if not frontier:
            raise InvalidSettingsError(f"{domain}: no terminal state reachable from {obs}")
        total += p * steps
    return total


# --- claims ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95% percentile bootstrap interval."""

    point: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.point:.3g} [{self.low:.3g}, {self.high:.3g}]"


def _boot(values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return bootstrap_means(np.asarray(values, dtype=float).reshape(len(values), -1), rng,
                           N_BOOT)


def _interval(point: float, resampled: np.ndarray) -> Interval:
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
    return _interval(np.mean(a), _boot(a, rng)[:, 0])


def diff_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> Interval:
    """``mean(a) - mean(b)`` of two independent samples of runs, runs of each resampled.

    Examples
    --------
    >>> ci = diff_ci(np.array([5.0, 6.0, 7.0]), np.array([1.0, 2.0]), np.random.default_rng(0))
    >>> ci.point, ci.low > 0
    (4.5, True)
    """
    return _interval(np.mean(a) - np.mean(b), _boot(a, rng)[:, 0] - _boot(b, rng)[:, 0])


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
    resampled = _boot(a, rng)[:, 0] / np.maximum(_boot(b, rng)[:, 0], 1e-300)
    return _interval(np.mean(a) / np.mean(b), resampled)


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


def per_run_mean(results: pd.DataFrame, reading: str, domain: str, method: str, metric: str,
             first: int = 2, last: int | None = None) -> np.ndarray | None:
    """Per-run mean of ``metric`` over episodes ``first..last`` of one curve.

    Parameters
    ----------
    results : pandas.DataFrame
        A results table (:func:`fest.teaching.figures.episode_matrix` reads it).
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
    rule = (f"{domain}: steps in episode 2 (the first with a tree: THESIS-NOTES 9); the upper "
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
        diff = _boot(est, rng) - _boot(fest, rng)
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
            means = _boot(np.hstack([size, seconds]), rng)
            r = _pearson(means[:, :episodes], means[:, episodes:])
            point = _pearson(size.mean(axis=0)[None], seconds.mean(axis=0)[None])[0]
            ci = _interval(point, r)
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


def _header(plan: Plan, size: str, readings: Sequence[str], hexq: bool) -> str:
    lines = [f"# Claims of Chapter 4: {size} reproduction", "",
             "Generated by `fest reproduce`"
             + (" from the full results (do not edit)." if size == "full" else
                " (not the full size: `docs/claims.md` comes from full results only)."),
             "",
             f"- {plan.runs} runs x {plan.episodes} episodes per (reading, domain, method), "
             f"seed {plan.seed}; rules and intervals: `fest.commands.reproduce.CLAIMS`, "
             f"95% percentile "
             f"bootstrap over runs ({N_BOOT} resamples).",
             "- Episode 1 runs with an empty tree; the thesis omits it from its plots "
             "(THESIS-NOTES 9); windows starting at episode 2 leave it out.",
             "- Timing claims are wall-clock times of this machine."]
    for reading in readings:
        s = plan.settings(reading)
        cap = " (capped for this size)" if reading in plan.max_steps else ""
        lines.append(f"- reading `{reading}`: lambda {s.lambda_}, decay every "
                     f"{s.decay_every}, max_steps {s.max_steps:,}{cap}.")
    if not hexq:
        lines.append("- HEXQ is not available (`fest.learning.agents.METHODS` has no 'hexq'): "
                     "taxi-loc and Fig. 4.21 were not run; their claims are not measured.")
    lines.append("- Figs. 4.18-4.20 (active milliseconds) carry no claim in the thesis.")
    return "\n".join(lines)


def _value_iteration_summary(domains: Sequence[str], out: Path) -> None:
    """Each domain's optimal start-state value (the first part of ``fest reproduce``)."""
    from fest.cli import solve_domain, write_summary  # lazy: fest.cli imports this module

    rows = []
    for name in domains:
        row = solve_domain(name)
        rows.append(row)
        print(f"{name:>10}: V*(start) = {row['start_value']:.6g}  states = {row['states']}"
              f"  VI iterations = {row['iterations']}"
              f"  wall time = {row['build_seconds'] + row['solve_seconds']:.2f} s", flush=True)
    for path in write_summary(pd.DataFrame(rows), out):
        print(f"wrote {path}")


def reproduce(plan: Plan, domains: Sequence[str] = CHAPTER4_DOMAINS,
              readings: Sequence[str] = tuple(READINGS), *, workers: int = 1,
              root: Path = Path("."), results_dir: Path | None = None,
              figures_dir: Path | None = None, from_results: bool = False,
              smooth: int | None = None, omit_first: bool = False,
              progress: bool = False) -> pd.DataFrame:
    """Run (or reload) the Chapter 4 experiments; write results, figures and claims.

    Parameters
    ----------
    plan : Plan
    domains, readings : sequence of str
    workers : int
        Processes of the sweep.
    root : Path
        Base of the default folders (:func:`folders`).
    results_dir, figures_dir : Path, optional
        Override the default folders (checked by :func:`check_separate`).
    from_results : bool
        Do not run: reload the saved results of this size and redraw.
    smooth : int, optional
        Moving-average window of the figures (default: none).
    omit_first : bool
        Leave episode 1 out of the figures, as the thesis does.
    progress : bool
        Progress bar of the sweep.

    Returns
    -------
    pandas.DataFrame
        The claims table (:func:`evaluate_claims`).

    Raises
    ------
    InvalidSettingsError
        If an output folder belongs to another size.
    ResultsError
        With ``from_results``, if the saved results are missing or of another size.
    """
    size = plan.size
    paths = folders(size, root)
    results_dir = results_dir or paths["results"]
    figures_dir = figures_dir or paths["figures"]
    check_separate(size, [results_dir, figures_dir, paths["claims"]])
    hexq = _has_hexq()
    if from_results:
        results = load_results(results_dir, size)
    else:
        jobs = plan_jobs(plan, domains, readings, hexq)
        if not jobs:
            print("no Chapter 4 domain selected: no learning experiments")
            return evaluate_claims(pd.DataFrame(columns=["reading"]), readings=[])
        started = time.perf_counter()
        if size == "quick":  # regenerated every time: the run files are not kept
            with tempfile.TemporaryDirectory(prefix="fest-quick-") as scratch:
                results = run_jobs(jobs, Path(scratch), workers, progress)
        else:  # resumable: one file per run under results/runs
            results = run_jobs(jobs, results_dir / "runs", workers, progress)
        seconds = time.perf_counter() - started
        meta = {"size": size, "runs": plan.runs, "episodes": plan.episodes, "seed": plan.seed,
                "readings": {r: plan.settings(r).to_dict() for r in readings}, "hexq": hexq,
                "domains": sorted({j.domain for j in jobs})}
        print(f"wrote {save_results(results, results_dir, meta)} ({len(jobs)} jobs, "
              f"experiments wall time {seconds:.1f} s)")
    if not hexq:
        print("note: fest.learning.agents.METHODS has no 'hexq': taxi-loc and Fig. 4.21 "
              "are skipped")
    figures = write_figures(results, figures_dir, smooth=smooth, omit_first=omit_first,
                            seed=plan.seed)
    print(f"wrote {len(figures)} figures into {figures_dir}")
    claims = evaluate_claims(results)
    names = list(dict.fromkeys(claims["reading"]))
    paths["claims"].parent.mkdir(parents=True, exist_ok=True)
    paths["claims"].write_text(claims_markdown(claims, _header(plan, size, names, hexq)),
                               encoding="utf-8")
    claims.to_csv(results_dir / "claims.csv", index=False)
    print(f"wrote {paths['claims']}")
    return claims


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``fest reproduce`` on ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--quick", "--domains", "taxi", "--runs", "3"])
    >>> args.quick, args.domains, args.runs, args.workers
    (True, ['taxi'], 3, 1)
    """
    from fest.cli import REPRODUCE_DOMAINS, count  # lazy: fest.cli imports this module

    parser.add_argument("--quick", action="store_true",
                        help="the short reproduction (10 runs, literal max_steps 300), into "
                             "data/results/quick/ and data/figures/quick/")
    parser.add_argument("--domains", nargs="+", metavar="D", choices=REPRODUCE_DOMAINS,
                        default=list(REPRODUCE_DOMAINS),
                        help="domains to solve by value iteration; those of Chapter 4 "
                             f"({', '.join(CHAPTER4_DOMAINS)}) are also learned "
                             f"(default: all of {', '.join(REPRODUCE_DOMAINS)})")
    parser.add_argument("--readings", nargs="+", metavar="R", choices=list(READINGS),
                        default=list(READINGS),
                        help=f"readings of Table 4.1 (default: {' '.join(READINGS)})")
    parser.add_argument("--runs", type=count(1), metavar="N",
                        help="runs per method (100; quick 10)")
    parser.add_argument("--episodes", type=count(1), metavar="N", help="episodes per run (50)")
    parser.add_argument("--max-steps", type=count(1), metavar="N",
                        help="cap max_steps of every reading (default: quick caps literal "
                             "at 300, full caps nothing)")
    parser.add_argument("--seed", type=count(0), default=0, help="master seed (0)")
    parser.add_argument("--workers", type=count(1), default=1, metavar="N",
                        help="worker processes of the sweep (1)")
    parser.add_argument("--smooth", type=int, metavar="W",
                        help="moving average over W episodes in the figures (default: none)")
    parser.add_argument("--omit-first", action="store_true",
                        help="leave episode 1 out of the figures, as the thesis does (default: "
                             "drawn and shaded)")
    parser.add_argument("--from-results", action="store_true",
                        help="do not run: redraw figures and claims from the saved results")
    parser.add_argument("--notebook", action="store_true",
                        help=f"with --quick: also write notebook 09's committed results "
                             f"({NOTEBOOK_RESULTS.as_posix()})")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="results folder (default: data/results/<size>/)")
    parser.add_argument("--figures", type=Path, metavar="DIR",
                        help="figures folder (default: data/figures/<size>/)")


def _plan_of(args: argparse.Namespace) -> Plan:
    base = PLANS["quick" if args.quick else "full"]
    caps = dict(base.max_steps)
    if args.max_steps is not None:
        caps = dict.fromkeys(READINGS, args.max_steps)
    return Plan(runs=base.runs if args.runs is None else args.runs,
                episodes=base.episodes if args.episodes is None else args.episodes,
                seed=args.seed, max_steps=caps)


def main(args: argparse.Namespace) -> int:
    """Run ``fest reproduce`` with the options of :func:`add_arguments`; return the exit code.

    Prints each domain's optimal start-state value (value iteration), then runs the
    Chapter 4 experiments, writes the figures and the claims, prints the claims' verdicts
    and the total wall time.
    """
    started = time.perf_counter()
    plan = _plan_of(args)
    size = plan.size
    if args.notebook and size != "quick":
        raise InvalidSettingsError(
            f"--notebook writes quick-size results for notebook 09; this run is {size!r}: "
            "add --quick and leave --runs, --episodes and --max-steps out")
    paths = folders(size)
    results_dir = args.out or paths["results"]
    check_separate(size, [results_dir, args.figures or paths["figures"]])
    _value_iteration_summary(args.domains, results_dir)
    claims = reproduce(plan, args.domains, args.readings, workers=args.workers,
                       results_dir=results_dir, figures_dir=args.figures,
                       from_results=args.from_results, smooth=args.smooth,
                       omit_first=args.omit_first)
    if args.notebook:
        print(f"wrote {export_notebook_results(load_results(results_dir, size))}")
    if len(claims):
        wide = claims.pivot(index="claim", columns="reading", values="verdict")
        print(wide.reindex([c.id for c in CLAIMS if c.id in wide.index]).to_string())
    print(f"fest reproduce ({size}): wall time {time.perf_counter() - started:.1f} s")
    return 0

