"""Structured DP (SVI, SPI) against flat DP, and its tree operations against brute force.

- Regress: on random small factored MDPs and random value trees, the regressed tree of
  ``R_a + gamma * prime(V)`` equals ``sum_s' P(s' | s, a) (R + gamma V(s'))`` computed from
  ``transition()`` on every valid state (a hypothesis property).
- Merge, argmax_merge and Simplify equal the leafwise operation on every state.
- SVI makes the sweeps of flat value iteration on every domain (the same count and Bellman
  errors, values within 1e-9 on every valid state), and its greedy actions are flat argmax
  actions; SPI equals policy iteration within 1e-9.
- Distractors: the value and policy trees are the same for k = 0 .. 128 and never test a
  distractor; the leaves are never fewer than the distinct values of V*.
- The SPUDD form of coffee solves to the values of its own enumerated model.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.errors import InvalidMDPError, InvalidModelError, UnknownNameError
from fest.models.dp import policy_iteration, value_iteration
from fest.models.factored import ActionDBN, FactoredMDP, Tree, Variable
from fest.models.sdp import (
    argmax_merge,
    merge,
    prime,
    regress,
    simplify,
    structured_policy_iteration,
    structured_value_iteration,
)
from fest.models.spudd import read_spudd
from tests.helpers.models import coffee_spudd

DOMAINS = [("example", {}), ("coffee", {}), ("room", {}), ("taxi", {}), ("taxi-loc", {}),
           ("distractors", {"k": 2})]
IDS = [name if not opts else f"{name}-k{opts['k']}" for name, opts in DOMAINS]
THETA = 1e-8


def test_every_domain_is_compared():
    assert {name for name, _ in DOMAINS} == set(fest.domains.DOMAINS)


# -- random trees and models ---------------------------------------------------------------
def random_tree(rng: np.random.Generator, variables: list[Variable], leaf, depth: int,
                times: tuple[str, ...] = ("t",)) -> Tree:
    """A random tree; a variable may repeat on a path and some nodes have a default child."""
    if depth == 0 or rng.random() < 0.25:
        return Tree.leaf(leaf())
    var = variables[rng.integers(len(variables))]
    time = times[rng.integers(len(times))]
    values = list(var.values)
    listed = values if len(values) == 1 or rng.random() < 0.6 \
        else values[:rng.integers(1, len(values))]
    branches = {v: random_tree(rng, variables, leaf, depth - 1, times) for v in listed}
    default = None if len(listed) == len(values) else random_tree(rng, variables, leaf,
                                                                  depth - 1, times)
    return Tree.node(var, branches, default=default, time=time)


def random_distribution(rng: np.random.Generator, var: Variable) -> dict:
    if rng.random() < 0.3:   # deterministic leaves are common in the domains
        return {var.values[rng.integers(len(var))]: 1.0}
    p = rng.dirichlet(np.ones(len(var)))
    p[-1] = 1.0 - p[:-1].sum()
    return {v: float(q) for v, q in zip(var.values, p, strict=True) if q > 0}


def random_model(seed: int) -> tuple[FactoredMDP, list[Tree]]:
    """A random factored MDP (1-3 variables, 1-3 values, 1-2 actions) and value trees."""
    rng = np.random.default_rng(seed)
    variables = [Variable(f"x{i}", tuple(range(rng.integers(1, 4))))
                 for i in range(rng.integers(1, 4))]
    actions = [f"a{i}" for i in range(rng.integers(1, 3))]
    dbns = []
    for a in actions:
        cpts = {}
        for var in variables:
            if rng.random() < 0.8:   # else the variable persists
                cpts[var.name] = random_tree(rng, variables,
                                             lambda var=var: random_distribution(rng, var), 3)
        dbns.append(ActionDBN(a, cpts))
    rewards = {a: random_tree(rng, variables, lambda: round(float(rng.normal()), 3), 3,
                              ("t", "t+1")) for a in actions}
    gamma = float(rng.uniform(0.0, 1.0))
    first = tuple(0 for _ in variables)
    model = FactoredMDP(variables, actions, dbns, rewards, gamma, terminal=lambda s: False,
                        initial=[(first, 1.0)])
    values = [random_tree(rng, variables, lambda: float(rng.normal()), 4) for _ in range(3)]
    return model, values


def states_of(variables: list[Variable]):
    return itertools.product(*(range(len(v)) for v in variables))


def labels(variables, obs) -> dict:
    return {v.name: v.values[i] for v, i in zip(variables, obs, strict=True)}


# -- Regress, Merge, Simplify --------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_regress_equals_the_expectation_over_transition(seed):
    model, values = random_model(seed)
    g = model.gamma
    for V in values:
        for a, name in enumerate(model.actions):
            target = merge(model.rewards[a], prime(V).map_leaves(lambda v: g * v), "sum")
            Q = regress(target, model, name)
            assert Q.tested_variables("t+1") == ()
            for s in model.valid_states():
                brute = sum(p * (model.reward(s, a, s2) + g * V.evaluate(s2, model.variables))
                            for s2, p in model.transition(s, a))
                assert Q.evaluate(s, model.variables) == pytest.approx(brute, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_merge_and_simplify_equal_the_leafwise_operation(seed):
    rng = np.random.default_rng(seed)
    variables = [Variable(f"x{i}", tuple(range(rng.integers(2, 4)))) for i in range(3)]
    a, b = (random_tree(rng, variables, lambda: float(rng.integers(-3, 4)), 4, ("t", "t+1"))
            for _ in range(2))
    ops = {"sum": lambda x, y: x + y, "max": max, "min": min,
           "difference": lambda x, y: x - y, "product": lambda x, y: x * y}
    merged = {name: merge(a, b, name) for name in ops}
    small = simplify(a)
    best = argmax_merge({"a": a, "b": b})
    for s, s2 in itertools.product(states_of(variables), repeat=2):
        x = a.evaluate(s, variables, s2)
        y = b.evaluate(s, variables, s2)
        for name, fn in ops.items():
            assert merged[name].evaluate(s, variables, s2) == fn(x, y)
        assert small.evaluate(s, variables, s2) == x
        assert best.evaluate(s, variables, s2) == tuple(n for n, v in (("a", x), ("b", y))
                                                        if v == max(x, y))
    assert small.n_nodes() <= a.n_nodes()
    # a path of a simplified tree tests a variable again only below its default branch
    now = simplify(random_tree(rng, variables, lambda: float(rng.integers(0, 2)), 5))
    for path, _ in now.leaves():
        for i, (name, _) in enumerate(path):
            assert all(label == "other" for n, label in path[:i] if n == name)


def test_simplify_drops_tests_fixed_by_the_path_and_rounds():
    A, B = Variable("A", (0, 1, 2)), Variable("B", (0, 1))
    inner = Tree.node(A, {0: Tree.leaf(1.0), 1: Tree.leaf(2.0)}, default=Tree.leaf(3.0))
    t = Tree.node(A, {0: inner, 1: Tree.node(B, {0: Tree.leaf(0.1 + 0.2),
                                                 1: Tree.leaf(0.3)})},
                  default=Tree.node(A, {2: Tree.leaf(7.0)}, default=Tree.leaf(8.0)))
    small = simplify(t)
    assert small.tested_variables() == (A,) and small.n_nodes() == 4
    assert [small.evaluate({"A": a}) for a in (0, 1, 2)] == [1.0, 0.3, 7.0]
    # a test at t+1 is another test than one at t
    late = Tree.node(A, {0: inner}, default=Tree.leaf(0.0), time="t+1")
    assert simplify(late).tested_variables("t") == (A,)


def test_operations_refuse_bad_input():
    A = Variable("A", (0, 1))
    with pytest.raises(UnknownNameError, match="unknown operator 'mean'"):
        merge(Tree.leaf(1.0), Tree.leaf(2.0), "mean")
    with pytest.raises(InvalidModelError, match="two different variables are named 'A'"):
        merge(Tree.node(A, {0: Tree.leaf(0.0), 1: Tree.leaf(1.0)}),
              Tree.node(Variable("A", (0, 1, 2)), {}, default=Tree.leaf(0.0)))
    with pytest.raises(InvalidMDPError, match="tolerance must be a number in"):
        simplify(Tree.leaf(1.0), tolerance=0)
    env = fest.make("coffee")
    with pytest.raises(UnknownNameError, match="unknown action 'Fly'"):
        regress(Tree.leaf(0.0), env.fmdp, "Fly")
    with pytest.raises(InvalidMDPError, match="theta must be a number > 0"):
        structured_value_iteration(env.fmdp, theta=0)
    with pytest.raises(InvalidModelError, match="expected a FactoredMDP"):
        structured_value_iteration(env.to_mdp())
    with pytest.raises(InvalidModelError, match="give terminal= a Tree"):
        structured_value_iteration(random_model(0)[0])    # terminal= a function
    HOC = env.variables[0]
    late = Tree.node(HOC, {False: Tree.leaf(False), True: Tree.leaf(True)}, time="t+1")
    with pytest.raises(InvalidModelError, match="tests \\['HOC'\\] at t\\+1"):
        structured_value_iteration(env.fmdp, terminal=late)
    # leaves of the wrong kind and arguments that are not trees are named, never guessed
    with pytest.raises(InvalidModelError, match="holds 'no'; expected True or False"):
        structured_value_iteration(env.fmdp, terminal=Tree.leaf("no"))
    with pytest.raises(InvalidModelError, match="holds 1; expected True or False"):
        structured_policy_iteration(env.fmdp, valid=Tree.leaf(1))
    with pytest.raises(InvalidModelError, match="holds 'x'; expected a finite number"):
        regress(Tree.leaf("x"), env.fmdp, "Move")
    with pytest.raises(InvalidModelError, match="holds 'x'; expected a finite number"):
        argmax_merge({"a": Tree.leaf("x")})
    with pytest.raises(InvalidModelError, match="holds 'x'; expected a finite number"):
        merge(Tree.leaf("x"), Tree.leaf(1.0), "max")
    for call in (lambda: merge(1.0, Tree.leaf(1.0)), lambda: simplify([1]),
                 lambda: regress({"A": 1}, env.fmdp, "Move"), lambda: prime(None),
                 lambda: argmax_merge({"a": 2.0})):
        with pytest.raises(InvalidModelError, match="expected a Tree"):
            call()
    with pytest.raises(InvalidModelError, match="needs a mapping"):
        argmax_merge([Tree.leaf(1.0)])


# -- SVI and SPI against flat DP -----------------------------------------------------------
def flat_best(mdp, V: np.ndarray, tol: float) -> list[set[str]]:
    """Per state, the actions whose flat Q is within ``tol`` of the best."""
    Q = mdp.q_values(V)
    return [{mdp.actions[a] for a in np.flatnonzero(Q[:, i] >= Q[:, i].max() - tol)}
            for i in range(mdp.n_states)]


def tree_values(tree: Tree, env) -> np.ndarray:
    return np.array([tree.evaluate(s, env.variables) for s in env.valid_states()])


@pytest.mark.parametrize("name, options", DOMAINS, ids=IDS)
def test_svi_equals_value_iteration_on_every_valid_state(name, options):
    env = fest.make(name, **options)
    mdp = env.to_mdp()
    flat = value_iteration(mdp, theta=THETA)
    sol = structured_value_iteration(env.fmdp, theta=THETA)
    # the sweeps of flat value iteration from V = 0: the same count, errors and values
    assert sol.converged and sol.iterations == len(sol.deltas) == flat.iterations
    np.testing.assert_allclose(sol.deltas, flat.deltas, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tree_values(sol.value, env), flat.values, rtol=0, atol=1e-9)
    best = flat_best(mdp, flat.values, 1e-6)
    for i, s in enumerate(env.valid_states()):
        acts = sol.policy.evaluate(s, env.variables)
        if mdp.terminal[i]:
            assert acts == ()
        else:
            assert acts and set(acts) <= best[i], (env.fmdp.describe(s), acts, best[i])
    # the Q trees are the flat Q of the final values (0 at terminal states)
    Q = mdp.q_values(tree_values(sol.value, env))
    for a, action in enumerate(env.actions):
        np.testing.assert_allclose(tree_values(sol.q[action], env), Q[a], atol=1e-9)


@pytest.mark.parametrize("name, options", DOMAINS, ids=IDS)
def test_spi_equals_policy_iteration(name, options):
    env = fest.make(name, **options)
    mdp = env.to_mdp()
    flat = policy_iteration(mdp)
    sol = structured_policy_iteration(env.fmdp, theta=1e-12)
    assert sol.converged
    np.testing.assert_allclose(tree_values(sol.value, env), flat.values, rtol=0, atol=1e-9)
    best = flat_best(mdp, flat.values, 1e-6)
    for i, s in enumerate(env.valid_states()):
        acts = sol.policy.evaluate(s, env.variables)
        assert acts == () if mdp.terminal[i] else (len(acts) == 1 and set(acts) <= best[i])


def test_coffee_keeps_the_exact_tie_of_the_rainy_start():
    env = fest.make("coffee")
    sol = structured_value_iteration(env.fmdp)
    rainy, dry = env.encode({"HOC": False, "HRC": False, "U": False, "W": False, "L": "office",
                             "R": True}), (0, 0, 0, 0, 0, 0)
    assert sol.policy.evaluate(rainy, env.variables) == ("Move", "GetUmbrella")
    assert sol.policy.evaluate(dry, env.variables) == ("Move",)
    # 0.9^3 * 0.8 / (1 - 0.2 * 0.9): the no-umbrella path, three steps then delivery
    assert sol.value.evaluate(rainy, env.variables) == pytest.approx(
        0.9 ** 3 * 0.9 * 0.8 / (1 - 0.18), abs=1e-9)


@pytest.mark.parametrize("name", ["coffee", "room", "taxi"])
def test_leaves_are_at_least_the_distinct_optimal_values(name):
    env = fest.make(name)
    mdp = env.to_mdp()
    flat = value_iteration(mdp, theta=1e-10)
    live = flat.values[~mdp.terminal]
    distinct = len(np.unique(live.round(6)))
    nodes, leaves = structured_value_iteration(env.fmdp).sizes()["value"]
    assert leaves >= distinct and nodes >= leaves
    if name == "coffee":      # structure: far fewer leaves than states
        assert 3 * leaves <= mdp.n_states


@pytest.mark.parametrize("name", ["room", "taxi"])
def test_combinations_that_are_not_states_are_dont_care(name):
    """The valid tree masks them: 0, no action, and no part in the residual."""
    env = fest.make(name)
    mdp = env.to_mdp()
    sol = structured_value_iteration(env.fmdp, theta=THETA)
    flat = value_iteration(mdp, theta=THETA)
    assert sol.iterations == flat.iterations
    np.testing.assert_allclose(sol.deltas, flat.deltas, rtol=0, atol=1e-9)
    valid = set(env.valid_states())
    invalid = [s for s in itertools.product(*(range(len(v)) for v in env.variables))
               if s not in valid]
    assert invalid
    for s in invalid:
        assert sol.value.evaluate(s, env.variables) == 0.0
        assert sol.policy.evaluate(s, env.variables) == ()
    # without the valid tree every combination is swept: the same values on the states
    swept = structured_value_iteration(env.fmdp, theta=THETA, valid=Tree.leaf(True))
    np.testing.assert_allclose(tree_values(swept.value, env), tree_values(sol.value, env),
                               rtol=0, atol=THETA * mdp.gamma / (1 - mdp.gamma))


def test_room_without_discount_converges_as_flat_value_iteration():
    env = fest.make("room", gamma=1.0)
    flat = value_iteration(env.to_mdp(), theta=THETA)
    sol = structured_value_iteration(env.fmdp, theta=THETA, max_iterations=1000)
    assert flat.converged and sol.converged and sol.iterations == flat.iterations
    np.testing.assert_allclose(tree_values(sol.value, env), flat.values, rtol=0, atol=1e-6)


def test_distractors_give_the_same_trees_for_every_k():
    taxi = fest.make("taxi")
    base = structured_value_iteration(taxi.fmdp)
    base_spi = structured_policy_iteration(taxi.fmdp)
    base_states = taxi.valid_states()
    names = {"Dest", "Pass", "x", "y"}
    for k in (0, 2, 8, 32, 128):
        env = fest.make("distractors", base="taxi", k=k)
        sol = structured_value_iteration(env.fmdp)
        assert {v.name for v in sol.value.tested_variables()} <= names
        assert {v.name for v in sol.policy.tested_variables()} <= names
        assert sol.value == base.value and sol.policy == base.policy
        assert sol.iterations == base.iterations
        if k == 128:              # SPI too
            spi = structured_policy_iteration(env.fmdp)
            assert {v.name for v in spi.policy.tested_variables()} <= names
            assert spi.policy == base_spi.policy and spi.value == base_spi.value
        bits = tuple(np.random.default_rng(k).integers(0, 2, k).tolist())
        for s in base_states[::7]:
            assert sol.value.evaluate(s + bits, env.variables) == \
                base.value.evaluate(s, taxi.variables)
    # far below the state count where structure exists: 25 856 states at k = 8
    leaves = base.sizes()["value"][1]
    assert leaves * 50 < len(base_states) * 2 ** 8


def test_spudd_coffee_solves_to_the_values_of_its_own_model():
    spudd = read_spudd(coffee_spudd(0.9, 0.8, 0.9))
    sol = structured_value_iteration(spudd, theta=THETA)   # as read
    flat = value_iteration(spudd.to_mdp(), theta=THETA)
    bound = THETA * spudd.gamma / (1 - spudd.gamma)
    got = np.array([sol.value.evaluate(s, spudd.variables) for s in spudd.valid_states()])
    np.testing.assert_allclose(got, flat.values, rtol=0, atol=bound)
    # and, on the states before delivery, the values of fest's coffee robot
    coffee = fest.make("coffee", move_success=0.9)
    ours = structured_value_iteration(coffee.fmdp)
    for s in spudd.valid_states():
        if s[0] == 0:
            assert sol.value.evaluate(s, spudd.variables) == pytest.approx(
                ours.value.evaluate(s, coffee.variables), abs=1e-6)


def test_a_solution_reports_its_sizes():
    sol = structured_value_iteration(fest.make("example").fmdp)
    sizes = sol.sizes()
    assert sizes["value"] == (sol.value.n_nodes(), len(list(sol.value.leaves())))
    assert set(sizes) == {"value", "policy", "q[a1]", "q[a2]", "q[a3]", "q[a4]"}
    assert len(sol.deltas) == sol.iterations and 0 <= sol.deltas[-1] <= 1e-8 < sol.deltas[0]
