"""Why a claim of Chapter 4 does not hold: facts computed from the models and the runs.

The claims page (:mod:`fest.report.claims`) shows, for each claim that does not hold
or holds partly, a short reason. The numbers behind those reasons come from here, computed
from the domain models (value iteration, exact policy evaluation) or by re-running the
reproduction's own runs (the same seeds), never typed in.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

import fest.domains
from fest.experiments.reproduction import (
    THRESHOLD_DOMAINS,
    THRESHOLD_FACTORS,
    THRESHOLD_METHODS,
    THRESHOLD_READING,
    threshold_label,
)
from fest.experiments.runs import run
from fest.experiments.stats import episode_matrix, per_run_mean
from fest.models import dp
from fest.models.mdp import MDP
from fest.report.claims.rules.base import (
    LOCK_IN_EXTRA,
    SIZE_DOMAINS,
    SIZE_VARIES,
    TREE_DOMAINS,
    all_truncated,
    method_label,
    never_finished,
    shortest_steps,
)
from fest.report.claims.rules.optimal import first_near_optimal, locked_in
from fest.report.claims.rules.size import first_drop
from fest.report.claims.rules.thresholds import drop_profile
from fest.settings import READINGS, Settings

__all__ = [
    "PlanValue",
    "coffee_plans",
    "decays_to_prune",
    "greedy_optimal_runs",
    "named_domains",
    "why_bytes",
    "why_coffee_q_slow",
    "why_coffee_tie",
    "why_first_tree_episode",
    "why_flat",
    "why_hexq",
    "why_lock_in",
    "why_prunes_later",
    "why_pruning",
    "why_q_greedy",
    "why_stability",
    "why_threshold_shape",
    "why_thresholds_not_swept",
    "why_truncated",
    "why_update_time",
    "why_variables",
]


@dataclass(frozen=True)
class PlanValue:
    """One plan from a start state: its discounted value and its expected undiscounted
    reward and steps (exact policy evaluation).

    Attributes
    ----------
    first_action : str
    value : float
        Q*(start, first_action) at the domain's gamma.
    reward, steps : float
        Expected reward and expected number of steps to the end, greedy after the first
        action.
    """

    first_action: str
    value: float
    reward: float
    steps: float

    @property
    def reward_per_step(self) -> float:
        """Expected reward over expected steps (the thesis' "average reward per step")."""
        return self.reward / self.steps


def _plan(mdp: MDP, values: np.ndarray, start: int, action: int) -> tuple[float, float]:
    """Expected reward and steps from ``start`` taking ``action`` first, then greedy."""
    policy = dp.greedy_policy(mdp, values)
    policy[start] = action
    reward = dp.policy_evaluation(MDP(P=mdp.P, R=mdp.r, gamma=1.0, terminal=mdp.terminal),
                                  policy)
    steps = dp.policy_evaluation(MDP(P=mdp.P, R=np.ones_like(mdp.r), gamma=1.0,
                                     terminal=mdp.terminal), policy)
    return float(reward[start]), float(steps[start])


def coffee_plans(gamma: float | None = None) -> tuple[PlanValue, PlanValue]:
    """The two plans of the coffee robot from the rainy start: umbrella first, or go now.

    Returns
    -------
    (PlanValue, PlanValue)
        ``GetUmbrella`` first, then ``Move`` first (the robot gets wet); greedy afterwards.

    Examples
    --------
    >>> umbrella, wet = coffee_plans()
    >>> abs(umbrella.value - wet.value) < 1e-12  # the exact tie at gamma 0.9
    True
    >>> round(umbrella.steps, 2), round(wet.steps, 2)
    (5.25, 4.25)
    >>> wet.reward_per_step > umbrella.reward_per_step
    True
    """
    env = fest.domains.make("coffee", **({} if gamma is None else {"gamma": gamma}))
    mdp = env.to_mdp()
    values = dp.value_iteration(mdp, theta=1e-12).values
    q = mdp.q_values(values)
    state = env.state_index(env.encode({"HOC": False, "HRC": False, "U": False, "W": False,
                                        "L": "office", "R": True}))
    plans = []
    for name in ("GetUmbrella", "Move"):
        action = env.actions.index(name)
        reward, steps = _plan(mdp, values, state, action)
        plans.append(PlanValue(name, float(q[action, state]), reward, steps))
    return plans[0], plans[1]


def greedy_optimal_runs(domain: str, method: str, runs: int, episodes: int, seed: int,
                        settings: Settings) -> tuple[int, int]:
    """How many runs end with a greedy policy (in Q) that reaches the goal on a shortest path.

    The runs are recomputed with the reproduction's seeds (paired), so they are the runs of
    the results table. The greedy policy is followed from the domain's start state on the
    model (ties to the lowest action, as everywhere), for at most 4 x the shortest path.

    Returns
    -------
    (int, int)
        Runs whose greedy path is a shortest path, and runs.
    """
    env = fest.domains.make(domain)
    mdp = env.to_mdp()
    best = dp.shortest_steps(env)
    states = env.valid_states()
    (start, _), = env.initial_distribution()  # taxi and taxi-loc have one start state
    _, learners = run(domain, method, runs, episodes, seed, settings, progress=False,
                      keep=True)
    optimal = 0
    for learner in learners:
        state, steps = env.state_index(start), 0
        while not mdp.terminal[state] and steps <= 4 * best:
            action = int(np.argmax(learner.q.Q[states[state]]))
            state = int(np.argmax(mdp.P[action, state]))  # deterministic moves
            steps += 1
        optimal += int(bool(mdp.terminal[state]) and steps == best)
    return optimal, runs


# --- the reasons shown on the claims page: why(results, reading, seed) -> text ---------

def why_coffee_tie(results: pd.DataFrame, reading: str, seed: int) -> str:
    """The exact tie of the two coffee plans at gamma 0.9, and their reward per step."""
    umbrella, wet = coffee_plans()
    return (f"At gamma 0.9 the two plans from the rainy start tie: Q*(start, GetUmbrella) = "
            f"{umbrella.value:.6f} and Q*(start, Move) = {wet.value:.6f} (value iteration). "
            f"Per step, getting wet pays more: {wet.reward:g} / {wet.steps:g} = "
            f"{wet.reward_per_step:.3f} against {umbrella.reward:g} / {umbrella.steps:g} = "
            f"{umbrella.reward_per_step:.3f} (expected reward / expected steps, exact policy "
            "evaluation), so the thesis' own reward-per-step argument favours the wet plan; "
            "no learner has a reason to prefer the umbrella.")


def why_coffee_q_slow(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Q-learning's and EST's steps over the last 10 coffee episodes."""
    tail = {m: per_run_mean(results, reading, "coffee", m, "steps", -10) for m in ("q", "est")}
    if any(v is None for v in tail.values()):
        return ""
    return (f"Q-learning (alpha {_alpha(results, reading)}) is still behind at the end: "
            f"its mean steps over the last 10 episodes are {np.mean(tail['q']):.2f} against "
            f"EST's {np.mean(tail['est']):.2f}; the EST versions follow a stored sequence from "
            "episode 2 on.")


def _alpha(results: pd.DataFrame, reading: str) -> str:
    return f"{READINGS[reading].alpha:g}" if reading in READINGS else "(custom)"


def why_q_greedy(results: pd.DataFrame, reading: str, seed: int) -> str:
    """How many Q-learning runs end with a greedy policy on a shortest taxi path."""
    values = episode_matrix(results, reading, "taxi", "q", "steps")
    if values is None or reading not in READINGS or all_truncated(results, reading, "taxi",
                                                                   ("q",)):
        return ""
    settings = READINGS[reading]
    if "max_steps" in results.columns:
        rows = results[(results["reading"] == reading) & (results["domain"] == "taxi")]
        settings = settings.replace(max_steps=int(rows["max_steps"].iloc[0]))
    optimal, runs = greedy_optimal_runs("taxi", "q", values.shape[0], values.shape[1], seed,
                                        settings)
    return (f"Q-learning does approach the optimum here: its greedy policy after episode "
            f"{values.shape[1]} reaches the goal on a shortest path "
            f"({shortest_steps('taxi'):g} steps) in {optimal} of {runs} runs (the runs "
            "recomputed with the same seeds); its learning episodes also take epsilon-greedy "
            "exploratory steps.")


def why_lock_in(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Per method on taxi: runs that never finish an episode, and finished runs locked in."""
    best = shortest_steps("taxi")
    parts = []
    for method in ("est", "fest"):
        values = episode_matrix(results, reading, "taxi", method, "steps")
        empty = never_finished(results, reading, "taxi", method)
        if values is None or empty is None:
            continue
        stuck = locked_in(values, best) & ~empty
        parts.append(f"{method_label(method)}: {int(empty.sum())} of {len(empty)} runs never "
                     "finish "
                     f"an episode (their tree stays empty), {int(stuck.sum())} of the others "
                     "are locked in")
    if not parts:
        return ""
    return ("; ".join(parts) + f" (median steps of the last 10 episodes at least "
            f"{best + LOCK_IN_EXTRA:g}: a stored sequence longer than the shortest path keeps "
            "being followed).")


def why_variables(results: pd.DataFrame, reading: str, seed: int, metric: str = "tree_size",
                   first: int = 2) -> str:
    """The factored-EST / EST size ratio per domain, with its number of variables."""
    parts = []
    for domain in TREE_DOMAINS:
        est = per_run_mean(results, reading, domain, "est", metric, first)
        fest_ = per_run_mean(results, reading, domain, "fest", metric, first)
        if est is None or fest_ is None or np.mean(est) <= 0:
            continue
        n = len(fest.domains.make(domain).variables)
        parts.append(f"{domain} {np.mean(fest_) / np.mean(est):.2f} ({n} variables)")
    if not parts:
        return ""
    return ("factored-EST / EST mean size over episodes 2-end, with the number of state "
            "variables: " + ", ".join(parts) + ". A difference set saves over a whole state "
            "when a step changes few of many variables: factored-EST is smaller where the "
            "ratio is below 1 and larger where it is above. Room has two variables (x and y) "
            "and a step changes one or both, so there is little to factor and the decision "
            "tree of initial states is extra.")


def named_domains(text: str) -> list[str]:
    """The domains ``text`` names as words, in a fixed order ("taxi" is not in "taxi-loc").

    Examples
    --------
    >>> named_domains("taxi-loc EST and coffee"), named_domains("taxi: 3 runs")
    (['taxi-loc', 'coffee'], ['taxi'])
    """
    return [d for d in ("taxi-loc", "coffee", "room", "taxi")
            if re.search(rf"(?<![\w-]){re.escape(d)}(?![\w-])", text)]


def why_bytes(results: pd.DataFrame, reading: str, seed: int,
              domains: Sequence[str] = TREE_DOMAINS, metric: str = "tree_bytes") -> str:
    """Bytes per unit of each structure on ``domains``, next to the units ratio: live bytes
    (``tree_bytes``) or packed bytes (``tree_packed_bytes``)."""
    if metric not in results.columns:
        return ""
    parts = []
    for domain in [d for d in TREE_DOMAINS if d in domains]:
        for method in ("est", "fest"):
            size = per_run_mean(results, reading, domain, method, "tree_size")
            nbytes = per_run_mean(results, reading, domain, method, metric)
            if size is None or nbytes is None or np.mean(size) <= 0:
                continue
            digits = 0 if metric == "tree_bytes" else 1
            parts.append(f"{domain} {method_label(method)} "
                         f"{np.mean(nbytes) / np.mean(size):.{digits}f}")
    if not parts:
        return ""
    stored = ("Bytes follow how Python stores each live structure" if metric == "tree_bytes"
              else "Packed bytes are those of the structure's read-only copy in flat arrays "
                   "(`structure.pack()`, docs/internals.md#packed)")
    return (f"{'Bytes' if metric == 'tree_bytes' else 'Packed bytes'} per unit of size in this "
            "implementation (mean over episodes 2-end): " + ", ".join(parts) + f". {stored}, "
            "units the thesis' counting rule (docs/internals.md#size-units); a verdict in bytes "
            "says which structure is smaller here, one in units which the algorithm keeps "
            "smaller.")


def why_update_time(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Update time per unit of size on taxi, per method."""
    parts = []
    for method in ("est", "fest"):
        seconds = per_run_mean(results, reading, "taxi", method, "update_seconds", 11)
        size = per_run_mean(results, reading, "taxi", method, "tree_size", 11)
        if seconds is None or size is None or np.mean(size) <= 0:
            continue
        parts.append(f"{method_label(method)} {1e6 * np.mean(seconds) / np.mean(size):.2f} us")
    if not parts:
        return ""
    steps = [episode_matrix(results, reading, "taxi", m, "steps") for m in ("est", "fest")]
    same = (all(v is not None for v in steps) and steps[0].shape == steps[1].shape
            and bool((steps[0] == steps[1]).all()))
    return ("Update time per unit of size on taxi, episodes 11-end: " + ", ".join(parts)
            + (". Run by run both take the same steps, so they store the same histories"
               if same else "")
            + "; factored-EST does more work per stored unit: it diffs each step against the "
              "state before it and keeps the decision tree of initial states.")


def why_flat(results: pd.DataFrame, reading: str, seed: int) -> str:
    """What update time follows instead of size: its correlation with the episode's steps."""
    parts, steps_win, flat = [], [], []
    for domain in TREE_DOMAINS:
        for method in ("est", "fest"):
            curves = [episode_matrix(results, reading, domain, method, m)
                      for m in ("update_seconds", "tree_size", "steps")]
            if any(c is None for c in curves):
                continue
            t, n, k = (c.mean(axis=0)[1:] for c in curves)
            if np.std(t) == 0 or np.std(n) == 0 or np.std(k) == 0:
                continue
            name = f"{domain} {method_label(method)}"
            if (n.max() - n.min()) < SIZE_VARIES * n.mean():
                flat.append(name)
                continue
            r_size, r_steps = np.corrcoef(t, n)[0, 1], np.corrcoef(t, k)[0, 1]
            parts.append(f"{name} {r_size:.2f} / {r_steps:.2f}")
            if r_steps > 0.5 and r_steps > abs(r_size):
                steps_win.append(name)
    if not parts:
        return ""
    text = ("Correlation over episodes 2-end of the mean update time with the mean size / with "
            "the mean steps of the episode: " + ", ".join(parts) + ". An update inserts the "
            "episode's probable histories, so its time also depends on the history's length")
    text += (f"; it follows the steps more than the size for {', '.join(steps_win)}"
             if steps_win else "")
    text += (f". The size of {', '.join(flat)} hardly varies after episode 2: not measured."
             if flat else ".")
    return text


def why_stability(results: pd.DataFrame, reading: str, seed: int) -> str:
    """The mean taxi factored-EST size at episodes 4-7, where the largest change is."""
    values = episode_matrix(results, reading, "taxi", "fest", "tree_size")
    if values is None or values.shape[1] < 7:
        return ""
    mean = values.mean(axis=0)
    falling = bool(np.all(np.diff(mean[3:7]) < 0))
    return ("Mean factored-EST size on taxi at episodes 4, 5, 6, 7: "
            + ", ".join(f"{m:.0f}" for m in mean[3:7])
            + (": the structure is still shrinking after episode 5. " if falling else ". ")
            + decays_text(reading, values.shape[1]))


def why_prunes_later(results: pd.DataFrame, reading: str, seed: int) -> str:
    """How often EST and factored-EST first drop in the same episode, and why they do."""
    est = episode_matrix(results, reading, "taxi", "est", "tree_size")
    fest_ = episode_matrix(results, reading, "taxi", "fest", "tree_size")
    steps_e = episode_matrix(results, reading, "taxi", "est", "steps")
    steps_f = episode_matrix(results, reading, "taxi", "fest", "steps")
    if any(v is None for v in (est, fest_, steps_e, steps_f)) or est.shape != fest_.shape:
        return ""
    a, b = first_drop(est), first_drop(fest_)
    both = ~np.isnan(a) & ~np.isnan(b)
    steps = bool((steps_e == steps_f).all()) if steps_e.shape == steps_f.shape else False
    text = (f"Of the {int(both.sum())} runs in which both structures drop, the first "
            f"significant drop comes in the same episode in {int((a[both] == b[both]).sum())}. "
            if both.any() else "Neither structure drops in any run. ")
    if steps and both.any():
        text += ("Run by run EST and factored-EST take the same steps on taxi, so both "
                 "structures receive the same histories and decay the same items; the "
                 "initial-state deletions of factored-EST do not make it prune earlier. ")
    return text + decays_text(reading, est.shape[1])


def decays_to_prune(decay: float, threshold: float) -> int:
    """Decays after which an item inserted at 1 falls below ``threshold`` (never touched).

    Examples
    --------
    >>> decays_to_prune(0.95, 0.01), decays_to_prune(0.99, 0.01)
    (90, 459)
    """
    return int(np.floor(np.log(threshold) / np.log(decay))) + 1


def decays_text(reading: str, episodes: int) -> str:
    """Under once-per-episode decay, whether anything can be pruned within ``episodes``."""
    settings = READINGS.get(reading)
    if settings is None or settings.decay_every != "episode":
        return ""
    edge = decays_to_prune(settings.psi_decay, settings.psi_threshold)
    pair = decays_to_prune(settings.xi_decay, settings.xi_threshold)
    if min(edge, pair) <= episodes:
        return ""
    return (f"Under the {reading} reading the structures decay once per episode: an untouched "
            f"edge falls below psi_threshold after {edge} decays and a tuple below "
            f"xi_threshold after {pair}, both beyond the {episodes} episodes, so nothing is "
            "pruned and the sizes can only grow.")


def why_threshold_shape(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Which half of "continuous pruning with small changes" each case shows."""
    low, high = min(THRESHOLD_FACTORS), max(THRESHOLD_FACTORS)
    parts = []
    for domain in THRESHOLD_DOMAINS:
        for method in THRESHOLD_METHODS:
            curves = [episode_matrix(results, threshold_label(reading, f), domain, method,
                                     "tree_size") for f in (low, high)]
            if any(c is None for c in curves):
                continue
            (share_low, sharp_low), (share_high, sharp_high) = (drop_profile(c[:, 1:])
                                                                for c in curves)
            halves = [name for name, ok in (
                ("more dropping episodes", share_high.mean() > share_low.mean()),
                ("a smaller largest drop", sharp_high.mean() < sharp_low.mean())) if ok]
            parts.append(f"{domain} {method_label(method)}: "
                         + (" and ".join(halves) if halves else "neither") + f" at x{high:g}")
    if not parts:
        return why_thresholds_not_swept(results, reading, seed)
    return (f"Which half of the sentence each case shows, against x{low:g}: "
            + "; ".join(parts) + ". A case needs both; see the figure.")


def why_thresholds_not_swept(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Why a reading has no threshold runs ("" if it has them)."""
    if threshold_label(reading, max(THRESHOLD_FACTORS)) in set(results["reading"]):
        return ""
    return (f"The pruning thresholds are swept under the {THRESHOLD_READING} reading only. "
            + decays_text(reading, int(results["episode"].max()) if len(results) else 0))


def why_first_tree_episode(results: pd.DataFrame, reading: str, seed: int) -> str:
    """The share of truncated episodes 1 and 2 on taxi-loc."""
    parts = []
    for method in ("est", "fest"):
        rows = results[(results["reading"] == reading) & (results["domain"] == "taxi-loc")
                       & (results["method"] == method) & results["episode"].isin([1, 2])]
        if len(rows):
            shares = rows.groupby("episode")["truncated"].apply(lambda t: t.astype(bool).mean())
            parts.append(f"{method_label(method)}: episode 1 {shares.get(1, 0):.0%}, episode 2 "
                         f"{shares.get(2, 0):.0%}")
    if not parts:
        return ""
    return ("Runs whose episode hits max_steps: " + "; ".join(parts) + ". A truncated first "
            "episode adds no history, so episode 2 starts with an empty tree as well.")


def why_pruning(results: pd.DataFrame, reading: str, seed: int) -> str:
    """Per-run first significant drops and the mean sizes at episodes 2, 5 and last."""
    parts = []
    for domain in SIZE_DOMAINS:
        for method in ("est", "fest"):
            values = episode_matrix(results, reading, domain, method, "tree_size")
            if values is None:
                continue
            drops = first_drop(values)
            parts.append(f"{domain} {method_label(method)}: no significant drop in "
                         f"{int(np.isnan(drops).sum())} of {len(drops)} runs, mean size "
                         f"episode 2 {values[:, 1].mean():.0f}, episode 5 "
                         f"{values[:, 4].mean():.0f}, last {values[:, -1].mean():.0f}")
    if not parts:
        return ""
    return ("Per-run first significant drops: " + "; ".join(parts) + ". Sizes are recorded "
            "after each update, so a drop shows only when an episode prunes more than it "
            "adds. " + decays_text(reading, int(results["episode"].max())))


def why_hexq(results: pd.DataFrame, reading: str, seed: int) -> str:
    """The quartiles of HEXQ's per-run first near-optimal episodes."""
    values = episode_matrix(results, reading, "taxi-loc", "hexq", "steps")
    if values is None:
        return ""
    first = first_near_optimal(values, shortest_steps("taxi-loc"))
    hit = first[~np.isnan(first)]
    if not len(hit):
        return "No HEXQ run comes within 1.25 x the shortest path."
    q1, q3 = np.percentile(hit, [25, 75])
    return (f"HEXQ's per-run first near-optimal episodes have quartiles {q1:g} and {q3:g} "
            f"over the {len(hit)} runs that get there ({int(np.isnan(first).sum())} never "
            "do).")


def why_truncated(results: pd.DataFrame, reading: str, measured: str = "") -> str:
    """Runs of the reading that never finish an episode (their tree stays empty), for the
    domains that ``measured`` names (the claim's rule and findings; every domain when it
    names none)."""
    rows = results[results["reading"] == reading]
    if not len(rows) or "truncated" not in rows.columns:
        return ""
    named = named_domains(measured)
    cap = int(rows["max_steps"].iloc[0]) if "max_steps" in rows.columns else None
    parts = []
    for domain in named or sorted(rows["domain"].unique()):
        for method in sorted(rows[rows["domain"] == domain]["method"].unique()):
            empty = never_finished(results, reading, domain, method)
            if empty is not None and empty.any():
                parts.append(f"{domain} {method_label(method)} {int(empty.sum())} of {len(empty)}")
    if not parts:
        return ""
    return (f"Runs in which every episode hits max_steps{f' ({cap:,})' if cap else ''} under "
            f"the {reading} reading: " + ", ".join(parts) + ". Such a run reaches no goal, "
            "adds no history to its tree (size 0 throughout) and counts as never near "
            "optimal; the means over runs include it (docs/ambiguities.md#readings).")
