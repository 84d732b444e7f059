"""Tests of fest.models.factored: variables, decision trees, DBNs and the factored MDP."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fest.errors import (
    InvalidActionError,
    InvalidModelError,
    InvalidStateError,
    StateSpaceTooLargeError,
    UnknownNameError,
)
from fest.models.factored import ActionDBN, FactoredMDP, Tree, Variable

A = Variable("A", (0, 1))
B = Variable("B", (0, 1))


def fig_2_3_cpt() -> Tree:
    """CPT of A in Fig. 2.3 as the text describes it (A=0, B=0 is not in the text: 0.2)."""
    return Tree.node(A, {1: Tree.leaf({1: 1.0, 0: 0.0}),
                         0: Tree.node(B, {1: Tree.leaf({1: 0.6, 0: 0.4}),
                                          0: Tree.leaf({1: 0.2, 0: 0.8})})})


# -- Variable ----------------------------------------------------------------------------
def test_variable_len_index_and_error_names_variable_and_values():
    v = Variable("Pass", ("R", "G", "B", "Y", "T"))
    assert len(v) == 5 and v.index("T") == 4
    with pytest.raises(InvalidStateError, match=r"'Q' is not a value of variable 'Pass'.*'R', 'G'"):
        v.index("Q")


@pytest.mark.parametrize("name, values", [("", (0, 1)), ("x", ()), ("x", (1, 1))])
def test_variable_rejects_bad_definitions(name, values):
    with pytest.raises(InvalidModelError):
        Variable(name, values)


# -- Tree --------------------------------------------------------------------------------
def test_fig_2_3_tree_evaluates_as_the_text_says():
    cpt = fig_2_3_cpt()
    # "A_{t+1} will be true with probability 1.0 in states (A=1, B=1) and (A=1, B=0)"
    assert cpt.evaluate({"A": 1, "B": 1})[1] == 1.0
    assert cpt.evaluate({"A": 1, "B": 0})[1] == 1.0
    # "when A is 0 and B is 1, with 0.6 probability, A will be 1"
    assert cpt.evaluate({"A": 0, "B": 1})[1] == 0.6
    # observations (value indices) with the variables give the same leaves
    assert cpt.evaluate((0, 1), [A, B]) == cpt.evaluate({"A": 0, "B": 1})
    assert cpt.tested_variables() == (A, B)
    assert cpt.n_nodes() == 5


def test_from_function_merges_the_tabular_cpt_into_the_fig_2_3_tree():
    table = {(1, 1): 1.0, (1, 0): 1.0, (0, 1): 0.6, (0, 0): 0.2}   # the CPT of Fig. 2.3
    tree = Tree.from_function([A, B], lambda s: {1: table[s["A"], s["B"]],
                                                 0: 1.0 - table[s["A"], s["B"]]})
    assert tree == fig_2_3_cpt()


def test_fig_2_4_reward_and_policy_trees_need_three_nodes():
    # reward depends only on A; a policy depending on one variable: 3 nodes, not 4 entries
    reward = Tree.from_function([A, B], lambda s: 10.0 if s["A"] else 0.0)
    policy = Tree.from_function([A, B], lambda s: "a1" if s["B"] else "a2")
    assert reward.n_nodes() == 3 and reward.tested_variables() == (A,)
    assert policy.n_nodes() == 3 and policy.tested_variables() == (B,)
    assert [reward.evaluate({"A": a, "B": b}) for a, b in itertools.product((0, 1), (0, 1))] \
        == [0.0, 0.0, 10.0, 10.0]


def test_default_branch_and_next_state_test():
    C = Variable("C", ("r", "g", "b"))
    t = Tree.node(C, {"r": Tree.leaf(1.0)}, default=Tree.leaf(-1.0), time="t+1")
    assert t.evaluate({}, next_state={"C": "g"}) == -1.0
    assert t.evaluate({}, next_state={"C": "r"}) == 1.0
    assert t.tested_variables("t+1") == (C,) and t.tested_variables("t") == ()
    with pytest.raises(InvalidStateError, match="t\\+1"):
        t.evaluate({"C": "r"})


@pytest.mark.parametrize("make, message", [
    (lambda: Tree.node(A, {2: Tree.leaf(0.0), 0: Tree.leaf(1.0)}), "branch label 2"),
    (lambda: Tree.node(A, {0: Tree.leaf(0.0)}), r"no child for values \[1\]"),
    (lambda: Tree.node(A, {0: Tree.leaf(0.0), 1: 5.0}), "not a Tree"),
    (lambda: Tree.node(A, {0: Tree.leaf(0.0), 1: Tree.leaf(0.0)}, time="t+2"), "'t\\+2'"),
])
def test_tree_validation_errors(make, message):
    with pytest.raises(InvalidModelError, match=message):
        make()


@pytest.mark.parametrize("leaf, message", [
    ({1: 0.7, 0: 0.2}, "sum to 0.9"),
    ({1: 1.2, 0: -0.2}, "-0.2"),
    ({2: 1.0}, "2 is not a value of 'A'"),
    (0.5, "not a {label: prob} mapping"),
])
def test_cpt_leaves_must_be_distributions_over_the_target(leaf, message):
    tree = Tree.node(B, {0: Tree.leaf({1: 1.0}), 1: Tree.leaf(leaf)})
    with pytest.raises(InvalidModelError, match=message) as err:
        tree.check_distribution(A)
    assert "B=1" in str(err.value)  # names the leaf's path
    with pytest.raises(InvalidModelError, match=message):
        FactoredMDP([A, B], ["a"], [ActionDBN("a", {"A": tree})], Tree.leaf(0.0), 0.9,
                    terminal=lambda s: False, initial=[((0, 0), 1.0)])


def test_to_networkx_labels():
    g = fig_2_3_cpt().to_networkx()
    assert g.number_of_nodes() == 5 and g.nodes[0]["label"] == "A"
    assert sorted(d["label"] for _, _, d in g.edges(data=True)) == ["0", "0", "1", "1"]
    assert {g.nodes[n]["label"] for n in g if g.nodes[n]["leaf"]} \
        == {"1: 1, 0: 0", "1: 0.6, 0: 0.4", "1: 0.2, 0: 0.8"}


def test_map_leaves_keeps_the_shape():
    t = fig_2_3_cpt().map_leaves(lambda d: d[1])
    assert t.evaluate({"A": 0, "B": 1}) == 0.6 and t.n_nodes() == 5


# -- ActionDBN ---------------------------------------------------------------------------
def test_dbn_rejects_synchronic_arcs_and_reports_parents():
    late = Tree.node(B, {0: Tree.leaf({0: 1.0}), 1: Tree.leaf({1: 1.0})}, time="t+1")
    with pytest.raises(InvalidModelError, match="synchronic"):
        ActionDBN("a", {"A": late})
    dbn = ActionDBN("a", {"A": fig_2_3_cpt()})
    assert dbn.parents("A") == ("A", "B") and dbn.parents("B") == ("B",)


# -- FactoredMDP -------------------------------------------------------------------------
def two_variable_mdp(**kw) -> FactoredMDP:
    flip_b = Tree.node(B, {0: Tree.leaf({1: 0.5, 0: 0.5}), 1: Tree.leaf({0: 1.0})})
    reward = Tree.node(A, {1: Tree.leaf(1.0), 0: Tree.leaf(0.0)}, time="t+1")
    args = dict(variables=[A, B], actions=["go", "wait"],
                dbns=[ActionDBN("go", {"A": fig_2_3_cpt(), "B": flip_b}), ActionDBN("wait", {})],
                rewards={"go": reward, "wait": Tree.leaf(-1.0)}, gamma=0.9,
                terminal=Tree.node(A, {1: Tree.leaf(True), 0: Tree.leaf(False)}),
                initial=[((0, 0), 0.5), ((0, 1), 0.5)])
    args.update(kw)
    return FactoredMDP(**args)


def test_transition_is_the_product_of_the_leaves():
    m = two_variable_mdp()
    # from (A=0, B=0): A' = 1 w.p. 0.2; B' uniform
    got = dict(m.transition((0, 0), 0))
    assert got == pytest.approx({(0, 0): 0.8 * 0.5, (0, 1): 0.8 * 0.5,
                                 (1, 0): 0.2 * 0.5, (1, 1): 0.2 * 0.5})
    # from (A=0, B=1): A' = 1 w.p. 0.6, B' = 0 surely
    assert dict(m.transition((0, 1), 0)) == pytest.approx({(0, 0): 0.4, (1, 0): 0.6})
    assert m.transition((0, 1), 1) == [((0, 1), 1.0)]  # unlisted variables persist
    assert m.reward((0, 1), 0, (1, 0)) == 1.0 and m.reward((0, 1), 1, (0, 1)) == -1.0


def test_to_mdp_terminal_states_are_absorbing_with_zero_reward():
    mdp = two_variable_mdp().to_mdp()
    assert mdp.states == ["<0, 0>", "<0, 1>", "<1, 0>", "<1, 1>"]  # ravel order
    assert mdp.terminal.tolist() == [False, False, True, True]
    for a in range(2):
        for s in (2, 3):
            assert mdp.P[a, s].tolist() == [float(j == s) for j in range(4)]
            assert not mdp.R[a, s].any()
    assert mdp.P[0, 1].tolist() == pytest.approx([0.4, 0.0, 0.6, 0.0])
    assert mdp.R[0, 1, 2] == 1.0 and mdp.R[1, 0, 0] == -1.0


def test_sample_draws_from_the_leaves():
    m = two_variable_mdp()
    rng = np.random.default_rng(3)
    draws = [m.sample((0, 1), 0, rng) for _ in range(4000)]
    share = sum(d == (1, 0) for d in draws) / len(draws)
    assert set(draws) == {(0, 0), (1, 0)} and abs(share - 0.6) < 0.05  # 6.5 sigma
    again = np.random.default_rng(3)
    assert [m.sample((0, 1), 0, again) for _ in range(4000)] == draws


def test_model_validation_errors():
    with pytest.raises(UnknownNameError, match="unknown variable 'C'"):
        two_variable_mdp(dbns=[ActionDBN("go", {"C": fig_2_3_cpt()}), ActionDBN("wait", {})])
    with pytest.raises(InvalidModelError, match="'wait' has no DBN"):
        two_variable_mdp(dbns=[ActionDBN("go", {})])
    with pytest.raises(UnknownNameError, match="unknown action 'jump'"):
        two_variable_mdp(rewards={"go": Tree.leaf(0.0), "wait": Tree.leaf(0.0),
                                  "jump": Tree.leaf(0.0)})
    with pytest.raises(InvalidModelError, match="not a finite number"):
        two_variable_mdp(rewards=Tree.leaf("high"))
    with pytest.raises(InvalidModelError, match=r"sum to 0\.9"):
        two_variable_mdp(initial=[((0, 0), 0.9)])
    with pytest.raises(InvalidModelError, match="terminal"):
        two_variable_mdp(initial=[((1, 0), 1.0)])
    with pytest.raises(InvalidModelError, match="gamma"):
        two_variable_mdp(gamma=1.5)
    other_a = Variable("A", (0, 1, 2))
    with pytest.raises(InvalidModelError, match="differs"):
        two_variable_mdp(rewards=Tree.node(other_a, {}, default=Tree.leaf(0.0)))


def test_tolerance_is_kept_and_checked():
    assert two_variable_mdp().tolerance is None
    assert two_variable_mdp(tolerance=0.01).tolerance == 0.01
    for bad in (0, -1.0, float("inf"), "0.1"):
        with pytest.raises(InvalidModelError, match="tolerance must be a number > 0"):
            two_variable_mdp(tolerance=bad)


def test_state_and_action_errors_name_the_value():
    m = two_variable_mdp()
    with pytest.raises(InvalidStateError, match=r"B = 2 is outside 0\.\.1"):
        m.transition((0, 2), 0)
    with pytest.raises(InvalidStateError, match="3 entries"):
        m.transition((0, 0, 0), 0)
    with pytest.raises(InvalidActionError, match="action 2"):
        m.transition((0, 0), 2)
    with pytest.raises(InvalidActionError, match="'go'"):
        m.transition((0, 0), "go")


def test_valid_predicate_excludes_states_and_unreachable_invalid_is_an_error():
    m = two_variable_mdp(valid=lambda s: s != (1, 1))
    assert m.valid_states() == ((0, 0), (0, 1), (1, 0))
    with pytest.raises(InvalidStateError, match="not a valid combination"):
        m.check_state((1, 1))
    with pytest.raises(InvalidModelError, match="reaches the invalid state <1, 1>"):
        m.to_mdp()


def test_to_mdp_refuses_large_spaces_with_the_size():
    big = [Variable(f"d{i}", (0, 1)) for i in range(21)]
    m = FactoredMDP(big, ["a"], [ActionDBN("a", {})], Tree.leaf(0.0), 0.9,
                    terminal=lambda s: False, initial=[((0,) * 21, 1.0)])
    with pytest.raises(StateSpaceTooLargeError, match="2097152 combinations"):
        m.to_mdp()
    with pytest.raises(StateSpaceTooLargeError, match="bytes"):
        two_variable_mdp().to_mdp(max_bytes=100)
    with pytest.raises(StateSpaceTooLargeError, match="2097152 combinations"):
        m.valid_states()
    assert len(two_variable_mdp().valid_states(max_states=4)) == 4
    with pytest.raises(StateSpaceTooLargeError, match="4 combinations"):
        two_variable_mdp().valid_states(max_states=3)


def test_initial_may_be_a_callable_read_and_checked_on_first_use():
    calls = []

    def start():
        calls.append(1)
        return [((0, 0), 0.25), ((0, 1), 0.75)]

    m = two_variable_mdp(initial=start)
    assert calls == []                                  # building the model does not list it
    assert m.initial == (((0, 0), 0.25), ((0, 1), 0.75))
    assert m.initial and calls == [1]                   # listed once, then kept
    with pytest.raises(InvalidModelError, match=r"sum to 0\.5"):
        _ = two_variable_mdp(initial=lambda: [((0, 0), 0.5)]).initial
    with pytest.raises(InvalidModelError, match="terminal"):
        _ = two_variable_mdp(initial=lambda: [((1, 0), 1.0)]).initial


# -- property: tree CPT products are distributions ---------------------------------------
@st.composite
def random_models(draw):
    sizes = draw(st.lists(st.integers(2, 3), min_size=1, max_size=3))
    variables = [Variable(f"v{i}", tuple(range(n))) for i, n in enumerate(sizes)]

    def distribution(target):
        weights = draw(st.lists(st.integers(0, 5), min_size=len(target), max_size=len(target))
                       .filter(lambda w: sum(w) > 0))
        return {v: w / sum(weights) for v, w in zip(target.values, weights, strict=True)}

    def tree(target, depth):
        if depth == 0 or draw(st.booleans()):
            return Tree.leaf(distribution(target))
        var = draw(st.sampled_from(variables))
        return Tree.node(var, {v: tree(target, depth - 1) for v in var.values})

    cpts = {v.name: tree(v, 2) for v in variables if draw(st.booleans())}
    return variables, cpts


@settings(max_examples=60, deadline=None)
@given(random_models())
def test_tree_cpt_product_sums_to_one_and_matches_brute_force(model):
    variables, cpts = model
    m = FactoredMDP(variables, ["a"], [ActionDBN("a", cpts)], Tree.leaf(0.0), 0.9,
                    terminal=lambda s: False, initial=[((0,) * len(variables), 1.0)])
    for s in itertools.product(*(range(len(v)) for v in variables)):
        out = dict(m.transition(s, 0))
        assert math.isclose(sum(out.values()), 1.0, abs_tol=1e-12)
        for s2 in itertools.product(*(range(len(v)) for v in variables)):
            expected = 1.0
            for i, v in enumerate(variables):
                if v.name in cpts:
                    expected *= cpts[v.name].evaluate(s, variables).get(v.values[s2[i]], 0.0)
                else:
                    expected *= float(s2[i] == s[i])
            assert math.isclose(out.get(s2, 0.0), expected, abs_tol=1e-12)
