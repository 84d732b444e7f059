"""Hand-made options and SMDP Q-learning (Sutton, Precup & Singh 1999; thesis Sec. 2.3, ref. [20]).

An **option** ``o = <I, pi, beta>`` is a closed-loop course of action: it may start in a
state of its *initiation set* I, then takes ``pi(s)`` in every state it meets, and ends in
a state ``s`` with probability ``beta(s)`` (here 0 or 1: the *termination set*), or when
the episode ends. A primitive action ``a`` is the one-step option that starts anywhere,
takes ``a`` and ends after one step.

**SMDP Q-learning** (Sutton, Precup & Singh 1999, Sec. 3.2; Bradtke & Duff 1995) learns
``Q(s, o)``, the value of starting ``o`` in ``s``, from each completed option: ``o``
started in ``s`` ran ``k`` primitive steps with rewards ``r_1 .. r_k`` and stopped in
``s'``; with ``r_total = r_1 + gamma r_2 + ... + gamma^(k-1) r_k``,

    ``Q(s, o) <- Q(s, o) + alpha [r_total + gamma^k max_o' Q(s', o') - Q(s, o)]``,

``o'`` ranging over the options that may start in ``s'`` (no bootstrap term when ``s'``
ends the episode). With one-step options only (``k = 1``) it is Q-learning (Alg. 3). HEXQ
learns every sub-MDP by the same rule (Alg. 6 line 11: :mod:`fest.learning.hexq`), with
options it discovers; here they are written by hand.

:func:`landmark_options` gives the taxi's hand-made options: "go to R", "go to G", "go to
B", "go to Y" (drive along a fixed shortest path, end at the landmark) and pickup and
putdown as one-step options. An EST path is an option too (docs/ambiguities.md#options),
but EST values its meta-action by a stored return R, not by an SMDP Q-value
(docs/ambiguities.md#meta-actions). TeXDYNA's options (:class:`fest.learning.texdyna.Option`)
are made from a learned model; these are tables.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fest.checks import check_int, check_real, check_rng, is_int, is_real
from fest.domains.taxi import LANDMARKS, MOVES, loc_to_xy, next_cell
from fest.errors import (
    InvalidActionError,
    InvalidHistoryError,
    InvalidModelError,
    InvalidStateError,
)
from fest.learning.episode import EpisodeResult
from fest.learning.policies import epsilon_greedy
from fest.learning.qlearning import QTable
from fest.settings import Settings, check_settings

__all__ = [
    "Option",
    "OptionOutcome",
    "SMDPQLearning",
    "landmark_options",
    "one_step_option",
    "taxi_cell",
]

Obs = tuple[int, ...]
Cell = tuple[int, int]


@dataclass(frozen=True)
class OptionOutcome:
    """What one run of an option did (:meth:`Option.execute`).

    Attributes
    ----------
    reward : float
        ``r_total``, the discounted reward of its steps: ``sum_j gamma^j r_(j+1)``.
    steps : int
        ``k``, the primitive steps it took (>= 1 unless the budget was 0).
    state : tuple of int
        The state it stopped in.
    terminated : bool
        True if the episode ended (a terminal state was reached).
    undiscounted : float
        The plain sum of its rewards.
    truncated : bool
        True if it was cut off by the step budget before ending.
    """

    reward: float
    steps: int
    state: Obs
    terminated: bool
    undiscounted: float
    truncated: bool


@dataclass(frozen=True)
class Option:
    """An option ``<I, pi, beta>`` with deterministic policy and termination (module docstring).

    Parameters
    ----------
    name : str
    initiation : collection of state tuples
        I, the states it may start in (not empty).
    policy : mapping from state tuple to action index
        pi: the action it takes in each state it can be in while running (every state of
        I, and the states it passes through).
    termination : collection of state tuples
        The states with beta = 1: reaching one ends the option. The option always takes at
        least one step, so a start in one of them takes ``pi`` once before it can end.

    Raises
    ------
    InvalidModelError
        If ``name`` is not a non-empty str, ``initiation`` is empty, a state of
        ``initiation`` has no action in ``policy``, or an action is not an index >= 0.

    Examples
    --------
    >>> o = Option("right", {(0,), (1,)}, {(0,): 1, (1,): 1}, {(2,)})
    >>> o.can_start((0,)), o.can_start((2,))
    (True, False)
    """

    name: str
    initiation: frozenset[Obs]
    policy: Mapping[Obs, int]
    termination: frozenset[Obs]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidModelError(f"an option's name must be a non-empty str, got "
                                    f"{self.name!r}")
        initiation = frozenset(tuple(s) for s in self.initiation)
        policy = {tuple(s): a for s, a in dict(self.policy).items()}
        if not initiation:
            raise InvalidModelError(f"option {self.name!r}: the initiation set is empty")
        bad = next((a for a in policy.values() if not is_int(a) or a < 0), None)
        if bad is not None:
            raise InvalidModelError(f"option {self.name!r}: action {bad!r} is not an index "
                                    ">= 0")
        missing = sorted(initiation - policy.keys())
        if missing:
            raise InvalidModelError(f"option {self.name!r} may start in {missing[0]} but its "
                                    "policy has no action there")
        object.__setattr__(self, "initiation", initiation)
        object.__setattr__(self, "policy", {s: int(a) for s, a in policy.items()})
        object.__setattr__(self, "termination", frozenset(tuple(s) for s in self.termination))

    def can_start(self, state: Sequence[int]) -> bool:
        """``state in I``."""
        return tuple(state) in self.initiation

    def execute(self, env: Any, state: Sequence[int], gamma: float,
                budget: int | None = None) -> OptionOutcome:
        """Run the option in ``env``, which is in ``state``, until it or the episode ends.

        Parameters
        ----------
        env : FactoredEnv
            Stepped with ``env.step``; it must be in ``state`` (as ``reset`` or the last
            ``step`` left it).
        state : tuple of int
            A state of the initiation set.
        gamma : float
            Discount in [0, 1] of ``r_total``.
        budget : int, optional
            At most this many primitive steps (an episode's remaining ``max_steps``);
            None: no limit.

        Returns
        -------
        OptionOutcome

        Raises
        ------
        InvalidStateError
            If ``state`` is not in the initiation set, or the option reaches a state where
            its policy has no action.
        """
        state = tuple(state)
        if state not in self.initiation:
            raise InvalidStateError(f"option {self.name!r} cannot start in {state}")
        gamma = check_real("gamma", gamma, 0.0, 1.0)
        budget = math.inf if budget is None else check_int("budget", budget, minimum=0)
        s, total, plain, k, terminated = state, 0.0, 0.0, 0, False
        while k < budget:
            a = self.policy.get(s)
            if a is None:
                raise InvalidStateError(f"option {self.name!r} reached {s}, where its policy "
                                        "has no action")
            s2, r, terminated, _, _ = env.step(a)
            total += gamma**k * float(r)
            plain += float(r)
            k += 1
            s = tuple(s2)
            if terminated or s in self.termination:
                return OptionOutcome(total, k, s, bool(terminated), plain, False)
        return OptionOutcome(total, k, s, False, plain, True)


def one_step_option(env: Any, action: int | str) -> Option:
    """The primitive ``action`` as an option: it starts in any non-terminal valid state of
    ``env``, takes ``action`` and ends after one step.

    Raises
    ------
    InvalidActionError
        If ``action`` is not an index or a name of ``env.actions``.

    Examples
    --------
    >>> import fest
    >>> o = one_step_option(fest.make("taxi"), "pickup")
    >>> o.name, len(o.initiation)
    ('pickup', 100)
    """
    actions = list(env.actions)
    if isinstance(action, str) and action in actions:
        action = actions.index(action)
    if not is_int(action) or not 0 <= action < len(actions):
        raise InvalidActionError(f"action {action!r} is not one of {actions} or an index "
                                 f"into them")
    states = [tuple(s) for s in env.valid_states()]
    start = [s for s in states if not env.is_terminal(s)]
    return Option(actions[int(action)], frozenset(start), dict.fromkeys(start, int(action)),
                  frozenset(states))


def taxi_cell(env: Any, state: Sequence[int]) -> Cell:
    """The taxi's cell ``(x, y)`` in ``state`` of a taxi (``Dest, Pass, x, y``) or taxi-loc
    (``Dest, Pass, loc``) environment.

    Raises
    ------
    InvalidModelError
        If ``env``'s variables are neither.

    Examples
    --------
    >>> import fest
    >>> taxi_cell(fest.make("taxi-loc"), (2, 2, 5))
    (1, 4)
    """
    names = [v.name for v in env.variables]
    labels = [v.values[i] for v, i in zip(env.variables, state, strict=True)]
    if names == ["Dest", "Pass", "x", "y"]:
        return labels[2], labels[3]
    if names == ["Dest", "Pass", "loc"]:
        return loc_to_xy(labels[2])
    raise InvalidModelError(f"landmark options need a taxi environment (variables Dest, "
                            f"Pass, x, y or Dest, Pass, loc), got {names}")


def _moves_to(goal: Cell, moves: Sequence[str]) -> dict[Cell, str]:
    """The first move (in ``moves`` order) of a shortest path to ``goal`` from every cell
    that is not ``goal`` (breadth-first search backwards from it)."""
    cells = [(x, y) for x in range(1, 6) for y in range(1, 6)]
    into: dict[Cell, list[Cell]] = {c: [] for c in cells}
    for c in cells:
        for m in moves:
            into[next_cell(*c, m)].append(c)
    distance, frontier = {goal: 0}, deque([goal])
    while frontier:
        c = frontier.popleft()
        for before in into[c]:
            if before not in distance:
                distance[before] = distance[c] + 1
                frontier.append(before)
    return {c: next(m for m in moves if distance[next_cell(*c, m)] == distance[c] - 1)
            for c in cells if c != goal}


def landmark_options(env: Any) -> list[Option]:
    """The hand-made options of a taxi: "go to R", "go to G", "go to B", "go to Y", then
    pickup and putdown as one-step options (:func:`one_step_option`).

    "go to L" may start in every non-terminal valid state whose taxi cell is not L's; it
    drives along a shortest path to L (the first of north, south, east, west that gets one
    step closer: a fixed policy) and ends when the taxi is at L. It never picks up or puts
    down, so it changes only the taxi's position.

    Parameters
    ----------
    env : TaxiEnv or TaxiLocEnv

    Returns
    -------
    list of Option
        In the order of :data:`fest.domains.taxi.LANDMARKS`, then pickup, putdown.

    Raises
    ------
    InvalidModelError
        If ``env`` is not a taxi (:func:`taxi_cell`).

    Examples
    --------
    >>> import fest
    >>> [o.name for o in landmark_options(fest.make("taxi-loc"))]
    ['go to R', 'go to G', 'go to B', 'go to Y', 'pickup', 'putdown']
    """
    actions = list(env.actions)
    moves = [m for m in actions if m in MOVES]
    if len(moves) != len(MOVES) or "pickup" not in actions or "putdown" not in actions:
        raise InvalidModelError(f"landmark options need the taxi's actions, got {actions}")
    states = [tuple(s) for s in env.valid_states()]
    cell = {s: taxi_cell(env, s) for s in states}
    options = []
    for name, goal in LANDMARKS.items():
        first = _moves_to(goal, moves)
        start = [s for s in states if not env.is_terminal(s) and cell[s] != goal]
        options.append(Option(f"go to {name}", frozenset(start),
                              {s: actions.index(first[cell[s]]) for s in start},
                              frozenset(s for s in states if cell[s] == goal)))
    return [*options, one_step_option(env, "pickup"), one_step_option(env, "putdown")]


class SMDPQLearning:
    """SMDP Q-learning over a fixed set of options (module docstring), as a learner.

    Each decision chooses an option epsilon-greedily among those that may start in the
    current state (ties at random), runs it to its end, and updates ``Q(s, o)`` by the
    SMDP rule. It keeps the contract of :class:`fest.learning.episode.Learner`.

    Parameters
    ----------
    env : FactoredEnv
    options : sequence of Option
        Their actions must be actions of ``env``; names must differ.
    settings : Settings, optional
        ``alpha``, ``gamma``, ``epsilon`` and ``max_steps`` (primitive steps per episode);
        default ``Settings()`` (Table 4.1). ``lambda_`` is not used.
    rng : numpy.random.Generator or int, optional
        The only source of randomness (option choice and ties).

    Attributes
    ----------
    Q : QTable
        ``Q[s][j]``, the value of starting option ``j`` in ``s``.
    decisions : list of int
        The number of options chosen in each episode run so far, learning or not.
    last_options : list of str
        The names of the options chosen in the last episode, in order.

    Raises
    ------
    InvalidModelError
        If ``options`` is empty, not all Options, two share a name, or an action is not
        one of ``env``'s.

    Examples
    --------
    >>> import fest
    >>> env = fest.make("taxi-loc")
    >>> learner = SMDPQLearning(env, landmark_options(env), rng=0)
    >>> learner.run_episode(seed=0).truncated
    False
    """

    def __init__(self, env: Any, options: Sequence[Option], settings: Settings | None = None,
                 rng: np.random.Generator | int | None = None) -> None:
        options = list(options)
        if not options or not all(isinstance(o, Option) for o in options):
            raise InvalidModelError(f"options must be a non-empty sequence of Option, got "
                                    f"{options!r}")
        names = [o.name for o in options]
        if len(set(names)) != len(names):
            raise InvalidModelError(f"option names must differ, got {names}")
        n_actions = len(env.actions)
        for o in options:
            bad = next((a for a in o.policy.values() if a >= n_actions), None)
            if bad is not None:
                raise InvalidModelError(f"option {o.name!r} takes action {bad}, not one of the "
                                        f"{n_actions} actions of {env.name}")
        self.env = env
        self.options = options
        self.settings = check_settings(Settings() if settings is None else settings)
        self.rng = check_rng(rng)
        self.structure = None  # no sequence structure: the options are given
        self.Q = QTable(len(options))
        self.decisions: list[int] = []
        self.last_options: list[str] = []
        self._available: dict[Obs, list[int]] = {}

    def available(self, state: Sequence[int]) -> list[int]:
        """Indices of the options that may start in ``state`` (O(s))."""
        state = tuple(state)
        found = self._available.get(state)
        if found is None:
            found = self._available[state] = [j for j, o in enumerate(self.options)
                                              if o.can_start(state)]
        return found

    def update(self, state: Sequence[int], option: int, reward: float, steps: int,
               next_state: Sequence[int], terminated: bool) -> float:
        """One SMDP Q-learning update for option ``option`` started in ``state``.

        ``Q(s, o) += alpha [reward + gamma^steps max_o' Q(s', o') - Q(s, o)]``, the max over
        the options that may start in ``next_state``, and no such term if ``terminated``.

        Parameters
        ----------
        state, next_state : tuple of int
        option : int
            Index into ``options``.
        reward : float
            ``r_total``, the discounted reward of the option's steps.
        steps : int
            ``k`` >= 1, its primitive steps.
        terminated : bool

        Returns
        -------
        float
            The TD error.

        Raises
        ------
        InvalidActionError
            If ``option`` is not an index into ``options``.
        InvalidHistoryError
            If ``reward`` is not a finite number.
        InvalidSettingsError
            If ``steps`` is not an integer >= 1.
        InvalidStateError
            If no option may start in a non-terminal ``next_state``.

        Examples
        --------
        >>> import fest
        >>> env = fest.make("taxi-loc")
        >>> learner = SMDPQLearning(env, landmark_options(env), Settings(alpha=0.5, gamma=0.9))
        >>> learner.update((2, 2, 5), 2, 0.0, 6, (2, 2, 23), False)
        0.0
        """
        if not is_int(option) or not 0 <= option < len(self.options):
            raise InvalidActionError(f"option {option!r} is not an index into the "
                                     f"{len(self.options)} options")
        if not is_real(reward) or not math.isfinite(reward):
            raise InvalidHistoryError(f"reward must be a finite number, got {reward!r}")
        steps = check_int("steps", steps, minimum=1)
        s = self.settings
        target = float(reward)
        if not terminated:
            nxt = self.available(next_state)
            if not nxt:
                raise InvalidStateError(f"no option may start in {tuple(next_state)}")
            row = self.Q[tuple(next_state)]
            target += s.gamma**steps * max(float(row[j]) for j in nxt)
        row = self.Q[tuple(state)]
        delta = target - float(row[option])
        row[option] += s.alpha * delta
        return delta

    def run_episode(self, seed: int | None = None, learn: bool = True) -> EpisodeResult:
        """One episode from ``env.reset(seed=seed)``, decision by decision.

        Parameters
        ----------
        seed : int, optional
        learn : bool
            False: greedy (epsilon 0) and no update.

        Returns
        -------
        EpisodeResult
            ``steps`` counts primitive actions; the structure columns are 0. The number of
            options chosen is appended to :attr:`decisions`, their names are
            :attr:`last_options`.

        Raises
        ------
        InvalidStateError
            If no option may start in a state the episode reaches.
        """
        s, _ = self.env.reset(seed=seed)
        s = tuple(s)
        budget = self.settings.max_steps
        steps, reward = 0, 0.0
        chosen: list[int] = []
        terminated, truncated = bool(self.env.is_terminal(s)), False
        epsilon = self.settings.epsilon if learn else 0.0
        while not terminated:
            if steps >= budget:
                truncated = True
                break
            choices = self.available(s)
            if not choices:
                raise InvalidStateError(f"no option may start in {s}")
            row = self.Q[s]
            j = choices[epsilon_greedy(row[choices], epsilon, self.rng)]
            out = self.options[j].execute(self.env, s, self.settings.gamma, budget - steps)
            chosen.append(j)
            steps += out.steps
            reward += out.undiscounted
            if out.truncated:  # cut off by max_steps: no completed option to learn from
                truncated = True
                break
            if learn:
                self.update(s, j, out.reward, out.steps, out.state, out.terminated)
            s, terminated = out.state, out.terminated
        self.decisions.append(len(chosen))
        self.last_options = [self.options[j].name for j in chosen]
        return EpisodeResult(steps=steps, reward=reward,
                             reward_per_step=reward / steps if steps else 0.0, tree_size=0,
                             update_seconds=0.0, active_steps=0, active_seconds=0.0,
                             truncated=truncated)
