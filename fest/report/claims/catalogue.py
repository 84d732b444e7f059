"""The claims of Chapter 4, each decided by an explicit rule over a results table.

Every claim of the chapter is one entry of :data:`CLAIMS`: the thesis' words, the rule in
words, and the function that decides it from the per-run curves of a results table
(:func:`fest.experiments.runs.run` with ``reading``, ``domain`` and ``method`` columns). A
claim that does not hold is reported, never tuned away, with a "why" computed from the runs
or the model (:mod:`fest.report.claims.explanations`). Intervals are 95% percentile bootstraps
over runs (:mod:`fest.experiments.stats`); methods compared on paired runs (the same run
indices, the reproduction's default) are compared by the per-run difference. A claim whose rule
was changed keeps its previous rule (``Claim.previous``), evaluated on the same results and
shown next to the new verdict. docs/ambiguities.md#claims lists every rule and why.
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fest.experiments.reproduction import (
    THRESHOLD_FACTORS,
    threshold_label,
)
from fest.report.claims import rules
from fest.report.claims.explanations import (
    named_domains,
    why_bytes,
    why_coffee_q_slow,
    why_coffee_tie,
    why_first_tree_episode,
    why_flat,
    why_hexq,
    why_lock_in,
    why_prunes_later,
    why_pruning,
    why_q_greedy,
    why_stability,
    why_threshold_shape,
    why_thresholds_not_swept,
    why_truncated,
    why_update_time,
    why_variables,
)
from fest.report.claims.rules.base import (
    SIZE_DOMAINS,
    TREE_DOMAINS,
    Evaluate,
)

__all__ = ["CLAIMS", "CLAIM_SEED", "Claim", "evaluate_claims"]

#: Master seed of the claims' bootstrap (one stream per claim and reading).
CLAIM_SEED = 4


#: ``why(results, reading, seed) -> text``: why a claim does not hold fully.
Why = Callable[[pd.DataFrame, str, int], str]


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
    previous : (rule, evaluate), optional
        The rule this claim had before its rule was changed, evaluated next to the new one.
    why : callable (results, reading, seed) -> str, optional
        Shown when the verdict is not "holds": why, with the numbers that show it (``seed``:
        the runs' master seed, for a reason that recomputes runs).
    figure : str
        The file name of the figure that shows it (in the figures folder), or "".
    """

    id: str
    figures: str
    thesis: str
    rule: str
    evaluate: Evaluate
    previous: tuple[str, Evaluate] | None = None
    why: Why | None = None
    figure: str = ""


#: The twins of every memory claim: (id suffix, metric). Live bytes are the deep size of the
#: structure as Python holds it, packed bytes those of its read-only copy in flat arrays.
MEMORY_TWINS = (("bytes", "tree_bytes"), ("packed", "tree_packed_bytes"))


def _memory(claim: Claim, build: Callable[[str], tuple[str, Evaluate]]) -> tuple[Claim, ...]:
    """The twins of a memory claim measured in real bytes (:data:`MEMORY_TWINS`):
    ``build(metric)`` gives each its rule and evaluation."""
    twins = []
    for suffix, metric in MEMORY_TWINS:
        rule, evaluate = build(metric)
        why = functools.partial(why_bytes, domains=named_domains(rule), metric=metric)
        twins.append(Claim(f"{claim.id}-{suffix}", claim.figures, claim.thesis, rule, evaluate,
                           why=why, figure=claim.figure))
    return tuple(twins)


_STEPS_CASES = [(d, "q", m) for d in SIZE_DOMAINS for m in ("est", "fest")]


