"""The fast paths of tree_ops give the nodes of the plain recursion, float for float.

- Forest.expectation (only the outcomes of positive probability are merged further, a
  certain outcome is its subtree, a kept value is a branch) is the plain merge of every
  child with the expectation.
- Computed tables shared between calls change no result, also when they are emptied on
  reaching their limit (a tiny limit) in the middle of a solve.
- Forest.compiled (a recording of the leaf computations, replayed for a tree of a shape
  seen before) returns the very node of the computation it replays, on random trees of one
  shape with random leaves, also when leaves become equal (then the shape changes).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fest.models import tree_ops
from fest.models.tree import Variable
from fest.models.tree_ops import LEAF_KEY, Forest, Node


def random_node(forest: Forest, rng: np.random.Generator, keys: list[int], leaf, depth: int,
                ) -> Node:
    """A random ordered tree testing ``keys`` (in order, some skipped)."""
    if depth == 0 or not keys or rng.random() < 0.2:
        return forest.leaf(leaf())
    k = int(rng.integers(len(keys)))
    key, rest = keys[k], keys[k + 1:]
    return forest.node(key, [random_node(forest, rng, rest, leaf, depth - 1)
                             for _ in range(forest.sizes[key])])


def distribution(rng: np.random.Generator, size: int) -> tuple[float, ...]:
    if rng.random() < 0.4:     # a certain outcome, as in most CPT leaves
        j, certain = int(rng.integers(size)), 1.0 if rng.random() < 0.7 else 1.0 - 1e-9
        return tuple(certain if k == j else 0.0 for k in range(size))   # or nearly
    p = rng.dirichlet(np.ones(size))
    p[rng.random(size) < 0.3] = 0.0           # impossible outcomes
    if not p.any():
        p[0] = 1.0
    return tuple(float(x) for x in p / p.sum())


def with_leaves(forest: Forest, root: Node, values: dict[Node, float]) -> Node:
    """``root`` with each leaf replaced by ``values[leaf]`` (rebuilt, so it may shrink)."""
    if root.key == LEAF_KEY:
        return forest.leaf(values[root])
    return forest.node(root.key, [with_leaves(forest, k, values) for k in root.kids])


def plain_expectation(forest: Forest, dist: Node, kids: list[Node]) -> Node:
    def expect(d, *values):
        total = 0.0
        for p, v in zip(d, values, strict=True):
            if p:
                total += p * v
        return total

    return forest.apply(expect, [dist, *kids])


def model(seed: int) -> tuple[Forest, np.random.Generator, list[Node], list[int]]:
    """A forest of 3-4 variables; one CPT per variable over the current state."""
    rng = np.random.default_rng(seed)
    variables = [Variable(f"x{i}", tuple(range(int(rng.integers(2, 4)))))
                 for i in range(int(rng.integers(3, 5)))]
    forest = Forest(variables)
    now = list(range(forest.n, 2 * forest.n))
    cpts = [random_node(forest, rng, now, lambda i=i: distribution(rng, forest.sizes[i]), 3)
            for i in range(forest.n)]
    return forest, rng, cpts, now


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_expectation_is_the_plain_merge_of_every_child(seed):
    forest, rng, cpts, now = model(seed)
    for i, cpt in enumerate(cpts):
        kids = [random_node(forest, rng, now, lambda: float(rng.integers(-5, 6)) / 7, 4)
                for _ in range(forest.sizes[i])]
        table: dict = {}
        fast = forest.expectation(cpt, kids, table)
        assert fast is plain_expectation(forest, cpt, kids)
        assert forest.expectation(cpt, kids, table) is fast        # from the table
        assert forest.expectation(cpt, kids) is fast                # without one
        # a variable that keeps its value, or takes that of another of as many values
        for k in range(forest.n):
            if forest.sizes[k] == forest.sizes[i]:
                kept = forest.kept(k)
                assert forest.expectation(kept, kids, table) is \
                    plain_expectation(forest, kept, kids)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_replayed_regress_is_the_node_of_the_regress(seed):
    forest, rng, cpts, now = model(seed)
    n = forest.n
    shared: dict = {}

    def backup(V: Node) -> Node:      # 0.5 + 0.9 * E[V(s')], as one sweep of SVI does
        future = forest.regress(forest.prime(V), cpts.__getitem__, shared)
        return forest.apply(lambda v: 0.5 + 0.9 * v, [future])

    def plain(V: Node) -> Node:
        memo: dict = {}

        def rec(nd: Node) -> Node:
            if nd.key >= n:
                return nd
            if nd not in memo:
                memo[nd] = plain_expectation(forest, cpts[nd.key], [rec(k) for k in nd.kids])
            return memo[nd]

        return forest.apply(lambda v: 0.5 + 0.9 * v, [rec(forest.prime(V))])

    sweep = forest.compiled(backup)
    shape = random_node(forest, rng, now, lambda: float(rng.normal()), 4)
    leaves = [nd for nd in forest.reachable(shape) if nd.key == LEAF_KEY]
    for k in range(8):
        values = {nd: float(rng.normal()) for nd in leaves}   # the same shape, other values
        if k in (5, 6):                                       # two equal leaves: another shape
            values[leaves[0]] = values[leaves[-1]] = 0.25
        V = with_leaves(forest, shape, values)
        assert sweep(V) is plain(V), k


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8))
def test_tables_emptied_when_full_change_no_node(seed, limit):
    forest, rng, cpts, now = model(seed)
    trees = [random_node(forest, rng, now, lambda: float(rng.integers(-5, 6)) / 7, 4)
             for _ in range(6)]
    plain = [forest.regress(forest.prime(V), cpts.__getitem__) for V in trees]
    sums = [forest.apply(lambda x, y: x + y, [x, y]) for x, y in itertools.pairwise(trees)]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(tree_ops, "TABLE_LIMIT", limit)
        expected: dict = {}
        added: dict = {}
        for _ in range(2):                       # the second pass reads the tables
            for V, want in zip(trees, plain, strict=True):
                assert forest.regress(forest.prime(V), cpts.__getitem__, expected) is want
            for (x, y), want in zip(itertools.pairwise(trees), sums, strict=True):
                assert forest.apply(lambda a, b: a + b, [x, y], cache=added) is want
