"""ITI trees: the chi-square test against scipy, counts against brute force, learned structure.

- The statistic and degrees of freedom equal ``scipy.stats.chi2_contingency(correction=False)``
  on random tables; the library's own p-value (the regularized upper incomplete gamma)
  equals ``scipy.stats.chi2.sf`` / ``logsf``, also far in the tail.
- Leaf counts equal the number of samples that satisfy the leaf's path, counted from the
  raw samples; a CPT leaf is ``n_y / N``; an unseen leaf keeps the variable's value.
- After enough uniformly drawn samples on coffee and taxi, every learned CPT tree tests the
  true DBN parents (up to variables that are functions of each other on the states the
  samples come from), and SVI on the learned model reaches the flat-VI values.
- Incremental SVI (chunks of Bellman sweeps from the last value) on the true model gives
  SVI's values and Q trees.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.errors import InvalidModelError, InvalidSettingsError, InvalidStateError
from fest.learning.iti import (
    ITITree,
    ModelLearner,
    chi_square,
    chi_square_pvalue,
    log_chi_square_pvalue,
)
from fest.learning.spiti import bellman_sweeps
from fest.models.dp import value_iteration
from fest.models.factored import Variable
from fest.models.sdp import regress, structured_value_iteration
from tests.helpers.models import learn_model

tables = st.integers(2, 6).flatmap(lambda r: st.integers(2, 6).flatmap(
    lambda c: st.lists(st.lists(st.integers(1, 40), min_size=c, max_size=c),
                       min_size=r, max_size=r)))


@settings(max_examples=200, deadline=None)
@given(tables)
def test_chi_square_equals_scipy(table):
    stat, dof = chi_square(table)
    ref = scipy.stats.chi2_contingency(np.array(table), correction=False)
    assert stat == pytest.approx(ref.statistic, rel=1e-10, abs=1e-12)
    assert dof == ref.dof
    assert chi_square_pvalue(stat, dof) == pytest.approx(ref.pvalue, rel=1e-9, abs=1e-300)


@settings(max_examples=100, deadline=None)
@given(tables, st.integers(0, 5), st.integers(0, 5))
def test_empty_rows_and_columns_are_dropped(table, row, col):
    t = np.array(table)
    padded = np.insert(np.insert(t, min(row, t.shape[0]), 0, axis=0),
                       min(col, t.shape[1]), 0, axis=1)
    assert chi_square(padded) == pytest.approx(chi_square(t))


@pytest.mark.parametrize("dof", [1, 2, 3, 7, 24, 96, 500])
def test_log_pvalue_equals_scipy_logsf(dof):
    for x in [1e-6, 0.3, dof - 1.0, dof + 0.5, 2.0 * dof + 10, 300.0, 1400.0]:
        if x <= 0:
            continue
        ref = scipy.stats.chi2.logsf(x, dof)
        assert log_chi_square_pvalue(x, dof) == pytest.approx(ref, rel=1e-9, abs=1e-12)


def test_degenerate_tables_and_bad_input():
    assert chi_square([[4, 0], [7, 0]]) == (0.0, 0)
    assert chi_square([[4, 3]]) == (0.0, 0)
    assert log_chi_square_pvalue(0.0, 3) == 0.0
    with pytest.raises(InvalidModelError, match="2-d"):
        chi_square([1, 2, 3])
    with pytest.raises(InvalidModelError, match="non-negative"):
        chi_square([[1, -1], [2, 2]])
    with pytest.raises(InvalidModelError, match="degrees of freedom"):
        log_chi_square_pvalue(3.0, 0)
    with pytest.raises(InvalidModelError, match="statistic"):
        log_chi_square_pvalue(-1.0, 2)
    xs = [Variable("a", (0, 1))]
    with pytest.raises(InvalidSettingsError, match="significance"):
        ITITree(xs, 2, significance=1.0)
    with pytest.raises(InvalidSettingsError, match="min_samples"):
        ITITree(xs, 2, min_samples=1)
    tree = ITITree(xs, 2)
    with pytest.raises(InvalidStateError, match="value index"):
        tree.add((2,), 0)
    with pytest.raises(InvalidStateError, match="class"):
        tree.add((1,), 2)
    model = ModelLearner(xs, ["go"])
    with pytest.raises(InvalidModelError, match="action"):
        model.update((0,), 1, 0.0, (0,), False)
    with pytest.raises(InvalidModelError, match="finite"):
        model.update((0,), 0, float("nan"), (0,), False)


def _leaf_paths(tree):
    """Every leaf's path ((variable index, value index), ...) and counts, from the public tree."""
    out = []
    converted = tree.to_tree(lambda counts, fixed: fest.models.Tree.leaf(
        (tuple(sorted(fixed.items())), tuple(counts.tolist()))))
    for _, (path, counts) in converted.leaves():
        out.append((path, counts))
    return out


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(50, 400))
def test_leaf_counts_equal_the_empirical_ones(seed, n):
    rng = np.random.default_rng(seed)
    xs = [Variable(f"x{i}", tuple(range(k))) for i, k in enumerate((2, 3, 4))]
    tree = ITITree(xs, 3, min_samples=5)
    samples = []
    for _ in range(n):
        s = tuple(int(rng.integers(len(x))) for x in xs)
        y = (s[0] + s[1]) % 3 if rng.random() < 0.8 else int(rng.integers(3))
        tree.add(s, y)
        samples.append((s, y))
    for path, counts in _leaf_paths(tree):
        want = np.zeros(3)
        for s, y in samples:
            if all(s[j] == k for j, k in path):
                want[y] += 1
        assert list(counts) == want.tolist()
    assert sum(len(found) for _, found in tree.leaf_samples()) == n
    for j in range(len(xs)):  # the tables of a variable's values against the class
        for (path, table), (same, found) in zip(tree.leaf_tables(j), tree.leaf_samples(),
                                                strict=True):
            assert path == same
            want = np.zeros((len(xs[j]), 3))
            for s, y in found:
                want[s[j], y] += 1
            assert table.tolist() == want.tolist()