def _claims() -> tuple[Claim, ...]:
    """The claims of Chapter 4, in the order of the chapter (memory claims with their bytes
    and packed-bytes twins)."""
    claims = [
        Claim("steps-taxi-room", "4.4, 4.5",
              "The results of taxi and room domains show the advantage of EST more clearly.",
              *rules.greater("steps", _STEPS_CASES),
              previous=rules.previous_unpaired(rules.greater, "steps", _STEPS_CASES),
              figure="fig4.04_steps_taxi.png"),
        Claim("steps-coffee-early", "4.3",
              "In all of the problem instances, using one of the EST versions on top of the "
              "RL algorithm speeds up the learning rate.",
              *rules.greater("steps", [("coffee", "q", m) for m in ("est", "fest")], 2, 6),
              previous=rules.previous_unpaired(rules.greater, "steps",
                                               [("coffee", "q", m) for m in ("est", "fest")], 2, 6),
              figure="fig4.03_steps_coffee.png"),
        Claim("coffee-q-by-7th", "4.3",
              "in coffee-robot domain, Q-learning also performs as good as other cases by the "
              "7th step.",
              *rules.not_worse("steps", [("coffee", "q", m) for m in ("est", "fest")], 7),
              previous=rules.previous_unpaired(rules.not_worse, "steps",
                                               [("coffee", "q", m) for m in ("est", "fest")], 7),
              why=why_coffee_q_slow, figure="fig4.03_steps_coffee.png"),
        Claim("taxi-est-optimal-soon", "4.4",
              "determinism in taxi domain leads to finding an optimal policy in a very short "
              "time with EST and factored-EST",
              *rules.approaches_optimal("taxi", ("est", "fest"), 2, 5),
              previous=rules.mean_curve_near_optimal("taxi", ("est", "fest"), 2, 5),
              why=why_lock_in, figure="fig4.04_steps_taxi.png"),
        Claim("taxi-q-not-optimal", "4.4",
              "Q-learning algorithm cannot achieve it even after 50th episode.",
              *rules.q_not_optimal("taxi"), why=why_q_greedy, figure="fig4.04_steps_taxi.png"),
    ]
    smaller = Claim("coffee-fest-smaller", "4.6",
                    "In coffee-robot domain ... factored-EST performs better than EST in all "
                    "of the episodes.", *rules.smaller_every_episode("coffee"),
                    previous=rules.smaller_every_episode("coffee", first=1, paired=False),
                    why=why_variables, figure="fig4.06_tree_size_coffee.png")
    early = Claim("fest-larger-early", "4.7, 4.8",
                  "in other two domains, factored-EST uses more memory in the early episodes.",
                  *rules.greater("tree_size", [(d, "fest", "est") for d in SIZE_DOMAINS], 2, 5),
                  previous=rules.previous_unpaired(
                      rules.greater, "tree_size", [(d, "fest", "est") for d in SIZE_DOMAINS], 1, 5),
                  why=why_variables, figure="fig4.07_tree_size_taxi.png")
    after = Claim("fest-smaller-after-pruning", "4.7, 4.8",
                  "After pruning starts, ... factored-EST outperforms EST in a short time.",
                  *rules.greater("tree_size", [(d, "est", "fest") for d in SIZE_DOMAINS], -10),
                  previous=rules.previous_unpaired(
                      rules.greater, "tree_size", [(d, "est", "fest") for d in SIZE_DOMAINS], -10),
                  why=why_variables, figure="fig4.08_tree_size_room.png")
    claims += [
        smaller, *_memory(smaller, lambda m: rules.smaller_every_episode("coffee", m)),
        early, *_memory(early, lambda m: rules.greater(
            m, [(d, "fest", "est") for d in SIZE_DOMAINS], 2, 5)),
        after, *_memory(after, lambda m: rules.greater(
            m, [(d, "est", "fest") for d in SIZE_DOMAINS], -10)),
        Claim("pruning-drop-before-5th", "4.7, 4.8, 4.10, 4.11",
              "After pruning starts, unnecessary parts are deleted from the trees which causes "
              "a significant drop in both plots; ... the first pruning operation starts before "
              "the 5th episode.",
              *rules.pruning_first_peak([(d, m) for d in SIZE_DOMAINS for m in ("est", "fest")], 4),
              previous=rules.pruning_drop([(d, m) for d in SIZE_DOMAINS for m in ("est", "fest")],
                                     5),
              why=why_pruning, figure="fig4.07_tree_size_taxi.png"),
        Claim("pruning-follows-thresholds", "4.7, Sec. 4.2.2",
              "The amount of pruning is directly related with the eligibility threshold "
              "values.",
              *rules.pruning_follows_thresholds([(d, m) for d in SIZE_DOMAINS
                                            for m in ("est", "fest")]),
              why=why_thresholds_not_swept, figure="thresholds.png"),
        Claim("thresholds-pruning-shape", "4.7, Sec. 4.2.2",
              "Higher values results in continuous pruning with small changes while for lower "
              "values sharp changes in the plots become more visible.",
              *rules.threshold_shape([(d, m) for d in SIZE_DOMAINS for m in ("est", "fest")]),
              why=why_threshold_shape, figure="thresholds.png"),
        Claim("taxi-fest-stable-by-5th", "4.7",
              "the structure of the factored-EST becomes stable before the 5th episode.",
              *rules.stable_max("taxi", "fest", 5, 0.05),
              previous=rules.stable("taxi", "fest", 5, 0.05), why=why_stability,
              figure="fig4.07_tree_size_taxi.png"),
    ]
    similar = Claim("taxi-sizes-similar-after-15", "4.7",
                    "both factored-EST and EST use nearly the same amount of memory after 15th "
                    "step", *rules.similar("tree_size", [("taxi", "fest", "est")], 15),
                    previous=rules.previous_unpaired(rules.similar, "tree_size",
                                                     [("taxi", "fest", "est")], 15),
                    why=why_variables, figure="fig4.07_tree_size_taxi.png")
    less = Claim("fest-less-memory", "4.6-4.8, Sec. 4.3",
                 "The results show that, factored-EST outperforms EST in memory usage.",
                 *rules.greater("tree_size", [(d, "est", "fest") for d in TREE_DOMAINS], 2),
                 previous=rules.previous_unpaired(rules.greater, "tree_size",
                                                  [(d, "est", "fest") for d in TREE_DOMAINS], 1),
                 why=why_variables, figure="fig4.08_tree_size_room.png")
    claims += [
        similar, *_memory(similar, lambda m: rules.similar(m, [("taxi", "fest", "est")], 15)),
        Claim("est-prunes-later", "4.7",
              "Although both factored-EST and EST use nearly the same amount of memory after "
              "15th step, it takes more time for EST to prune the tree.",
              *rules.prunes_later("taxi"), why=why_prunes_later,
              figure="fig4.07_tree_size_taxi.png"),
        Claim("fest-update-slower", "4.9-4.11",
              "All these extra processes result in more time consumption than classical EST "
              "algorithm.",
              *rules.greater("update_seconds", [(d, "fest", "est") for d in TREE_DOMAINS], 2,
                             None, " s"),
              previous=rules.previous_unpaired(rules.greater, "update_seconds",
                                               [(d, "fest", "est") for d in TREE_DOMAINS], 1,
                                               None, " s"),
              why=why_update_time, figure="fig4.10_update_seconds_taxi.png"),
        Claim("update-time-follows-size", "4.9-4.11",
              "time consumption is directly proportional to the size of the tree.",
              *rules.follows_size([(d, m) for d in TREE_DOMAINS for m in ("est", "fest")], 0.5),
              previous=rules.follows_size([(d, m) for d in TREE_DOMAINS
                                           for m in ("est", "fest")], 0.5, first=1, varies=0.0),
              why=why_flat, figure="fig4.10_update_seconds_taxi.png"),
        Claim("taxi-update-times-converge", "4.10",
              "in taxi domain, in a short time, results of both versions become very similar.",
              *rules.similar("update_seconds", [("taxi", "fest", "est")], 11),
              previous=rules.previous_unpaired(rules.similar, "update_seconds",
                                               [("taxi", "fest", "est")], 11),
              why=why_update_time, figure="fig4.10_update_seconds_taxi.png"),
        Claim("coffee-q-more-reward", "4.12",
              "In coffee-robot domain, Q-learning algorithm performs better than EST versions.",
              *rules.greater("reward_per_step", [("coffee", "q", m) for m in ("est", "fest")]),
              previous=rules.previous_unpaired(rules.greater, "reward_per_step",
                                               [("coffee", "q", m) for m in ("est", "fest")]),
              why=why_coffee_tie, figure="fig4.12_reward_per_step_coffee.png"),
        Claim("coffee-est-gets-wet", "4.12",
              "EST versions first find a solution without taking the umbrella and the robot "
              "gets wet while delivering the coffee.",
              *rules.wet_more_often("coffee", ("est", "fest")),
              previous=rules.wet_more_often("coffee", ("est", "fest"), paired=False),
              why=why_coffee_tie, figure="fig4.12_reward_per_step_coffee.png"),
        Claim("taxi-est-more-reward", "4.13",
              "since EST and factored-EST finish the task in fewer number of steps, average "
              "reward per step results are better than Q-learning algorithm.",
              *rules.greater("reward_per_step", [("taxi", m, "q") for m in ("est", "fest")]),
              previous=rules.previous_unpaired(rules.greater, "reward_per_step",
                                               [("taxi", m, "q") for m in ("est", "fest")]),
              figure="fig4.13_reward_per_step_taxi.png"),
        Claim("room-shorter-more-reward", "4.14",
              "finding a shorter path increases average rewards per step.",
              *rules.greater("reward_per_step", [("room", m, "q") for m in ("est", "fest")]),
              previous=rules.previous_unpaired(rules.greater, "reward_per_step",
                                               [("room", m, "q") for m in ("est", "fest")]),
              figure="fig4.14_reward_per_step_room.png"),
        Claim("active-steps-similar", "4.15-4.17",
              "In all of the problems, both EST and factored-EST contribute to the solutions in "
              "nearly the same number of steps.",
              *rules.similar("active_steps", [(d, "fest", "est") for d in TREE_DOMAINS]),
              previous=rules.previous_unpaired(rules.similar, "active_steps",
                                               [(d, "fest", "est") for d in TREE_DOMAINS]),
              figure="fig4.16_active_steps_taxi.png"),
        Claim("hexq-better-than-q", "4.21", "HEXQ performs better than Q-learning",
              *rules.greater("steps", [("taxi-loc", "q", "hexq")]),
              previous=rules.previous_unpaired(rules.greater, "steps", [("taxi-loc", "q", "hexq")]),
              figure="fig4.21_steps_taxi-loc.png"),
        Claim("hexq-about-10-episodes", "4.21",
              "it takes approximately 10 episodes to approach optimal solution.",
              *rules.approaches_optimal("taxi-loc", ("hexq",), 5, 15),
              previous=rules.mean_curve_near_optimal("taxi-loc", ("hexq",), 5, 15),
              why=why_hexq, figure="fig4.21_steps_taxi-loc.png"),
        Claim("taxi-loc-est-first-episode", "4.21",
              "EST and factored-EST eliminate the unnecessary steps from the first history and "
              "finds the desired solution in the first episode.",
              *rules.first_tree_episode_optimal("taxi-loc", ("est", "fest")),
              why=why_first_tree_episode, figure="fig4.21_steps_taxi-loc.png"),
        Claim("fest-no-slower-learning", "4.3-4.5, Sec. 4.3",
              "there is no negative effect of factored-EST implementation on learning rate",
              *rules.not_worse("steps", [(d, "fest", "est") for d in TREE_DOMAINS]),
              previous=rules.previous_unpaired(rules.not_worse, "steps",
                                               [(d, "fest", "est") for d in TREE_DOMAINS]),
              figure="fig4.05_steps_room.png"),
        less, *_memory(less, lambda m: rules.greater(
            m, [(d, "est", "fest") for d in TREE_DOMAINS], 2)),
    ]
    return tuple(claims)


