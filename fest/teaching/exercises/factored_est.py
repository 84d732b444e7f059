"""Exercise checks of notebook 07 (Factored-EST): the conflation of state paths, decay until
pruned, factored epsilon-greedy, the learning loop of Alg. 13.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fest.checks import check_int, check_rng, is_int
from fest.domains import make
from fest.learning.agents import SequenceLearner
from fest.learning.methods import make_structure
from fest.learning.policies import Choice, choose, factored_epsilon_greedy
from fest.learning.qlearning import QLearning
from fest.settings import READINGS, Settings, check_settings
from fest.structures.est import update_tree
from fest.structures.factored_est import FactoredEST, conflation_share
from fest.structures.history import History
from fest.structures.initial_tree import InitialStateTree
from fest.structures.sequence import SequenceStructure
from fest.teaching.exercises.base import (
    AnyOf,
    Case,
    Verdict,
    as_float,
    check_function,
    read_whole,
)

__all__ = [
    "LearnerParts",
    "SequenceStub",
    "check_conflation_share_fn",
    "check_decays_until_pruned_fn",
    "check_factored_epsilon_greedy",
    "check_learning_loop_fn",
]


def _random_fest(rng: np.random.Generator, mode: str) -> FactoredEST:
    """A small Factored-EST of histories that share their actions from one start and
    diverge (so that thesis-mode entries stand for several paths), plus a few others."""
    n = int(rng.integers(2, 4))
    start = tuple(int(v) for v in rng.integers(0, 3, size=n))
    actions = [int(a) for a in rng.integers(0, 2, size=int(rng.integers(2, 5)))]
    f = FactoredEST(Settings(), mode=mode)
    for _ in range(int(rng.integers(1, 5))):
        own = actions if rng.random() < 0.7 else \
            [int(a) for a in rng.integers(0, 2, size=len(actions))]
        states = [start, *(tuple(int(v) for v in rng.integers(0, 3, size=n)) for _ in own)]
        f.add_history(History(states, own, [float(v) for v in rng.integers(-1, 3, size=len(own))]))
    return f


def _read_share(out: object, case: Case) -> float:
    value = as_float(out)
    if value is None:
        raise ValueError(f"expected a number in [0, 1], got {out!r}")
    return value


def check_conflation_share_fn(share: Callable[[list], object], n_cases: int = 20,
                              seed: int = 0) -> Verdict:
    """Exercise: write ``share(continuations)``, the conflation share of a Factored-EST from
    the list of its continuations (:meth:`~fest.structures.factored_est.FactoredEST.continuations`).

    Each continuation is one concrete state path the structure answers for, with
    ``stored``, the leaf (a path of one state) or graph entry at its end. The share is the
    number of graph entries that two or more paths end in, divided by the number of graph
    entries (0 when there are none). The reference is
    :func:`fest.structures.factored_est.conflation_share` of the structure, on ``n_cases``
    seeded random structures of diverging histories (a third of them in mode "exact",
    share 0), plus one without graph entries and one holding a single history.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    structures = [_random_fest(rng, "exact" if i % 3 == 2 else "thesis") for i in range(n)]
    for histories in ([History([(0, 0), (1, 0)], [0], [1.0])],
                      [History([(0, 0), (1, 0), (1, 1), (0, 0)], [0, 0, 0], [0.0, 0.0, 1.0])]):
        f = FactoredEST(Settings())
        for h in histories:
            f.add_history(h)
        structures.append(f)
    labels = [f"random structure {i + 1} (mode {s.mode})" for i, s in enumerate(structures)]
    labels[n:] = ["a structure without graph entries", "a single history"]
    cases = []
    for label, f in zip(labels, structures, strict=True):
        paths = list(f.continuations())
        per_entry: dict[object, int] = {}
        for c in paths:
            per_entry[c.stored] = per_entry.get(c.stored, 0) + 1
        entries = [c.stored for c in paths if len(c.states) > 1]
        expected = conflation_share(f)
        cases.append(Case(label, (list(paths),), expected, {
            "give a share in [0, 1], not a percentage": 100 * expected if expected else None,
            "count graph entries only: a path of one state ends in a leaf, not an entry":
                sum(k >= 2 for k in per_entry.values()) / len(per_entry),
            "divide by the number of graph entries": sum(
                per_entry[e] >= 2 for e in set(entries)) if expected else None,
            "that is the share of entries that stand for a single path": 1 - expected,
            "count entries, not state paths: an entry that three paths end in is one "
            "conflated entry": sum(per_entry[e] >= 2 for e in entries) / len(entries)
                if entries else None,
            "two paths already make an entry conflated": sum(
                per_entry[e] > 2 for e in set(entries)) / len(set(entries))
                if entries else None,
        }))
    return check_function(
        "conflation share", share, cases,
        usage="call it as share(continuations) and return a number in [0, 1]",
        read=_read_share, same=lambda got, want: abs(got - want) <= 1e-9,
        what="the conflation share",
        otherwise="none of the usual slips explains it: list the paths of a two-history "
                  "structure by hand and compare",
        passed=f"the share of conflated entries of {n + 2} structures",
        errors={ZeroDivisionError: "a structure without graph entries has share 0"})