def _predictions(model, a):
    """What the model predicts after action ``a``: its trees (Trees compare by structure)."""
    return ([model.cpt_tree(a, i) for i in range(len(model.variables))],
            model.reward_tree(a), model.terminal_tree())


@pytest.mark.parametrize("domain", ["coffee", "taxi-loc"])
def test_an_update_reports_every_change_of_the_predicted_model(domain):
    """update() False: the trees of the action are the same trees as before (so is the
    terminal tree, and the other actions' trees are not touched); over a random walk both
    answers occur, and on a deterministic domain most updates change nothing once learned."""
    env = fest.make(domain)
    model = ModelLearner(env.variables, env.actions)
    rng = np.random.default_rng(0)
    states = [s for s in env.valid_states() if not env.is_terminal(s)]
    answers = []
    for _ in range(1500):
        s = states[rng.integers(len(states))]
        a = int(rng.integers(len(env.actions)))
        s2 = env.fmdp.sample(s, a, rng)
        before = _predictions(model, a)
        changed = model.update(s, a, env.fmdp.reward(s, a, s2), s2, env.is_terminal(s2))
        if not changed:
            assert _predictions(model, a) == before
        answers.append(changed)
    assert any(answers) and not all(answers)
    if domain == "taxi-loc":
        assert sum(answers[-300:]) < 60  # about 15 in 300: the model is learned


def test_cpt_leaves_are_frequencies_and_unseen_leaves_persist():
    xs = [Variable("a", (0, 1)), Variable("b", ("x", "y", "z"))]
    model = ModelLearner(xs, ["go"], min_samples=4)
    fresh = model.cpt_tree(0, 1)
    assert [fresh.evaluate((0, k), xs) for k in range(3)] == [{"x": 1.0}, {"y": 1.0},
                                                             {"z": 1.0}]
    data = [((0, 0), (0, 1)), ((0, 0), (0, 2)), ((0, 1), (0, 1)), ((1, 2), (1, 1))] * 5
    for s, s2 in data:
        model.update(s, 0, 1.0 if s[0] else 0.0, s2, False)
    cpt = model.cpt_tree(0, 1)
    for s in itertools.product(range(2), range(3)):
        counts = model.cpts[0][1].counts(s)
        dist = cpt.evaluate(s, xs)
        if counts.sum():
            assert dist == {xs[1].values[k]: n / counts.sum() for k, n in enumerate(counts) if n}
        else:
            assert dist == {xs[1].values[s[1]]: 1.0}
    assert sum(model.reward_tree(0).evaluate(s, xs) for s in [(0, 0), (1, 2)]) == 1.0


