"""read_spudd: the SPUDD format into a FactoredMDP, checked on hand-worked models, and the
published problems of the SPUDD distribution solved as published (SVI, SPI against flat value
iteration on the enumerated model, SPUDD's stopping rule)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fest
from fest.errors import InvalidMDPError, InvalidModelError
from fest.models.dp import policy_evaluation, value_iteration
from fest.models.sdp import structured_policy_iteration, structured_value_iteration
from fest.models.spudd import read_spudd
from fest.models.tree import Tree
from tests.helpers.models import coffee_spudd


@pytest.mark.parametrize("move_success, deliver_success", [(1.0, 0.8), (0.9, 0.8), (0.7, 0.5)])
def test_spudd_coffee_has_the_values_of_fest_coffee(move_success, deliver_success):
    ours = fest.make("coffee", move_success=move_success, deliver_success=deliver_success)
    spudd = read_spudd(coffee_spudd(move_success, deliver_success, 0.9))
    assert [v.name for v in spudd.variables] == [v.name for v in ours.variables]
    assert spudd.actions == tuple(ours.actions) and spudd.metadata["tolerance"] == 1e-4
    v_ours = value_iteration(ours.to_mdp(), theta=1e-12).values
    v_spudd = value_iteration(spudd.to_mdp(), theta=1e-12).values
    live = [i for i, s in enumerate(ours.valid_states()) if s[0] == 0]   # HOC false
    assert ours.valid_states() == list(spudd.valid_states())              # same state order
    np.testing.assert_allclose(v_spudd[live], v_ours[live], atol=1e-9)
    # the CPTs test what the file's trees test (parents of the DBN), e.g. W under Move
    move = spudd.dbns[0]
    assert set(move.parents("W")) == {"HOC", "W", "R", "U"} and move.parents("R") == ("R",)


FEATURES = """
// every feature once: comments, unnormalised CPTs, named and built-in trees,
// primed leaves, [+ ] and [* ], an old-style action cost and a cost tree
(variables (x a b c) (y on off))
unnormalised
dd half (x (a (1 1 0)) (b (0 1 1)) (c (1 0 1))) enddd
action go 0.25
    x [+ (half) (y (on (0 0 2)) (off (0 0 0)))]
    y (y' (on (3)) (off (1)))
    cost (x (a (1.0)) (b (0.0)) (c (0.5)))
endaction
action stay
    x (SAMEx)
    y [* (SAMEy) (x (a (1)) (b (1)) (c (1)))]
endaction
reward [+ (x (a (0)) (b (1)) (c (2))) (y (on (10)) (off (0)))]
discount 0.5
horizon 7
"""


def test_every_format_feature_reads_as_worked_by_hand():
    m = read_spudd(FEATURES)
    assert [(v.name, v.values) for v in m.variables] == [("x", ("a", "b", "c")),
                                                          ("y", ("on", "off"))]
    assert m.gamma == 0.5 and dict(m.metadata) == {"horizon": 7.0}
    x_a, y_on = (0, 0), 0
    # go from x=a, y=on: x ~ (1, 1, 2)/4, y ~ (3, 1)/4 (unnormalised, primed leaves)
    dist = dict(m.transition(x_a, 0))
    assert dist == pytest.approx({(0, 0): 3 / 16, (0, 1): 1 / 16, (1, 0): 3 / 16,
                                  (1, 1): 1 / 16, (2, 0): 6 / 16, (2, 1): 2 / 16})
    # from x=b, y=off: x ~ (0, 1, 1)/2
    assert dict(m.transition((1, 1), 0)) == pytest.approx(
        {(1, 0): 3 / 8, (1, 1): 1 / 8, (2, 0): 3 / 8, (2, 1): 1 / 8})
    assert m.transition((2, 1), 1) == [((2, 1), 1.0)]
    # reward(s) - cost(s) - 0.25 for go; reward(s) for stay (state-based, next state unused)
    assert m.reward(x_a, 0, (2, 1)) == pytest.approx(0 + 10 - 1.0 - 0.25)
    assert m.reward((2, 1), 0, (0, 0)) == pytest.approx(2 + 0 - 0.5 - 0.25)
    assert m.reward((1, y_on), 1, (1, y_on)) == 11.0
    assert not m.is_terminal((0, 0)) and len(m.initial) == 6


def test_reads_a_path_or_its_name(tmp_path):
    f = tmp_path / "features.spudd"
    f.write_text(FEATURES)
    for given in (f, str(f)):
        m = read_spudd(given)
        assert m.actions == ("go", "stay")


@pytest.mark.parametrize("change, message", [
    (("y (y' (on (3)) (off (1)))", "y (x' (a (1)) (b (1)) (c (1)))"), "only a CPT's own"),
    (("    y (y' (on (3)) (off (1)))\n", ""), r"no CPT for \['y'\]"),
    (("(SAMEx)", "(x (a (1 0)) (b (0 1 0)) (c (0 0 1)))"), "expected 3 probabilities"),
    (("\nunnormalised\n", "\n"), "sum to 4"),
    (("(c (1 0 1))) enddd", "(d (1 0 1))) enddd"), r"branches \['a', 'b', 'd'\]"),
    (("(SAMEx)", "(SAMEz)"), "unknown tree name 'SAMEz'"),
    (("(x (a (1.0)) (b", "(z (a (1.0)) (b"), "unknown variable 'z'"),
    (("discount 0.5", ""), "needs at least one action, a reward and a discount"),
    (("horizon 7", "horizon seven"), "horizon must be a number"),
    (("horizon 7", "(observations (o 1))"), "POMDP construct"),
    (("endaction\nreward", "endaction\nrewards"), "unexpected 'rewards'"),
    (("[* (SAMEy)", "[- (SAMEy)"), "followed by '\\*' or '\\+'"),
    (("reward [+", "reward [+ (y (on (1 2)) (off (0 0)))"), "one number"),
])
def test_errors_name_the_problem(change, message):
    old, new = change
    assert old in FEATURES
    with pytest.raises(InvalidModelError, match=message):
        read_spudd(FEATURES.replace(old, new, 1))


def test_truncated_text_and_wrong_input_are_errors():
    with pytest.raises(InvalidModelError, match="unexpected end"):
        read_spudd(FEATURES[:FEATURES.index("endaction")])
    with pytest.raises(InvalidModelError, match="text or path"):
        read_spudd(42)


# -- the published problems of the SPUDD distribution (data/fixtures/spudd) ------------------
FIXTURES = Path(__file__).parents[2] / "data" / "fixtures" / "spudd"
#: file: (variables, states, actions, tolerance); all have discount 0.9
PUBLISHED = {"coffee.dat": (6, 64, 4, 0.1), "elev1.dat": (2, 15, 3, 0.01),
             "elev2.dat": (5, 2560, 3, 0.01), "factory.dat": (14, 55296, 14, 0.1)}
ENUMERATED = [pytest.param("coffee.dat"), pytest.param("elev1.dat"),
              pytest.param("elev2.dat", marks=pytest.mark.slow)]


def spudd_rule(m) -> float:
    """SPUDD's threshold on the Bellman error: tolerance (1 - gamma) / (2 gamma)."""
    return m.tolerance * (1 - m.gamma) / (2 * m.gamma)


def tree_values(tree, m) -> np.ndarray:
    return np.array([tree.evaluate(s, m.variables) for s in m.valid_states()])


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_published_problems_read_as_published(name):
    m = read_spudd(FIXTURES / name)
    n_variables, n_states, n_actions, tolerance = PUBLISHED[name]
    assert (len(m.variables), m.n_combinations(), len(m.actions)) == (n_variables, n_states,
                                                                       n_actions)
    assert m.gamma == 0.9 and m.tolerance == tolerance == m.metadata["tolerance"]
    assert m.terminal_tree == Tree.leaf(False) and m.valid_tree == Tree.leaf(True)


@pytest.mark.parametrize("name", ENUMERATED)
def test_svi_and_spi_equal_flat_value_iteration_on_published_problems(name):
    m = read_spudd(FIXTURES / name)
    flat = value_iteration(m.to_mdp(), theta=1e-12)
    svi = structured_value_iteration(m, theta=1e-10)          # within 9e-10 of V*
    spi = structured_policy_iteration(m)
    assert svi.converged and spi.converged
    np.testing.assert_allclose(tree_values(svi.value, m), flat.values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tree_values(spi.value, m), flat.values, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ENUMERATED)
def test_svi_on_a_published_file_stops_by_spudds_rule(name):
    """Without theta, SVI stops at the first Bellman error <= tolerance (1 - g) / (2 g): the
    sweep at which flat value iteration with that theta stops, with its values; those are
    within tolerance / 2 of V*, and the greedy policy within tolerance of optimal."""
    m = read_spudd(FIXTURES / name)
    mdp, rule = m.to_mdp(), spudd_rule(m)
    sol = structured_value_iteration(m)
    assert sol.converged and sol.deltas[-1] <= rule < min(sol.deltas[:-1])
    flat = value_iteration(mdp, theta=rule)
    assert sol.iterations == flat.iterations
    V = tree_values(sol.value, m)
    np.testing.assert_allclose(V, flat.values, rtol=0, atol=1e-9)
    V_star = value_iteration(mdp, theta=1e-12).values
    assert np.abs(V - V_star).max() <= m.tolerance / 2
    greedy = np.array([m.actions.index(sol.policy.evaluate(s, m.variables)[0])
                       for s in m.valid_states()])
    loss = V_star - policy_evaluation(mdp, greedy)
    assert -1e-9 <= loss.min() and loss.max() <= m.tolerance
    # a given theta is used as it is
    finer = structured_value_iteration(m, theta=rule / 100)
    assert finer.deltas[-1] <= rule / 100 and finer.iterations > sol.iterations


def test_spudds_rule_needs_gamma_below_one_and_is_one_sweep_at_gamma_zero():
    text = (FIXTURES / "elev1.dat").read_text()
    with pytest.raises(InvalidMDPError, match="0 at gamma = 1: give theta="):
        structured_value_iteration(read_spudd(text.replace("discount 0.9", "discount 1.0")))
    undiscounted = read_spudd(text.replace("discount 0.9", "discount 1.0"))
    assert structured_value_iteration(undiscounted, theta=1e-3, max_iterations=50).iterations
    myopic = read_spudd(text.replace("discount 0.9", "discount 0.0"))
    sol = structured_value_iteration(myopic)
    flat = value_iteration(myopic.to_mdp(), theta=1e-12)
    assert sol.iterations == 1
    np.testing.assert_allclose(tree_values(sol.value, myopic), flat.values, rtol=0, atol=1e-12)


# -- the factory: 55 296 states, too many for the dense enumerated model ----------------------
def on_every_state(tree, variables, states: np.ndarray, leaf) -> list:
    """``leaf(data)`` of the leaf each row of ``states`` (value indices) reaches in ``tree``."""
    column = {var.name: i for i, var in enumerate(variables)}
    out: list = [None] * len(states)

    def rec(t, rows: np.ndarray) -> None:
        if t.is_leaf:
            value = leaf(t.data)
            for r in rows:
                out[r] = value
            return
        assert t.time == "t"
        at = states[rows, column[t.variable.name]]
        for j, v in enumerate(t.variable.values):
            rec(t.child(v), rows[at == j])

    rec(tree, np.arange(len(states)))
    return out


def sparse_model(m):
    """Every state (value indices, the last variable fastest), and per action the sparse
    matrix ``P[s, s'] = prod_i P(x_i' | s)`` and the reward vector, from the DBNs as read."""
    import scipy.sparse

    dims = [len(var) for var in m.variables]
    states = np.array(np.unravel_index(np.arange(int(np.prod(dims))), dims)).T
    strides = [int(np.prod(dims[i + 1:])) for i in range(len(dims))]
    matrices, rewards = [], []
    for a in range(len(m.actions)):
        rows, cols, probs = np.arange(len(states)), np.zeros(len(states), int), np.ones(len(states))
        for i, var in enumerate(m.variables):
            tree = m.dbns[a].cpts.get(var.name)
            if tree is None:        # the variable keeps its value
                P = np.eye(dims[i])[states[:, i]]
            else:
                P = np.array(on_every_state(tree, m.variables, states,
                                            lambda d, var=var: [d.get(v, 0.0) for v in var.values]))
            parts = [(rows[keep], cols[keep] + j * strides[i], probs[keep] * P[rows[keep], j])
                     for j in range(dims[i]) if (keep := P[rows, j] > 0).any()]
            rows, cols, probs = (np.concatenate(x) for x in zip(*parts, strict=True))
        matrices.append(scipy.sparse.csr_matrix((probs, (rows, cols)), shape=(len(states),) * 2))
        rewards.append(np.array(on_every_state(m.rewards[a], m.variables, states, float)))
    return states, matrices, rewards


@pytest.mark.slow
def test_factory_svi_sweeps_are_flat_value_iteration_sweeps():
    """The factory's first sweeps, sweep for sweep, against value iteration on a sparse
    enumeration of the file (every state, every action): the same Bellman errors and values
    within 1e-9. (Solving it to SPUDD's rule takes over a minute on 2 cores.)"""
    m = read_spudd(FIXTURES / "factory.dat")
    states, matrices, rewards = sparse_model(m)
    index = {tuple(s): k for k, s in enumerate(states.tolist())}
    for k in np.random.default_rng(0).integers(0, len(states), 20):   # the reference itself
        for a, P in enumerate(matrices):
            row = P.getrow(k)
            assert dict(zip(row.indices.tolist(), row.data.tolist(), strict=True)) == \
                pytest.approx({index[s]: p for s, p in m.transition(tuple(states[k]), a)})
            s = tuple(states[k].tolist())
            assert rewards[a][k] == pytest.approx(m.reward(s, a, s))
    sweeps = 6
    V, deltas = np.zeros(len(states)), []
    for _ in range(sweeps):
        new = np.max([r + m.gamma * (P @ V) for P, r in zip(matrices, rewards, strict=True)],
                     axis=0)
        deltas.append(np.abs(new - V).max())
        V = new
    sol = structured_value_iteration(m, max_iterations=sweeps)
    assert not sol.converged and sol.iterations == sweeps
    np.testing.assert_allclose(sol.deltas, deltas, rtol=0, atol=1e-9)
    got = np.array([sol.value.evaluate(tuple(s), m.variables) for s in states.tolist()])
    np.testing.assert_allclose(got, V, rtol=0, atol=1e-9)
