"""TeXDYNA: options discovered from the learned model, chosen by SPITI (thesis Alg. 7).

Kozlova, Sigaud & Meyer ("TeXDYNA: hierarchical reinforcement learning in factored MDPs",
SAB 2010; thesis Sec. 2.4.2.2) run, at every step, the four lines of Alg. 7:

1. UPDATE-FMDP: the ITI update of the learned model (:class:`fest.learning.iti.ModelLearner`);
2. UPDATE-OPTIONS: every leaf of a learned CPT tree ``T[a][v]`` where ``v`` was seen to change
   gives an exit ``<v, a, v_t : v_t+1, c>`` (:class:`Exit`; ``c`` is the leaf's path); every
   exit with a non-empty context makes an option ``<I, pi, e>``, "reach ``c``, then take
   ``a``" (an empty context would make the option the primitive ``a`` itself);
3. UPDATE-POLICY: the option's policy is structured value iteration on its local model (the
   learned CPTs of the context's variables and, recursively, of their parents; reward 1 on
   reaching ``c``, which is terminal);
4. MODIFIED-SPITI: SPITI's epsilon-greedy chooses among the primitive actions (options with
   an empty initiation set and exit) and the options whose ``I`` holds the state; an option
   runs until its exit fires or the state leaves ``I``.

How options compete with the primitives (Sutton, Precup & Singh, "Between MDPs and
semi-MDPs", AIJ 112, 1999): an option is valued in the SMDP form, the discounted rewards along
its way plus the discounted value where it ends (:meth:`TeXDYNA.option_value`); it is chosen
only when it beats every primitive, and the exploratory draws are primitive actions (both
settable). Options call primitive actions only (one level; the thesis leaves the hierarchy
open). The choices are in docs/ambiguities.md#texdyna.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fest.learning.episode import EpisodeResult
from fest.learning.iti import ModelLearner
from fest.learning.policies import greedy
from fest.learning.spiti import SPITI, tie_to_best
from fest.models.factored import ActionDBN, FactoredMDP
from fest.models.sdp import TIE_TOLERANCE, TreeSolution, structured_value_iteration
from fest.models.tree import Tree, Variable
from fest.settings import Settings

__all__ = ["OPTION_SWEEPS", "Exit", "Occupancy", "Option", "TeXDYNA", "find_exits",
           "make_option"]

Obs = tuple[int, ...]
#: Sweeps allowed to solve one option's local model.
OPTION_SWEEPS = 1_000
#: Discounted probability mass below which an option's run is not followed further.
MASS_TOLERANCE = 1e-12


@dataclass(frozen=True, order=True)
class Exit:
    """An exit ``<v, a, v_ch, c>`` (thesis Sec. 2.4.2.2).

    Attributes
    ----------
    variable : str
        ``v``, the variable whose value changes.
    action : str
        ``a``, the action executed in the exit.
    change : tuple (before, after)
        ``v_t : v_t+1``: the most frequent observed change at the leaf (labels).
    context : tuple of (name, label)
        ``c``: the tests of the leaf's path, in path order.
    """

    variable: str
    action: str
    change: tuple[Any, Any]
    context: tuple[tuple[str, Any], ...]

    def holds(self, labels: Mapping[str, Any]) -> bool:
        """True when the state (``{name: label}``) satisfies the context."""
        return all(labels[name] == label for name, label in self.context)

    def __str__(self) -> str:
        where = ", ".join(f"{n}={v}" for n, v in self.context) or "anywhere"
        return f"<{self.variable}, {self.action}, {self.change[0]}:{self.change[1]}, {where}>"


def find_exits(model: ModelLearner) -> list[Exit]:
    """UPDATE-OPTIONS' exits: one per leaf of a learned ``T[a][v]`` where ``v`` changed.

    A leaf gives an exit when one of its samples has ``v_t+1 != v_t``; the change is the most
    frequent such pair (ties: the lowest value indices), the context is the leaf's path.

    Examples
    --------
    >>> import fest
    >>> env = fest.make("coffee")
    >>> find_exits(ModelLearner(env.variables, env.actions))   # nothing seen yet
    []
    """
    found = []
    for a, action in enumerate(model.actions):
        for i, var in enumerate(model.variables):
            for path, table in model.cpts[a][i].leaf_tables(i):
                np.fill_diagonal(table, 0.0)  # table[v_t, v_t+1]: keep the changes only
                if not table.any():
                    continue
                before, after = np.unravel_index(int(np.argmax(table)), table.shape)
                context = tuple((model.variables[j].name, model.variables[j].values[k])
                                for j, k in path)
                found.append(Exit(var.name, action, (var.values[before], var.values[after]),
                                  context))
    return sorted(found, key=str)


@dataclass(frozen=True)
class Occupancy:
    """Where an option started in one local state goes, discounted (its SMDP model).

    Each map is ``{local state: weight}``; the weight of ``y`` is ``sum_t gamma^t P(x_t = y)``
    over the steps ``t`` of the run, and a run ends the first time it is in the context or
    outside ``I`` (or after the option's step limit).

    Attributes
    ----------
    running : dict
        Local states where the option acts (it earns the reward of its action there).
    arrived : dict
        Context states where the run ends: the exit action is taken there.
    left : dict
        States outside ``I``, or where the step limit ran out: the option stops there.
    """

    running: dict[Obs, float]
    arrived: dict[Obs, float]
    left: dict[Obs, float]


@dataclass(frozen=True, eq=False)
class Option:
    """An option ``<I, pi, e>`` reaching an exit's context and taking its action.

    Attributes
    ----------
    exit : Exit
    variables : tuple of str
        The variables of the local model (the context's and their parents, recursively).
    solution : TreeSolution
        SVI on the local model: ``value`` is the discounted chance of reaching the context
        (1 in it), ``policy`` the greedy actions.
    limit : int
        Steps after which a run is abandoned: the local model's number of states.
    local : FactoredMDP
        The local model (its states are tuples of value indices of ``variables``).
    positions : tuple of int
        The indices of ``variables`` in the state.
    """

    exit: Exit
    variables: tuple[str, ...]
    solution: TreeSolution
    limit: int
    local: FactoredMDP = field(repr=False)
    positions: tuple[int, ...] = field(repr=False)
    _occupancy: dict[Obs, Occupancy] = field(default_factory=dict, repr=False)

    def initiation(self, labels: Mapping[str, Any]) -> bool:
        """``s in I``: the context holds, or the local model can reach it."""
        return self.exit.holds(labels) or self.solution.value.evaluate(labels) > 0

    def action(self, labels: Mapping[str, Any], rng: np.random.Generator) -> str:
        """``pi(s)``: the exit's action in the context, else a greedy action (ties at random)."""
        if self.exit.holds(labels):
            return self.exit.action
        best = self.solution.policy.evaluate(labels)
        return best[int(rng.integers(len(best)))]

    def local_state(self, s: Obs) -> Obs:
        """The local model's state of the full state ``s`` (value indices)."""
        return tuple(s[p] for p in self.positions)

    def occupancy(self, x: Obs) -> Occupancy:
        """The discounted run of the option from local state ``x`` in its local model.

        Follows the policy (tied actions equally likely) on the local model's learned CPTs
        until the run is in the context or leaves ``I`` (value 0), for at most ``limit``
        steps; computed once per local state.
        """
        found = self._occupancy.get(x)
        if found is not None:
            return found
        gamma, variables = self.local.gamma, self.local.variables
        running: dict[Obs, float] = {}
        arrived: dict[Obs, float] = {}
        left: dict[Obs, float] = {}
        now = {x: 1.0}
        for step in range(self.limit + 1):
            after: dict[Obs, float] = {}
            for y, w in now.items():
                if self._in_context(y):
                    arrived[y] = arrived.get(y, 0.0) + w
                elif step == self.limit or not self.solution.value.evaluate(y, variables) > 0:
                    left[y] = left.get(y, 0.0) + w
                else:
                    running[y] = running.get(y, 0.0) + w
                    best = self.solution.policy.evaluate(y, variables)
                    for b in best:
                        for z, p in self.local.transition(y, self.local.actions.index(b)):
                            after[z] = after.get(z, 0.0) + gamma * w * p / len(best)
            now = {z: w for z, w in after.items() if w > MASS_TOLERANCE}
            if not now:
                break
        found = self._occupancy[x] = Occupancy(running, arrived, left)
        return found

    def _in_context(self, x: Obs) -> bool:
        return self.exit.holds({v.name: v.values[k]
                                for v, k in zip(self.local.variables, x, strict=True)})


def local_variables(model: ModelLearner, exit: Exit) -> tuple[int, ...]:
    """Indices of the context's variables and of their learned parents, recursively."""
    names = [v.name for v in model.variables]
    todo = [names.index(n) for n, _ in exit.context]
    found: set[int] = set()
    while todo:
        i = todo.pop()
        if i in found:
            continue
        found.add(i)
        for a in range(len(model.actions)):
            todo.extend(names.index(p) for p in model.parents(a, i))
    return tuple(sorted(found))


def make_option(model: ModelLearner, exit: Exit, gamma: float) -> Option:
    """UPDATE-POLICY for one exit: SVI on its local model (the policy reaching ``c``).

    The local model has the learned CPTs of :func:`local_variables` under every action, a
    reward of 1 on entering a state of the context, and the context terminal.
    """
    keep = local_variables(model, exit)
    variables: list[Variable] = [model.variables[i] for i in keep]
    goal = _context_tree(model, exit, time="t")
    reached = _context_tree(model, exit, time="t+1", leaves=(0.0, 1.0))
    dbns = [ActionDBN(action, {model.variables[i].name: model.cpt_tree(a, i) for i in keep})
            for a, action in enumerate(model.actions)]
    start = tuple(0 for _ in variables)
    local = FactoredMDP(variables, model.actions, dbns, reached, gamma, terminal=goal,
                        initial=lambda: [(start, 1.0)])
    solution = structured_value_iteration(local, max_iterations=OPTION_SWEEPS)
    return Option(exit, tuple(v.name for v in variables), solution, local.n_combinations(),
                  local, keep)


def _context_tree(model: ModelLearner, exit: Exit, time: str,
                  leaves: tuple[Any, Any] = (False, True)) -> Tree:
    """A tree testing the context at ``time``: ``leaves[1]`` where it holds, else ``leaves[0]``."""
    tree = Tree.leaf(leaves[1])
    for name, label in reversed(exit.context):
        var = model.variables[[v.name for v in model.variables].index(name)]
        tree = Tree.node(var, {label: tree}, default=Tree.leaf(leaves[0]), time=time)
    return tree


class TeXDYNA(SPITI):
    """The TeXDYNA learner (Kozlova et al. 2010; thesis Alg. 7).

    UPDATE-OPTIONS and UPDATE-POLICY run with each planning phase of
    :class:`~fest.learning.spiti.SPITI`; an option's policy is solved again when the
    structure of a tree of its local model changed.

    Parameters
    ----------
    env, settings, rng
        As :class:`~fest.learning.spiti.SPITI`.
    explore_options : bool
        False (default): an exploratory step (probability ``epsilon``) is a uniformly random
        primitive action. True: it is drawn uniformly among the primitives and the options
        whose ``I`` holds the state (epsilon-greedy over the option set, primitives being
        options: the literal reading of "SPITI chooses one of them").
    explore_while_running : bool
        True (default): every primitive step explores with probability ``epsilon``, also
        while an option runs (the exploratory step ends the option), as in every other
        learner of fest. False: options run to their end and ``epsilon`` applies only where
        a choice is made (call-and-return options, the thesis' reading); fewer exploratory
        steps then flatter TeXDYNA's step counts.
    **options
        ``plan_every``, ``max_sweeps``, ``significance``, ``min_samples`` of SPITI.

    Attributes
    ----------
    exits : list of Exit
    options : dict {Exit: Option}

    Examples
    --------
    >>> import fest
    >>> agent = TeXDYNA(fest.make("coffee"), rng=0)
    >>> result = agent.run_episode(seed=0)
    >>> result.truncated
    False
    """

    def __init__(self, env: Any, settings: Settings | None = None,
                 rng: np.random.Generator | int | None = None, *,
                 explore_options: bool = False, explore_while_running: bool = True,
                 **options: Any) -> None:
        super().__init__(env, settings, rng, **options)
        self.explore_options = bool(explore_options)
        self.explore_while_running = bool(explore_while_running)
        self.exits: list[Exit] = []
        self.options: dict[Exit, Option] = {}
        self._versions: dict[Exit, tuple[int, ...]] = {}
        self._running: Option | None = None
        self._run_steps = 0
        self._last: tuple[Mapping[str, Any], str] | None = None
        self._value_memo: dict[tuple[Exit, Obs], float] = {}

    def plan(self) -> Tree:
        """SPITI's planning phase, then UPDATE-OPTIONS and UPDATE-POLICY."""
        value = super().plan()
        self.update_options()
        self._value_memo = {}
        return value

    def update_options(self) -> None:
        """Exits from the learned trees; options made or re-solved where the model changed."""
        model, gamma = self.model, self.settings.gamma
        self.exits = find_exits(model)
        kept: dict[Exit, Option] = {}
        for e in self.exits:
            if not e.context:
                continue  # "take a anywhere" is the primitive a
            keep = local_variables(model, e)
            version = tuple(model.cpts[a][i].version for a in range(len(model.actions))
                            for i in keep)
            if e in self.options and self._versions[e] == version:
                kept[e] = self.options[e]
            else:
                kept[e] = make_option(model, e, gamma)
                self._versions[e] = version
        self.options = kept
        self._running = None if self._running is None or self._running.exit not in kept \
            else kept[self._running.exit]

    # -- MODIFIED-SPITI ------------------------------------------------------------------
    def option_value(self, option: Option, s: Obs) -> float:
        """``Q(s, o)`` in the SMDP form, on the last plan's trees.

        ``Q(s, o) = sum_y N(y) R_pi(y) + sum_c N(c) Q(c, a) + sum_z N(z) V(z)``: ``N`` the
        option's discounted :meth:`Option.occupancy` from ``s``, ``R_pi`` the learned
        reward of its action along the way, ``Q(c, a)`` SPITI's Q of the exit action where
        the run reaches the context, ``V`` SPITI's value where it stops elsewhere. The
        variables outside the local model keep their values of ``s`` (the local model does
        not see them change).
        """
        key = (option.exit, s)
        found = self._value_memo.get(key)
        if found is not None:
            return found
        run = option.occupancy(option.local_state(s))
        exit_action = self.env.actions.index(option.exit.action)
        rewards, variables = self.planned.rewards, self.env.variables
        total = 0.0
        for y, w in run.running.items():
            at = self._place(s, option, y)
            best = option.solution.policy.evaluate(y, option.local.variables)
            total += w * sum(float(rewards[self.env.actions.index(b)].evaluate(at, variables))
                             for b in best) / len(best)
        for y, w in run.arrived.items():
            total += w * self.q_values(self._place(s, option, y))[exit_action]
        for y, w in run.left.items():
            total += w * max(self.q_values(self._place(s, option, y)))
        self._value_memo[key] = total
        return total

    @staticmethod
    def _place(s: Obs, option: Option, x: Obs) -> Obs:
        at = list(s)
        for p, k in zip(option.positions, x, strict=True):
            at[p] = k
        return tuple(at)

    def choose(self, s: Obs, epsilon: float) -> int:
        """MODIFIED-SPITI: continue the running option, explore, or choose greedily.

        An option is chosen greedily only when its :meth:`option_value` beats every
        primitive's Q by more than ``TIE_TOLERANCE`` (ties among such options at random);
        otherwise the best primitive (ties at random, near ties by
        :func:`~fest.learning.spiti.tie_to_best`). When the last planning phase
        converged, options are not valued: the value is then the optimal value of the
        learned model, which no option's value exceeds (``Q*(s, o) <= V*(s)``), so the
        best primitive is chosen (docs/ambiguities.md#texdyna).
        """
        labels = self.env.decode(s)
        running = self._running is not None and self._still_running(labels)
        explore = (not running or self.explore_while_running) and self.rng.random() < epsilon
        if running and not explore:
            return self._option_step(self._running, labels)
        self._running = None
        available = [o for o in self.options.values() if o.initiation(labels)]
        q = self.q_values(s)
        if explore:
            n = len(q) + (len(available) if self.explore_options else 0)
            pick = int(self.rng.integers(n))
            if pick < len(q):
                return self._primitive(labels, pick)
            return self._start(available[pick - len(q)], labels)
        values = [] if self._converged else [self.option_value(o, s) for o in available]
        top = max(q)
        if values and max(values) > top + TIE_TOLERANCE:
            best = [o for o, v in zip(available, values, strict=True) if v == max(values)]
            return self._start(best[int(self.rng.integers(len(best)))] if len(best) > 1
                               else best[0], labels)
        return self._primitive(labels, greedy(np.array(tie_to_best(q)), self.rng))

    def _primitive(self, labels: Mapping[str, Any], a: int) -> int:
        self._last = (labels, self.env.actions[a])
        return a

    def _start(self, option: Option, labels: Mapping[str, Any]) -> int:
        self._running, self._run_steps = option, 0
        return self._option_step(option, labels)

    def _still_running(self, labels: Mapping[str, Any]) -> bool:
        option = self._running
        fired = self._last is not None and self._last[1] == option.exit.action \
            and option.exit.holds(self._last[0])
        return not fired and self._run_steps < option.limit and option.initiation(labels)

    def _option_step(self, option: Option, labels: Mapping[str, Any]) -> int:
        action = option.action(labels, self.rng)
        self._run_steps += 1
        self.active_steps += 1
        self._last = (labels, action)
        return self.env.actions.index(action)

    def run_episode(self, seed: int | None = None, learn: bool = True) -> EpisodeResult:
        """One episode (:meth:`SPITI.run_episode`); no option runs across episodes."""
        self._running, self._last = None, None
        return super().run_episode(seed, learn)
