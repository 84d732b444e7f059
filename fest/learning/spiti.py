"""SPITI: SDYNA with incremental tree induction and structured value iteration (Sec. 2.4.2).

SDYNA (Degris, Sigaud & Wuillemin, "Learning the structure of factored Markov decision
processes in reinforcement learning problems", ICML 2006) interleaves three phases at every
step, as the thesis describes them:

- **acting**: epsilon-greedy on the current Q trees (ties uniformly at random; values within
  ``TIE_TOLERANCE`` of the best tie, as in SVI's policy tree: :func:`tie_to_best`);
- **learning**: the observed ``(s, a, r, s')`` updates the ITI trees of the model
  (:class:`fest.learning.iti.ModelLearner`, UPDATE-FMDP);
- **planning**: incremental SVI: at most ``max_sweeps`` Bellman backups of the last value
  tree on the learned model (:func:`bellman_sweeps`: SVI, Regress and Merge of
  :mod:`fest.models.sdp`), after every observation that showed the model something new and
  every ``plan_every`` observations (``plan_every=1``: after every step, as the thesis
  describes SDYNA; aGrUM's schedule is ``plan_every=100, max_sweeps=10,
  plan_on_new=False``; the measurements behind the defaults are in
  docs/ambiguities.md#spiti).

SPITI is that instance: epsilon-greedy, ITI, SVI.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np

from fest.checks import check_int, check_real, check_rng
from fest.errors import InvalidSettingsError
from fest.learning.episode import EpisodeResult
from fest.learning.iti import MIN_SAMPLES, SIGNIFICANCE, Change, ModelLearner
from fest.learning.policies import epsilon_greedy
from fest.models.factored import FactoredMDP
from fest.models.sdp import TIE_TOLERANCE, merge, prime, structured_value_iteration
from fest.models.tree import Tree
from fest.settings import Settings, check_settings

__all__ = ["MAX_SWEEPS", "PLAN_EVERY", "PLAN_ON_NEW", "SKIP_UNCHANGED", "SPITI", "THETA",
           "Backups", "bellman_sweeps", "tie_to_best"]

#: Default number of observations between two planning phases (aGrUM's).
PLAN_EVERY = 100
#: Default largest number of SVI sweeps per planning phase (aGrUM's is 10; see
#: docs/ambiguities.md#spiti for the measurements behind 100).
MAX_SWEEPS = 100
#: Default of ``plan_on_new``: also plan after every observation that showed something new.
PLAN_ON_NEW = True
#: Default of ``skip_unchanged``: a phase that would give the same value is skipped.
SKIP_UNCHANGED = True
#: Default stopping threshold of a planning phase: a backup that changes the value by at
#: most this ends it (SVI's default).
THETA = 1e-8

Obs = tuple[int, ...]


class Backups(NamedTuple):
    """What :func:`bellman_sweeps` returns."""

    #: The value after the last backup.
    value: Tree
    #: ``{action name: Q_a}``, ``Q_a = Regress(R_a + gamma * prime(V), a)`` of the last
    #: backup, 0 on terminal states.
    q: dict[str, Tree]
    #: True when a backup changed the value by at most ``theta`` before ``sweeps`` ran out.
    converged: bool
    #: Backups made.
    sweeps: int


def bellman_sweeps(fmdp: FactoredMDP, value: Tree | None, sweeps: int,
                   theta: float = THETA) -> Backups:
    """At most ``sweeps`` Bellman backups of ``value`` on ``fmdp``, on trees; and the Q trees.

    One backup is ``V <- max_a Regress(R_a + gamma * prime(V), a)``, 0 on terminal states
    (SVI's sweep; Boutilier, Dearden & Goldszmidt 2000). Starting from ``V`` instead of 0 is
    done by shaping (Ng, Harada & Russell 1999): with the rewards
    ``R_a(s, s') + gamma V(s') - V(s)`` every backup of ``W`` is the backup of ``W + V``
    minus ``V``, so :func:`fest.models.sdp.structured_value_iteration` from ``W_0 = 0`` on the
    shaped model, plus ``V``, gives the backups of ``V`` (it stops early when a backup changes
    the value by at most ``theta``). ``value`` None is the zero tree; it is first set to 0 on
    the terminal states.

    Returns
    -------
    Backups
        ``(value, q, converged, sweeps)``.

    Raises
    ------
    InvalidModelError
        If ``fmdp`` has no terminal tree (as SVI).

    Examples
    --------
    >>> import fest
    >>> env = fest.make("example")
    >>> full = structured_value_iteration(env.fmdp).value
    >>> V = None
    >>> for _ in range(30):
    ...     V, q, converged, _ = bellman_sweeps(env.fmdp, V, 10)
    >>> [round(V.evaluate((i,), env.variables) - full.evaluate((i,), env.variables), 6)
    ...  for i in range(4)], converged
    ([0.0, 0.0, 0.0, 0.0], True)
    """
    gamma, terminal = fmdp.gamma, fmdp.terminal_tree
    V = Tree.leaf(0.0) if value is None else merge(terminal, value,
                                                    lambda done, v: 0.0 if done else v)
    shaped = {name: merge(merge(fmdp.rewards[a], prime(V), lambda r, v: r + gamma * v), V,
                          "difference")
              for a, name in enumerate(fmdp.actions)}
    model = FactoredMDP(fmdp.variables, fmdp.actions, fmdp.dbns, shaped, gamma,
                        terminal=terminal, initial=lambda: fmdp.initial)
    solution = structured_value_iteration(model, theta=theta, max_iterations=sweeps)
    return Backups(merge(solution.value, V, "sum"),
                   {name: merge(q, V, "sum") for name, q in solution.q.items()},
                   solution.converged, solution.iterations)


def tie_to_best(q: list[float], tolerance: float = TIE_TOLERANCE) -> list[float]:
    """``q`` with every value within ``tolerance`` of the largest set to the largest.

    The acting phase reads its Q values through this, so that actions tied up to the
    planner's own tie tolerance (SVI keeps them all in a policy leaf,
    :func:`fest.models.sdp.argmax_merge`) are drawn uniformly: Q values that differ by
    rounding only (leaves are rounded to 12 decimals, a planning phase stops within
    ``theta``) would otherwise make one of them the greedy action
    (docs/ambiguities.md#spiti).

    Parameters
    ----------
    q : list of float
        Q(s, a) of every action.
    tolerance : float
        Values at least ``max(q) - tolerance`` tie with the largest (default SVI's
        :data:`fest.models.sdp.TIE_TOLERANCE`).

    Returns
    -------
    list of float

    Examples
    --------
    >>> tie_to_best([1.0, 1.0 - 1e-12, 0.5])
    [1.0, 1.0, 0.5]
    """
    top = max(q)
    return [top if v >= top - tolerance else v for v in q]


class SPITI:
    """The SPITI learner (Degris et al. 2006; thesis Sec. 2.4.2): act, learn, plan.

    Parameters
    ----------
    env : FactoredEnv
        ``reset``, ``step``, ``is_terminal``, ``variables`` and ``actions``.
    settings : Settings, optional
        ``gamma`` (of the planned model), ``epsilon`` and ``max_steps``; ``alpha`` and
        ``lambda_`` belong to Q-learning and are not used. Default ``Settings()``.
    rng : numpy.random.Generator or int, optional
        The only source of randomness (exploration and ties).
    plan_every : int
        Observations between two planning phases (>= 1); 1 plans after every step.
    max_sweeps : int
        SVI sweeps per planning phase (>= 1).
    theta : float
        A planning phase stops early when a backup changes the value by at most this (> 0).
    plan_on_new : bool
        Also plan right after an observation that showed the model something new
        (:meth:`ModelLearner.update` returned ``Change.NEW``: a tree split, collapsed or was
        rebuilt, or a leaf saw an outcome for the first time).
    skip_unchanged : bool
        Skip a due planning phase when no observation since the last phase changed the
        learned model's predictions (every update returned ``Change.NONE``) and that phase
        converged: it would give the last value and Q trees again (within ``theta``).
    significance : float
        Significance level of the ITI chi-square test (a split needs a p-value at most this).
    min_samples : int
        Samples a leaf holds before it tests a split.

    Attributes
    ----------
    model : ModelLearner
        The learned trees.
    value : Tree or None
        The last planning phase's value tree.
    q_trees : dict {action name: Tree}
        Its Q trees (empty before the first plan).
    planned : FactoredMDP or None
        The learned model the last planning phase planned on.

    Examples
    --------
    >>> import fest
    >>> agent = SPITI(fest.make("coffee"), rng=0)
    >>> result = agent.run_episode(seed=0)
    >>> result.truncated, agent.model.n_samples == result.steps
    (False, True)
    """

    def __init__(self, env: Any, settings: Settings | None = None,
                 rng: np.random.Generator | int | None = None, *,
                 plan_every: int = PLAN_EVERY, max_sweeps: int = MAX_SWEEPS,
                 theta: float = THETA, plan_on_new: bool = PLAN_ON_NEW,
                 skip_unchanged: bool = SKIP_UNCHANGED, significance: float = SIGNIFICANCE,
                 min_samples: int = MIN_SAMPLES) -> None:
        self.settings = check_settings(Settings() if settings is None else settings)
        self.rng = check_rng(rng)
        self.plan_every = check_int("plan_every", plan_every, minimum=1,
                                    error=InvalidSettingsError)
        self.max_sweeps = check_int("max_sweeps", max_sweeps, minimum=1,
                                    error=InvalidSettingsError)
        self.theta = check_real("theta", theta, 0.0, math.inf, error=InvalidSettingsError)
        if not self.theta > 0:
            raise InvalidSettingsError(f"theta must be > 0, got {theta!r}")
        self.plan_on_new = bool(plan_on_new)
        self.skip_unchanged = bool(skip_unchanged)
        self.env = env
        self.structure = None  # no sequence structure: the learned model is ``model``
        self.model = ModelLearner(env.variables, env.actions, significance, min_samples)
        self.value: Tree | None = None
        self.q_trees: dict[str, Tree] = {}
        self.planned: FactoredMDP | None = None
        #: Planning phases and Bellman backups made so far.
        self.plans, self.sweeps = 0, 0
        #: Steps of the current episode whose action an option chose (TeXDYNA).
        self.active_steps = 0
        self._q_memo: dict[Obs, list[float]] = {}
        self._changed = False  # since the last planning phase
        self._converged = False  # the last planning phase

    # -- planning ---------------------------------------------------------------------
    def plan(self) -> Tree:
        """Incremental SVI: ``max_sweeps`` backups on the learned model from the last value."""
        self.planned = self.model.fmdp(self.settings.gamma)
        self.value, self.q_trees, self._converged, sweeps = bellman_sweeps(
            self.planned, self.value, self.max_sweeps, self.theta)
        self.plans, self.sweeps = self.plans + 1, self.sweeps + sweeps
        self._changed = False
        self._q_memo = {}
        return self.value

    def q_values(self, s: Obs) -> list[float]:
        """Q(s, a) of every action from the last plan's Q trees (0 before the first plan)."""
        found = self._q_memo.get(s)
        if found is None:
            if not self.q_trees:
                found = [0.0] * len(self.env.actions)
            else:
                variables = self.env.variables
                found = [float(self.q_trees[a].evaluate(s, variables)) for a in self.env.actions]
            self._q_memo[s] = found
        return found

    # -- acting -----------------------------------------------------------------------
    def choose(self, s: Obs, epsilon: float) -> int:
        """Epsilon-greedy on the Q trees (the acting phase); near ties by :func:`tie_to_best`."""
        return epsilon_greedy(np.array(tie_to_best(self.q_values(s))), epsilon, self.rng)

    def observe(self, s: Obs, a: int, r: float, s_next: Obs, terminated: bool) -> float:
        """The learning phase, and the planning phase when it is due; its wall time."""
        change = self.model.update(s, a, r, s_next, terminated)
        self._changed |= change > Change.NONE
        due = self.model.n_samples % self.plan_every == 0 or (
            self.plan_on_new and change == Change.NEW)
        if not due or (self.skip_unchanged and self._converged and not self._changed):
            return 0.0
        start = time.perf_counter()
        self.plan()
        return time.perf_counter() - start

    def run_episode(self, seed: int | None = None, learn: bool = True) -> EpisodeResult:
        """One episode of act / learn / plan.

        Parameters
        ----------
        seed : int, optional
            Passed to ``env.reset`` (give it for the first episode of a run only).
        learn : bool
            False: greedy on the Q trees (epsilon 0), no model update and no planning.

        Returns
        -------
        EpisodeResult
            ``tree_size``: leaves of the learned trees; ``update_seconds``: planning time;
            ``active_steps``: steps an option chose (TeXDYNA; 0 for SPITI).
        """
        env, st = self.env, self.settings
        s, _ = env.reset(seed=seed)
        steps, total, planning = 0, 0.0, 0.0
        self.active_steps = 0
        terminated = bool(env.is_terminal(s))
        epsilon = st.epsilon if learn else 0.0
        while not terminated and steps < st.max_steps:
            a = self.choose(s, epsilon)
            s_next, r, terminated, _, _ = env.step(a)
            if learn:
                planning += self.observe(s, a, r, s_next, terminated)
            steps, total, s = steps + 1, total + float(r), s_next
        return EpisodeResult(
            steps=steps, reward=total, reward_per_step=total / steps if steps else 0.0,
            tree_size=self.model.n_leaves(), update_seconds=planning,
            active_steps=self.active_steps, active_seconds=0.0, truncated=not terminated)