def _pruned_after(xi_decay: float, threshold: float) -> int:
    """Updates until a leaf inserted once is pruned, by the library's decay (Alg. 15)."""
    tree = InitialStateTree(1)
    tree.insert((0,), R=0.0, alpha=1.0)
    n = 0
    while len(tree):
        n += 1
        tree.decay_leaves(xi_decay, threshold)
    return n


def check_decays_until_pruned_fn(decays_until_pruned: Callable[[float, float], object],
                                 n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: write ``decays_until_pruned(xi_decay, threshold)``, the number of updates
    after which a leaf inserted once (xi = 1) is pruned (Alg. 15: xi falls below the
    threshold).

    The reference decays a one-leaf :class:`~fest.structures.initial_tree.InitialStateTree`
    until the leaf is gone, on ``n_cases`` seeded random pairs plus a threshold that ``xi``
    hits exactly.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    pairs = [(float(rng.choice([0.5, 0.8, 0.9, 0.95, 0.99])),
              float(rng.choice([0.3, 0.1, 0.05, 0.01]))) for _ in range(n)] + [(0.5, 0.25)]
    cases = []
    for i, (decay, threshold) in enumerate(pairs):
        expected = _pruned_after(decay, threshold)
        ratio = math.log(threshold) / math.log(decay)
        cases.append(Case(f"case {i + 1} (xi_decay {decay:g}, threshold {threshold:g})",
                          (decay, threshold), expected, {
                              "off by one: count the update after which xi is below the "
                              "threshold": expected - 1,
                              "one update too many: the leaf goes at the first update "
                              "that leaves xi below the threshold": expected + 1,
                              "the ratio of the two logarithms is upside down":
                                  round(1 / ratio) if ratio else None,
                          }))
    return check_function(
        "decays until pruned", decays_until_pruned, cases,
        usage="call it as decays_until_pruned(xi_decay, threshold) and return a whole number",
        read=read_whole, what="the number of updates until the leaf is pruned",
        otherwise="none of the usual slips explains it: decay a weight of 1 by hand a few "
                  "times and count",
        passed=f"the first update with xi < threshold on {n + 1} cases")


class SequenceStub:
    """What Alg. 14 reads of an EST or Factored-EST: ``actions_at(state)``, here fixed.

    Parameters
    ----------
    choices : sequence of (int, float)
        The root choices ``(action, R)`` whose continuation contains the state, sorted by
        R descending (ties by action); empty when no stored sequence applies.

    Examples
    --------
    >>> SequenceStub([(2, 5.0), (0, 1.0)]).actions_at((3, 1))
    [(2, 5.0), (0, 1.0)]
    """

    def __init__(self, choices: Sequence[tuple[int, float]]) -> None:
        self.choices = [(int(a), float(R)) for a, R in choices]

    def actions_at(self, state: tuple[int, ...]) -> list[tuple[int, float]]:
        """The root choices ``[(action, R), ...]`` for ``state`` (the same for every state)."""
        return list(self.choices)


class _Scripted:
    """A stand-in generator: ``random()`` returns ``u``, ``integers(n)`` returns ``k`` and
    records ``n``, so that every branch of a policy can be enumerated with its weight."""

    def __init__(self, u: float, k: int) -> None:
        self.u, self.k, self.n = u, k, 0

    def random(self) -> float:
        return self.u

    def integers(self, n: int) -> int:
        self.n = int(n)
        return self.k


Outcome = tuple[int, bool]


def _policy_distribution(policy: Callable[[_Scripted], Choice], epsilon: float
                         ) -> dict[Outcome, float]:
    """The exact distribution of ``policy(rng)`` over (action, meta), by enumeration."""
    out: dict[Outcome, float] = {}
    for u, weight in ((0.0, epsilon), (1.0, 1.0 - epsilon)):
        if weight == 0:
            continue
        first = _Scripted(u, 0)
        choice = policy(first)
        draws = max(first.n, 1)
        for k in range(draws):
            c = policy(_Scripted(u, k)) if k else choice
            key = (c.action, c.meta)
            out[key] = out.get(key, 0.0) + weight / draws
    return out


def _greedy_variant(values: list[float], rng: _Scripted, mistake: str) -> int:
    best = [i for i, v in enumerate(values) if v == max(values)]
    return best[0] if mistake == "argmax" or len(best) == 1 else best[rng.integers(len(best))]


def _feg_variant(choices: list[tuple[int, float]], q: list[float], epsilon: float,
                 mistake: str) -> dict[Outcome, float]:
    """The exact distribution of a usual ``mistake`` of factored epsilon-greedy."""
    def policy(rng: _Scripted) -> Choice:
        values, meta = list(q), None
        if choices and mistake != "no meta":
            meta = choices[-1] if mistake == "lowest R" else choices[0]
            values.append(meta[1])
        explore = rng.random() < (1 - epsilon if mistake == "inverted" else epsilon)
        if mistake == "never explore":
            explore = False
        if explore:
            k = rng.integers(len(q) if mistake == "explore primitives" else len(values))
        else:
            k = _greedy_variant(values, rng, mistake)
        if meta is not None and k == len(q):
            return Choice(meta[0], True, meta[1])
        return Choice(k, False, values[k])
    return _policy_distribution(policy, epsilon if mistake != "inverted" else 1 - epsilon)


_FEG_HINTS = {
    "no meta": "the meta-action a_M is missing: when actions_at(state) is not empty, its "
               "first choice is one more candidate, valued by its R",
    "lowest R": "a_M is the root choice with the largest R: actions_at lists them by R, "
                "largest first",
    "never explore": "with probability epsilon pick a candidate uniformly at random",
    "inverted": "explore with probability epsilon, not 1 - epsilon",
    "explore primitives": "the random branch draws from the |A| + 1 candidates: a_M "
                          "included",
    "argmax": "ties among the best candidates are broken uniformly at random, not by the "
              "first one",
}


def _sample(fn: Callable[..., object], state: tuple[int, ...], structure: SequenceStub,
            q: np.ndarray, epsilon: float, seed: int, draws: int) -> dict[Outcome, float]:
    """The share of each (action, meta) in ``draws`` calls of the student's ``fn``."""
    rng = np.random.default_rng(seed)
    counts: dict[Outcome, int] = {}
    for _ in range(draws):
        out = fn(state, structure, q.copy(), epsilon, rng)
        if isinstance(out, Choice):
            key = (out.action, out.meta)
        elif isinstance(out, tuple) and len(out) == 2 and is_int(out[0]):
            key = (int(out[0]), bool(out[1]))
        else:
            raise TypeError(f"return (action, meta), got {out!r}")
        counts[key] = counts.get(key, 0) + 1
    return {k: c / draws for k, c in counts.items()}


def _same_distribution(got: dict[Outcome, float], want: dict[Outcome, float]) -> bool:
    """Same support, and every share within 0.05 of its probability (about 4.5 standard
    errors at 2,000 draws)."""
    return set(got) == {k for k, p in want.items() if p > 0} and \
        all(abs(got[k] - p) <= 0.05 for k, p in want.items() if p > 0)


def check_factored_epsilon_greedy(policy: Callable[..., object], n_cases: int = 12,
                                  seed: int = 0, draws: int = 2000) -> Verdict:
    """Exercise: write ``policy(state, structure, q_values, epsilon, rng)``, FACTORED-epsilon-
    GREEDY (Alg. 14), returning ``(action, meta)``.

    The candidates are the primitive actions, valued ``q_values[a]``, plus the meta-action
    a_M when ``structure.actions_at(state)`` is not empty: its first ``(action, R)``,
    valued R. With probability ``epsilon`` a candidate is drawn uniformly (a_M included),
    otherwise one of largest value, ties uniformly; ``meta`` says whether a_M was chosen.
    The structure is a :class:`SequenceStub`. The check draws ``draws`` times with a seeded
    ``rng`` on each of ``n_cases`` random cases plus two edge cases (no stored sequence;
    a_M tied with the best primitive), and compares the shares of each (action, meta) with
    the exact distribution of :func:`fest.learning.policies.factored_epsilon_greedy`.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` or ``draws`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    check_int("draws", draws, minimum=1)
    rng = np.random.default_rng(seed)
    settings = []
    for _ in range(n):
        A = int(rng.integers(2, 5))
        q = rng.integers(-2, 3, size=A).astype(float)
        choices = sorted({(int(rng.integers(A)), float(rng.integers(-2, 4)))
                          for _ in range(int(rng.integers(0, 4)))}, key=lambda c: (-c[1], c[0]))
        settings.append((choices, q, float(rng.choice([0.0, 0.2, 0.5, 1.0]))))
    settings += [([], np.array([1.0, 3.0, 0.0]), 0.3),
                 ([(0, 3.0), (2, 1.0)], np.array([1.0, 3.0, 0.0]), 0.3)]
    labels = [f"random case {i + 1}" for i in range(n)] + ["no stored sequence",
                                                           "a_M tied with the best action"]
    cases = []
    for i, (label, (choices, q, epsilon)) in enumerate(zip(labels, settings, strict=True)):
        stub = SequenceStub(choices)
        want = _policy_distribution(
            lambda r, stub=stub, q=q, e=epsilon: factored_epsilon_greedy(
                (0,), stub, q, e, r, check=False), epsilon)  # type: ignore[arg-type]
        cases.append(Case(f"{label} (Q {q.tolist()}, actions_at {choices}, epsilon "
                          f"{epsilon:g})", (policy, (0,), stub, q, epsilon, seed + i, draws),
                          want, {hint: _feg_variant(choices, q.tolist(), epsilon, key)
                                 for key, hint in _FEG_HINTS.items()}))
    return check_function(
        "factored epsilon-greedy", _sample, cases, student=policy,
        usage="call it as policy(state, structure, q_values, epsilon, rng) and return "
              "(action, meta)",
        read=lambda out, case: out, same=_same_distribution,
        what="the distribution of Alg. 14",
        otherwise="the shares of (action, meta) differ from Alg. 14's, and none of the usual "
                  "slips explains it: follow each branch (explore, greedy, ties, a_M) by hand "
                  "on one case",
        passed=f"(action, meta) drawn as by Alg. 14 on {n + 2} cases")


class LearnerParts:
    """What the learning loop of Alg. 13 calls besides the structure: Alg. 14, the Q update
    and Alg. 5, for one learner (Q-learning under ``settings``, its own ``rng``).

    Parameters
    ----------
    structure : ExtendedSequenceTree or FactoredEST
    n_actions : int
    settings : Settings
    rng : numpy.random.Generator or int

    Attributes
    ----------
    q : fest.learning.qlearning.QLearning
        The Q table the loop learns.
    """

    def __init__(self, structure: SequenceStructure, n_actions: int, settings: Settings,
                 rng: np.random.Generator | int) -> None:
        self.structure, self.settings = structure, check_settings(settings)
        self.q = QLearning(check_int("n_actions", n_actions, minimum=1), self.settings)
        self.rng = check_rng(rng)

    def choose(self, state: tuple[int, ...]) -> tuple[int, bool]:
        """Factored epsilon-greedy (Alg. 14) at ``state``: ``(action, meta)``, meta True when
        the meta-action a_M was chosen (the action is then its first action)."""
        a, meta, _ = choose(state, self.structure, self.q.values(state).tolist(),
                            self.settings.epsilon, self.rng)
        return a, meta

    def learn(self, state: tuple[int, ...], action: int, reward: float,
              next_state: tuple[int, ...], terminated: bool) -> None:
        """The Q-learning update of one primitive step (Alg. 3)."""
        self.q.next_action(state, action)
        self.q.update(state, action, reward, next_state, terminated)

    def update(self, history: History) -> None:
        """UPDATE-TREE (Alg. 5): add the probable histories of an episode, decay, prune."""
        update_tree(self.structure, history, self.settings)


Episodes = tuple[tuple[tuple[int, ...], int, int], ...]


def _loop_written_out(env: Any, structure: SequenceStructure, parts: LearnerParts,
                      seed: int | None, max_steps: int, slip: str = "") -> tuple[History, int]:
    """Alg. 13 (SELECT-ACTION in the loop of Alg. 4), with a usual slip when ``slip`` names
    it."""
    s, _ = env.reset(seed=seed)
    states, actions, rewards = [s], [], []
    cursor, by_tree, terminated = None, 0, False
    while not terminated and len(actions) < max_steps:
        a, meta = None, False
        if cursor is not None:  # lines 2-12: follow the stored sequence
            a = cursor.next_action(s)
            if a is None:
                cursor = None
        if a is None:  # lines 14-23: factored epsilon-greedy, a_M activates
            a, meta = parts.choose(s)
            if meta and not slip.startswith("no cursor"):
                cursor = structure.activate(s, a)
        chosen_by_tree = cursor is not None or (meta and slip == "no cursor")
        if chosen_by_tree and not (meta and slip == "cursor steps"):
            by_tree += 1
        s_next, r, terminated, _, _ = env.step(a)
        if not (chosen_by_tree and slip == "learn untracked"):
            parts.learn(s, a, r, s_next, terminated)
        states.append(s_next)
        actions.append(a)
        rewards.append(r)
        s = s_next
    history = History(states, actions, rewards)
    if slip != "no update" and (terminated or slip == "update truncated"):
        parts.update(history)
    return history, by_tree


#: The hidden cases of the loop check: domain, structure, seed, episodes, max_steps (on taxi
#: some first random walks reach max_steps: truncated episodes, then stored deliveries)
LOOP_CASES = (("coffee", "est", 1, 6, 100), ("coffee", "fest", 2, 6, 100),
              ("taxi", "fest", 4, 4, 400), ("taxi", "est", 6, 4, 400))


class _NotAnEpisode:
    """What a loop returned instead of ``(history, by_tree)``."""

    def __init__(self, got: object) -> None:
        self.got = got


def _read_episodes(out: object, case: Case) -> object:
    if isinstance(out, _NotAnEpisode):
        raise ValueError(f"expected a pair (History, by_tree), got {out.got!r}"[:160])
    return out


class _Recorded:
    """An environment that records the actions it is given (the library's loop reports
    counts, not actions)."""

    def __init__(self, env: Any) -> None:
        self.env, self.taken = env, []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def step(self, action: int) -> tuple:
        self.taken.append(int(action))
        return self.env.step(action)


def _run_loop(loop: Callable[..., object], domain: str, kind: str, seed: int, episodes: int,
              max_steps: int) -> Episodes | _NotAnEpisode:
    """``episodes`` of ``loop(env, structure, parts, seed, max_steps)`` with a fresh learner,
    as (actions, steps chosen by the structure, structure size after the episode)."""
    env = make(domain)
    settings = READINGS["working"]
    structure = make_structure(kind, settings, env)
    parts = LearnerParts(structure, len(env.actions), settings, seed)
    out = []
    for k in range(episodes):
        got = loop(env, structure, parts, seed if k == 0 else None, max_steps)
        parts.q.end_episode()
        if not (isinstance(got, tuple) and len(got) == 2 and isinstance(got[0], History)
                and is_int(got[1])):
            return _NotAnEpisode(got)
        out.append((tuple(int(a) for a in got[0].actions), int(got[1]), structure.size()))
    return tuple(out)


def _library_loop(domain: str, kind: str, seed: int, episodes: int,
                  max_steps: int) -> Episodes:
    """The same episodes run by :meth:`fest.learning.agents.SequenceLearner.run_episode`."""
    env = _Recorded(make(domain))
    settings = READINGS["working"].replace(max_steps=max_steps)
    learner = SequenceLearner(env, settings, rng=seed,
                              structure=make_structure(kind, settings, env))
    out = []
    for k in range(episodes):
        env.taken = []
        result = learner.run_episode(seed=seed if k == 0 else None)
        out.append((tuple(env.taken), result.active_steps, result.tree_size))
    return tuple(out)


def check_learning_loop_fn(episode: Callable[..., object]) -> Verdict:
    """Exercise: write ``episode(env, structure, parts, seed, max_steps)``, one episode of
    reinforcement learning with a sequence structure (Alg. 13, in the loop of Alg. 4).

    ``parts`` is a :class:`LearnerParts`: ``parts.choose(s)`` (Alg. 14), ``parts.learn(s, a,
    r, s_next, terminated)`` (the Q update) and ``parts.update(history)`` (Alg. 5); the
    structure gives ``structure.activate(s, a)``, a cursor whose ``next_action(s)`` is the
    next stored action or None. The function returns ``(history, by_tree)``: the episode's
    :class:`~fest.structures.history.History` and the number of its steps chosen while the
    structure was active. The check runs a few episodes of fresh learners on coffee, taxi
    and room, with an EST and a Factored-EST and a ``max_steps`` that truncates some, and
    compares the actions, ``by_tree`` and the structure's size after each episode with
    :meth:`fest.learning.agents.SequenceLearner.run_episode` on the same seeds.
    """
    cases = []
    for domain, kind, seed, episodes, max_steps in LOOP_CASES:
        args = (domain, kind, seed, episodes, max_steps)

        def slipped(slip: str, args: tuple = args) -> Episodes:
            return _run_loop(lambda *a: _loop_written_out(*a, slip=slip), *args)

        cases.append(Case(
            f"{domain} with {'an EST' if kind == 'est' else 'a Factored-EST'} "
            f"({episodes} episodes, max_steps {max_steps})", args, _library_loop(*args), {
                "after a_M the stored sequence goes on: activate the structure and let the "
                "cursor choose the next actions (lines 16-19)":
                    AnyOf((slipped("no cursor"), slipped("no cursor, uncounted"))),
                "the step of a_M is chosen by the structure too: count it in by_tree":
                    slipped("cursor steps"),
                "Q learns on every primitive step, also those the structure chose":
                    slipped("learn untracked"),
                "after a terminated episode, update the structure with its history":
                    slipped("no update"),
                "a truncated episode (max_steps reached) is not added to the structure":
                    slipped("update truncated"),
            }))
    return check_function(
        "Alg. 13 loop", lambda *args: _run_loop(episode, *args), cases,
        usage="call it as episode(env, structure, parts, seed, max_steps) and return "
              "(history, by_tree)",
        read=_read_episodes, what="the episodes of the library's learner (actions, "
        "steps chosen by the structure, structure size)",
        otherwise="none of the usual slips explains it: print the actions of one short "
                  "coffee episode and follow Alg. 13 line by line",
        passed=f"the same episodes as SequenceLearner on {len(LOOP_CASES)} learners",
        student=episode)
