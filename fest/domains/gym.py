"""Adapters between fest domains and Gymnasium (optional extra ``compare``).

:func:`as_gymnasium` wraps a fest domain as a real ``gymnasium.Env``; :func:`from_gymnasium`
turns a Gymnasium toy-text environment with a tabular model (``env.unwrapped.P``) into a
fest domain, with one state variable or, when its state number is a ravelled index of
independent parts (Taxi-v4), with those parts as variables. Gymnasium is imported only
inside the functions: ``import fest.domains.gym`` works without it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fest.checks import is_int
from fest.domains.base import FactoredEnv
from fest.errors import InvalidModelError
from fest.models.factored import ActionDBN, FactoredMDP, Tree, Variable

__all__ = ["TAXI_V4_ACTIONS", "TAXI_V4_FACTORS", "as_gymnasium", "from_gymnasium"]

#: Taxi-v4's state number is ``((row * 5 + col) * 5 + passenger) * 4 + destination``.
TAXI_V4_FACTORS = (("row", 5), ("col", 5), ("passenger", 5), ("destination", 4))
#: Taxi-v4's actions, in its order.
TAXI_V4_ACTIONS = ("south", "north", "east", "west", "pickup", "dropoff")

#: Largest |P(s'|s, a) - prod_i P(x_i'|s, a)| for a Gymnasium model to count as factored.
PRODUCT_TOLERANCE = 1e-12


def _gymnasium() -> Any:
    try:
        import gymnasium
    except ModuleNotFoundError as error:
        raise ModuleNotFoundError(
            "fest.domains.gym needs gymnasium, which is not installed; install the "
            "extra 'compare': pip install 'fest[compare]'", name="gymnasium") from error
    return gymnasium


@functools.cache
def _adapter_class() -> type:
    gym = _gymnasium()
    spaces = gym.spaces

    class FestGymEnv(gym.Env):
        """A fest domain as a ``gymnasium.Env`` (made by :func:`as_gymnasium`)."""

        metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (gymnasium's API)

        def __init__(self, env: FactoredEnv) -> None:
            self.fest_env = env
            sizes = [len(v) for v in env.variables]
            self._single = len(sizes) == 1
            self.observation_space = (spaces.Discrete(sizes[0]) if self._single
                                      else spaces.MultiDiscrete(sizes))
            self.action_space = spaces.Discrete(len(env.actions))
            self.render_mode = None

        def _to_gym(self, obs: tuple[int, ...]) -> Any:
            return obs[0] if self._single else np.array(obs, dtype=np.int64)

        def reset(self, *, seed: int | None = None,
                  options: Mapping[str, Any] | None = None) -> tuple[Any, dict]:
            super().reset(seed=seed)
            # one generator for both: gymnasium's np_random drives the fest domain
            self.fest_env.np_random = self.np_random
            options = dict(options or {})
            if "state" in options and self._single and is_int(options["state"]):
                options["state"] = (options["state"],)
            obs, info = self.fest_env.reset(options=options)
            return self._to_gym(obs), info

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            obs, reward, terminated, truncated, info = self.fest_env.step(action)
            return self._to_gym(obs), float(reward), terminated, truncated, info

        def __repr__(self) -> str:
            return f"as_gymnasium({self.fest_env!r})"

    return FestGymEnv


def as_gymnasium(env: FactoredEnv) -> Any:
    """Wrap a fest domain as a ``gymnasium.Env``.

    The observation space is ``Discrete(n)`` for a domain with one variable (the
    observation is the value index), else ``MultiDiscrete`` of the variables' sizes (an
    int64 array of value indices, in ``env.variables`` order); the action space is
    ``Discrete(len(env.actions))``. ``reset(seed=...)`` seeds Gymnasium's ``np_random``,
    which the fest domain then uses, so one seed gives one trajectory.
    ``reset(options={"state": obs})`` starts from a state given as the observation. The
    wrapper never truncates (as the fest domain; add ``gymnasium.wrappers.TimeLimit``).

    Parameters
    ----------
    env : FactoredEnv
        A fest domain (``fest.make(...)`` or :func:`from_gymnasium`).

    Returns
    -------
    gymnasium.Env
        With the attribute ``fest_env`` (the wrapped domain).

    Raises
    ------
    InvalidModelError
        If ``env`` is not a fest domain.
    ModuleNotFoundError
        If gymnasium is not installed (the message names the extra ``compare``).

    Examples
    --------
    >>> import fest
    >>> genv = as_gymnasium(fest.make("taxi"))
    >>> genv.observation_space, genv.action_space
    (MultiDiscrete([4 5 5 5]), Discrete(6))
    >>> obs, info = genv.reset(seed=0)
    >>> obs.tolist(), genv.step(1)[0].tolist()   # action 1 of fest's taxi is south
    ([1, 1, 0, 0], [1, 1, 0, 0])
    """
    _gymnasium()  # the adapter class is cached: check the extra on every call
    if not isinstance(env, FactoredEnv):
        raise InvalidModelError(f"as_gymnasium needs a fest domain (a FactoredEnv), got {env!r}")
    return _adapter_class()(env)


def _outcomes(u: Any, s: int, a: int) -> dict[int, tuple[float, float, bool]]:
    # {s': (probability, reward, done)} of Gymnasium's P[s][a], equal next states merged
    out: dict[int, tuple[float, float, bool]] = {}
    for p, s2, r, done in u.P[s][a]:
        s2, p, r, done = int(s2), float(p), float(r), bool(done)
        if p <= 0:
            continue
        if s2 in out:
            p0, r0, d0 = out[s2]
            if r0 != r or d0 != done:
                raise InvalidModelError(
                    f"P[{s}][{a}] lists next state {s2} twice with different rewards or ends "
                    f"({r0}, {d0}) and ({r}, {done}): not a model R(s, a, s')")
            p += p0
        out[s2] = (p, r, done)
    return out


def from_gymnasium(gym_env: Any, factors: Sequence[tuple[str, int]] | None = None,
                   actions: Sequence[str] | None = None, gamma: float = 0.9,
                   name: str | None = None) -> FactoredEnv:
    """A fest domain with the tabular model of a Gymnasium toy-text environment.

    Reads ``gym_env.unwrapped.P`` (``P[s][a]`` = list of ``(probability, next state,
    reward, terminated)``) and ``unwrapped.initial_state_distrib``. A state is terminal when
    some transition into it is flagged terminated; the flag must then agree on every
    transition an episode can take (from the start states through non-terminal ones).
    Transitions out of terminal states are not used: fest episodes end there and
    ``to_mdp()`` makes them absorbing. States no episode reaches may disagree (Taxi-v4's
    96 states with the passenger already at the destination but the taxi elsewhere move
    into terminal states without the flag): fest ends an episode on entering a terminal
    state whatever the way in.

    Parameters
    ----------
    gym_env : gymnasium.Env
        With ``Discrete`` observation and action spaces and a ``P`` table (Taxi-v4,
        FrozenLake-v1, CliffWalking-v1, ...). A wrapper (TimeLimit) is looked through:
        its step limit is not kept (use ``Settings.max_steps``).
    factors : sequence of (name, size), optional
        Read the state number as ``np.ravel_multi_index(values, sizes)`` and make one
        variable per part (:data:`TAXI_V4_FACTORS` for Taxi-v4). The next values must then
        be independent given the state (a DBN without synchronic arcs: checked to 1e-12)
        and the reward must depend on ``(s, a)`` only. Default: one variable ``s``.
    actions : sequence of str, optional
        Action names (default ``a0, a1, ...``; :data:`TAXI_V4_ACTIONS`).
    gamma : float
        Discount factor (Gymnasium has none).
    name : str, optional
        Default ``"gymnasium:<spec id>"``.

    Returns
    -------
    FactoredEnv
        Its ``to_mdp()`` equals Gymnasium's ``P`` on every non-terminal state.

    Raises
    ------
    InvalidModelError
        If the environment has no ``P`` or start distribution, its spaces are not
        ``Discrete``, the sizes of ``factors`` do not multiply to the number of states, the
        terminated flags disagree, or the model does not factor as asked.
    ModuleNotFoundError
        If gymnasium is not installed (the message names the extra ``compare``).

    Examples
    --------
    >>> import gymnasium
    >>> env = from_gymnasium(gymnasium.make("FrozenLake-v1"))
    >>> [v.name for v in env.variables], len(env.valid_states()), env.actions
    (['s'], 16, ['a0', 'a1', 'a2', 'a3'])
    >>> env.to_mdp().terminal.nonzero()[0].tolist()   # the holes and the goal
    [5, 7, 11, 12, 15]
    """
    gym = _gymnasium()
    u = getattr(gym_env, "unwrapped", gym_env)
    for attr in ("P", "initial_state_distrib", "observation_space", "action_space"):
        if not hasattr(u, attr):
            raise InvalidModelError(f"{u!r} has no attribute {attr!r}: not a tabular "
                                    "toy-text environment")
    if not isinstance(u.observation_space, gym.spaces.Discrete) \
            or not isinstance(u.action_space, gym.spaces.Discrete):
        raise InvalidModelError(f"{u!r} needs Discrete spaces, has {u.observation_space} and "
                                f"{u.action_space}")
    n_states, n_actions = int(u.observation_space.n), int(u.action_space.n)
    factors = [("s", n_states)] if factors is None else [(str(n), int(k)) for n, k in factors]
    sizes = tuple(k for _, k in factors)
    if math.prod(sizes) != n_states:
        raise InvalidModelError(f"factors {factors} have {math.prod(sizes)} combinations, "
                                f"expected the {n_states} states of {u!r}")
    actions = [f"a{i}" for i in range(n_actions)] if actions is None else list(actions)
    if len(actions) != n_actions:
        raise InvalidModelError(f"{len(actions)} action names {actions} for {n_actions} actions")

    table = [[_outcomes(u, s, a) for a in range(n_actions)] for s in range(n_states)]
    ends = {s2 for row in table for out in row for s2, (_, _, done) in out.items() if done}
    start = np.asarray(u.initial_state_distrib, dtype=float)
    _check_ends(table, ends, [s for s, p in enumerate(start) if p > 0])

    variables = [Variable(n, tuple(range(k))) for n, k in factors]
    obs_of = [tuple(int(i) for i in np.unravel_index(s, sizes)) for s in range(n_states)]
    if len(variables) == 1:
        dbns, rewards = _single_variable_model(variables[0], table, actions, ends)
    else:
        dbns, rewards = _factored_model(variables, table, actions, ends, obs_of, sizes)
    initial = [(obs_of[s], float(p)) for s, p in enumerate(start) if p > 0]
    terminal = frozenset(obs_of[s] for s in ends)
    fmdp = FactoredMDP(variables, actions, dbns, rewards, gamma,
                       terminal=terminal.__contains__, initial=initial)
    spec = getattr(gym_env, "spec", None)
    if name is None:
        name = f"gymnasium:{spec.id}" if spec is not None else f"gymnasium:{type(u).__name__}"
    return FactoredEnv(fmdp, name, {"factors": factors, "gamma": gamma})


def _check_ends(table: list, ends: set[int], starts: list[int]) -> None:
    # the terminated flag must be a property of the next state on every transition an
    # episode can take: from the start states, through non-terminal states
    seen, todo = set(starts), list(starts)
    while todo:
        s = todo.pop()
        if s in ends:
            raise InvalidModelError(f"start state {s} is terminal (reached with terminated=True)")
        for a, out in enumerate(table[s]):
            for s2, (_, _, done) in out.items():
                if done != (s2 in ends):
                    raise InvalidModelError(
                        f"P[{s}][{a}] reaches {s2} with terminated={done}, but other "
                        f"transitions into {s2} say {not done}")
                if s2 not in seen and s2 not in ends:
                    seen.add(s2)
                    todo.append(s2)


def _single_variable_model(var: Variable, table: list, actions: list[str],
                           ends: set[int]) -> tuple[list[ActionDBN], dict[str, Tree]]:
    dbns, rewards = [], {}
    for a, action in enumerate(actions):
        cpt, reward = {}, {}
        for s, row in enumerate(table):
            out = row[a]
            cpt[s] = Tree.leaf({s2: p for s2, (p, _, _) in out.items()})
            rs = {s2: r for s2, (_, r, _) in out.items()}
            if len(set(rs.values())) == 1:
                reward[s] = Tree.leaf(next(iter(rs.values())))
            else:  # R(s, a, s'): test the next state (unreachable s' get 0, never used)
                reward[s] = Tree.node(var, {s2: Tree.leaf(r) for s2, r in rs.items()},
                                      default=Tree.leaf(0.0), time="t+1")
        dbns.append(ActionDBN(action, {var.name: Tree.node(var, cpt)}))
        rewards[action] = Tree.node(var, reward)
    return dbns, rewards


def _factor_row(out: dict, obs_of: list[tuple[int, ...]],
                sizes: tuple[int, ...]) -> tuple[list[dict[int, float]], set[float], float]:
    # the marginal of each part, the rewards, and the largest |joint - product of marginals|
    parts: list[dict[int, float]] = [{} for _ in sizes]
    for s2, (p, _, _) in out.items():
        for i, value in enumerate(obs_of[s2]):
            parts[i][value] = parts[i].get(value, 0.0) + p
    error = 0.0
    for combo in _combinations(parts):
        product = math.prod(parts[i][v] for i, v in enumerate(combo))
        joint = out.get(int(np.ravel_multi_index(combo, sizes)), (0.0,))[0]
        error = max(error, abs(product - joint))
    return parts, {r for _, r, _ in out.values()}, error


def _factored_model(variables: list[Variable], table: list, actions: list[str],
                    ends: set[int], obs_of: list[tuple[int, ...]],
                    sizes: tuple[int, ...]) -> tuple[list[ActionDBN], dict[str, Tree]]:
    names = [v.name for v in variables]

    def index(labels: dict) -> int:
        return int(np.ravel_multi_index([labels[n] for n in names], sizes))

    dbns, rewards = [], {}
    for a, action in enumerate(actions):
        marginals, reward = [], []
        for s, row in enumerate(table):
            parts, rs, error = _factor_row(row[a], obs_of, sizes)
            if s in ends and (error > PRODUCT_TOLERANCE or len(rs) != 1):
                # never used (episodes end in s): any factored row will do, take "stay"
                parts, rs, error = [{v: 1.0} for v in obs_of[s]], {0.0}, 0.0
            if error > PRODUCT_TOLERANCE:
                raise InvalidModelError(
                    f"under {action!r} from state {s} the next values of {names} are not "
                    f"independent (|P - product of the parts| = {error:g}): use factors=None")
            if len(rs) != 1:
                raise InvalidModelError(
                    f"under {action!r} from state {s} the reward depends on the next state "
                    f"({sorted(rs)}); factors need R(s, a): use factors=None")
            marginals.append(parts)
            reward.append(rs.pop())
        dbns.append(ActionDBN(action, {
            n: Tree.from_function(variables, lambda lab, i=i, m=marginals: m[index(lab)][i])
            for i, n in enumerate(names)}))
        rewards[action] = Tree.from_function(variables,
                                             lambda lab, rw=reward: rw[index(lab)])
    return dbns, rewards


def _combinations(parts: list[dict[int, float]]) -> list[tuple[int, ...]]:
    # every combination of values with a positive marginal probability
    combos: list[tuple[int, ...]] = [()]
    for part in parts:
        combos = [(*c, v) for c in combos for v in part]
    return combos