def test_restructuring_drops_a_test_that_stops_paying():
    # early samples: the class follows b (and a, which copies b); later a alone decides
    xs = [Variable("a", (0, 1)), Variable("b", (0, 1))]
    tree = ITITree(xs, 2, min_samples=5)
    for k in range(40):
        tree.add((k % 2, k % 2), k % 2)
    rng = np.random.default_rng(3)
    for _ in range(2000):
        s = (int(rng.integers(2)), int(rng.integers(2)))
        tree.add(s, s[0])
    assert tree.tested() == (0,)


def _aliases(env):
    """Classes of variables that are functions of one another on the sampled states."""
    states = [s for s in env.valid_states() if not env.is_terminal(s)]
    n = len(env.variables)
    constant = {i for i in range(n) if len({s[i] for s in states}) == 1}
    cls = {}
    for i in range(n):
        cls[i] = i
        for j in range(i):
            if j in constant or i in constant:
                continue
            pairs = {(s[i], s[j]) for s in states}
            if len(pairs) == len({p[0] for p in pairs}) == len({p[1] for p in pairs}):
                cls[i] = cls[j]
    return constant, cls


@pytest.mark.slow
@pytest.mark.parametrize(("domain", "tolerance"), [("coffee", 0.03), ("taxi", 1e-6)])
def test_learned_trees_test_the_true_parents_and_plan_to_the_flat_values(domain, tolerance):
    env = fest.make(domain)
    model, states = learn_model(env, 20_000, seed=0)
    constant, cls = _aliases(env)
    names = [v.name for v in env.variables]

    def classes(parents):
        return {cls[names.index(p)] for p in parents} - {cls[i] for i in constant}

    for a, action in enumerate(env.actions):
        for i, var in enumerate(env.variables):
            true = env.fmdp.dbns[a].parents(var.name)
            assert classes(model.parents(a, i)) == classes(true), (action, var.name)
        true_reward = regress(env.fmdp.rewards[a], env.fmdp, a)
        learned = model.reward_tree(a)
        for s in states:
            assert learned.evaluate(s, env.variables) == pytest.approx(
                true_reward.evaluate(s, env.variables), abs=0.05)
    solution = structured_value_iteration(model.fmdp(env.fmdp.gamma))
    flat = value_iteration(env.to_mdp())
    for s in states:
        assert solution.value.evaluate(s, env.variables) == pytest.approx(
            flat.values[env.state_index(s)], abs=tolerance)


@pytest.mark.parametrize("domain", ["coffee", "taxi-loc"])
def test_incremental_svi_on_the_true_model_gives_svis_values(domain):
    env = fest.make(domain)
    full = structured_value_iteration(env.fmdp)
    value = None
    for _ in range(full.iterations // 10 + 2):  # planning phases of 10 sweeps each
        value, q, _, _ = bellman_sweeps(env.fmdp, value, 10)
    for s in env.valid_states():
        assert value.evaluate(s, env.variables) == pytest.approx(
            full.value.evaluate(s, env.variables), abs=1e-7)
        for a in env.actions:
            assert q[a].evaluate(s, env.variables) == pytest.approx(
                full.q[a].evaluate(s, env.variables), abs=1e-7)


def test_the_learned_model_is_rebuilt_only_when_an_update_changed_it():
    """fmdp() is the same object after updates that changed nothing, a new one (with the new
    prediction) after one that did, and after a change of gamma."""
    model = ModelLearner([Variable("a", (0, 1))], ["stay"])
    model.update((0,), 0, 0.0, (0,), False)
    first = model.fmdp(0.9)
    assert model.update((0,), 0, 0.0, (0,), False) == 0
    assert model.fmdp(0.9) is first
    assert model.fmdp(0.5) is not first
    again = model.fmdp(0.9)
    assert model.update((0,), 0, 0.0, (1,), False) > 0
    changed = model.fmdp(0.9)
    assert changed is not again
    assert changed.transition((0,), 0) == [((0,), 2 / 3), ((1,), 1 / 3)]