#: The claims of Chapter 4, in the order of the chapter.
CLAIMS: tuple[Claim, ...] = _claims()


def _main_readings(results: pd.DataFrame) -> list[str]:
    """The readings of a results table, the pruning-threshold runs aside."""
    scaled = {threshold_label(r, f) for r in results["reading"].unique()
              for f in THRESHOLD_FACTORS if f != 1}
    return sorted(set(results["reading"].unique()) - scaled)


def evaluate_claims(results: pd.DataFrame, claims: Sequence[Claim] = CLAIMS,
                    readings: Sequence[str] | None = None, seed: int = 0) -> pd.DataFrame:
    """Decide every claim under every reading of ``results``.

    Each (claim, reading) has its own bootstrap stream, seeded from :data:`CLAIM_SEED` and
    the CRC-32 of both names: same results, same table. A claim with a previous rule is
    decided under that rule too, on the same results and with its own stream.

    Parameters
    ----------
    results : pandas.DataFrame
        Runs of every reading (the pruning-threshold readings, e.g.
        ``working-thresholds-x0.1``, are read by the threshold claims, not decided alone).
    claims : sequence of Claim
    readings : sequence of str, optional
        Default: every reading of ``results`` but the threshold ones.
    seed : int
        The master seed of the runs (a "why" that recomputes runs uses it).

    Returns
    -------
    pandas.DataFrame
        One row per (claim, reading): ``claim, figures, thesis, rule, reading, measured,
        verdict, domain_verdicts, previous_rule, previous_measured, previous_verdict, why,
        figure`` (``domain_verdicts``: the verdict of each domain the rule measured, as
        "taxi: holds; room: partly", by the rule's own tally; ``previous_*`` empty for an
        unchanged rule, ``why`` empty when the claim holds).
    """
    names = _main_readings(results) if readings is None else list(readings)
    rows = []
    for claim in claims:
        for reading in names:
            rng = np.random.default_rng([CLAIM_SEED, zlib.crc32(claim.id.encode()),
                                         zlib.crc32(reading.encode())])
            found = claim.evaluate(results, reading, rng)
            row = {"claim": claim.id, "figures": claim.figures, "thesis": claim.thesis,
                   "rule": claim.rule, "reading": reading, "measured": found.measured,
                   "verdict": found.verdict,
                   "domain_verdicts": "; ".join(f"{d}: {v}" for d, v in found.domains),
                   "previous_rule": "", "previous_measured": "",
                   "previous_verdict": "", "why": "", "figure": claim.figure}
            if claim.previous is not None:
                old_rng = np.random.default_rng([CLAIM_SEED, zlib.crc32(claim.id.encode()),
                                                 zlib.crc32(reading.encode()), 1])
                old = claim.previous[1](results, reading, old_rng)
                row.update(previous_rule=claim.previous[0], previous_measured=old.measured,
                           previous_verdict=old.verdict)
            if found.verdict != "holds":
                reasons = [why_truncated(results, reading, f"{claim.rule} {found.measured}"),
                           claim.why(results, reading, seed) if claim.why else ""]
                row["why"] = " ".join(r.strip() for r in reasons if r.strip())
            rows.append(row)
    return pd.DataFrame(rows, columns=["claim", "figures", "thesis", "rule", "reading",
                                       "measured", "verdict", "domain_verdicts",
                                       "previous_rule", "previous_measured",
                                       "previous_verdict", "why", "figure"])
