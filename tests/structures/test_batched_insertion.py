"""Probable histories handed over as one batch against histories built afresh.

``update_tree`` hands an episode's probable histories to the structure as a batch
(``probable_paths``, ``structure.add_probable``): EST and Factored-EST then read each
position's state check, difference set and return computed once per episode. The reference
adds copies of the same histories built by ``History(...)`` (everything recomputed per
history). After every episode both structures must be bit-identical: paths, continuations,
psi, xi, R (compared with ``==``), sizes. A history, however it was made and whatever was
edited in it, gives the structure an equal copy gives. The size counters are checked against
a recount after random operation sequences.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.errors import InvalidHistoryError, InvalidSettingsError
from fest.learning.agents import SequenceLearner
from fest.learning.methods import make_learner, make_structure
from fest.settings import READINGS, Settings
from fest.structures.decay import DECAY_MODES
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import (
    History,
    history_diff,
    probable_histories,
    probable_paths,
)
from tests.helpers.strategies import random_walks, tree_settings

N_VARS, N_VALUES, N_ACTIONS = 3, 3, 3


def episodes():
    return random_walks(steps=(0, 12), rewards=(0.0, 1.0, -1.0, 5.0, 0.3))


SETTINGS = tree_settings()
KINDS = [("est", None), ("fest", "thesis"), ("fest", "exact")]


def build(kind: str, mode: str | None, s: Settings, decay: str):
    if kind == "est":
        return ExtendedSequenceTree(s, decay_mode=decay)
    return FactoredEST(s, mode=mode, decay_mode=decay, n_variables=N_VARS)


def fresh(h: History) -> History:
    """The same history, built and checked anew (no episode to share work with)."""
    return History(list(h.states), list(h.actions), list(h.rewards))


def picture(structure) -> dict:
    """Everything stored, exactly (floats compared with ==)."""
    if isinstance(structure, ExtendedSequenceTree):
        stored = structure.paths()
    else:
        G = structure.to_networkx()
        stored = {"nodes": sorted(((str(n), sorted(d.items(), key=str))
                                   for n, d in G.nodes(data=True)), key=str),
                  "edges": sorted((str(u), str(v), sorted(d.items(), key=str))
                                  for u, v, d in G.edges(data=True)),
                  "continuations": [(c.states, c.actions, c.R, c.xi)
                                    for c in structure.continuations()]}
    return {"stored": stored, "size": structure.size(), "detail": structure.size(detail=True)}


def test_probable_paths_are_the_probable_histories():
    h = History([(0,), (1,), (0,), (2,), (1,), (3,)], [0, 1, 2, 0, 1],
                [-1.0, 2.0, -1.0, 0.5, 3.0])
    probable = probable_paths(h, 0.9)
    made = probable_histories(h, 0.9)
    assert made == probable.histories()
    for k, p in enumerate(made):
        # returns at the positions are the history's own, bit for bit
        assert [probable.returns[i] for i in probable.paths[k]] + [0.0] == p.returns(0.9)
        assert [probable.diffs()[i] for i in probable.paths[k]] == \
            [d for _, d, _ in history_diff(p).steps]


@pytest.mark.parametrize("decay", DECAY_MODES)
@pytest.mark.parametrize(("kind", "mode"), KINDS)
@settings(max_examples=25, deadline=None)
@given(s=SETTINGS, eps=st.lists(episodes(), min_size=1, max_size=8))
def test_shared_insertion_is_bit_identical_to_one_by_one(kind, mode, decay, s, eps):
    shared, reference = build(kind, mode, s, decay), build(kind, mode, s, decay)
    for k, episode in enumerate(eps):
        added = update_tree(shared, episode, s)
        for h in added:
            reference.add_history(fresh(h))
            if s.decay_every == "history":
                reference.update()
        if s.decay_every == "episode":
            reference.update()
        assert picture(shared) == picture(reference), f"after episode {k}"


@pytest.mark.parametrize(("kind", "mode"), KINDS)
@settings(max_examples=25, deadline=None)
@given(s=SETTINGS, episode=episodes(), data=st.data())
def test_any_history_gives_what_an_equal_copy_gives(kind, mode, s, episode, data):
    """Probable histories edited after they were made, and the batch after its episode was."""
    made = probable_histories(episode, s.gamma)
    edited, copies = build(kind, mode, s, "eager"), build(kind, mode, s, "eager")
    for h in made:
        if len(h) and data.draw(st.booleans()):
            h.actions[0] = (h.actions[0] + 1) % N_ACTIONS
            h.rewards[-1] += 1.0
        edited.add_history(h)
        copies.add_history(fresh(h))
    assert picture(edited) == picture(copies)
    batch = probable_paths(episode, s.gamma)
    originals = [fresh(h) for h in batch.histories()]
    if len(episode):
        episode.actions[0] = (episode.actions[0] + 1) % N_ACTIONS  # after the batch was made
    batched, one_by_one = build(kind, mode, s, "eager"), build(kind, mode, s, "eager")
    for k, h in enumerate(originals):
        batched.add_probable(batch, k)
        one_by_one.add_history(h)
    assert picture(batched) == picture(one_by_one)


@pytest.mark.parametrize(("kind", "mode"), KINDS)
def test_a_batch_is_refused_with_another_gamma_or_a_bad_index(kind, mode):
    s = Settings()
    structure = build(kind, mode, s, "eager")
    batch = probable_paths(History([(0, 0, 0), (1, 0, 0)], [0], [1.0]), s.gamma)
    with pytest.raises(InvalidSettingsError, match="gamma"):
        structure.add_probable(probable_paths(batch.episode, s.gamma / 2), 0)
    for k in (1, -1, 0.0):
        with pytest.raises(InvalidHistoryError, match="index"):
            structure.add_probable(batch, k)
    with pytest.raises(InvalidHistoryError, match="ProbableHistories"):
        structure.add_probable(batch.history(0), 0)
    assert structure.size() == 0


@pytest.mark.parametrize("decay", DECAY_MODES)
@pytest.mark.parametrize(("kind", "mode"), KINDS)
@settings(max_examples=25, deadline=None)
@given(s=SETTINGS, ops=st.lists(st.one_of(episodes(), st.integers(1, 5)), max_size=14))
def test_size_counter_equals_a_recount(kind, mode, decay, s, ops):
    """An episode: UPDATE-TREE; an int n: n updates alone; an episode's first probable
    history is also added on its own (add_history of a fresh copy)."""
    structure = build(kind, mode, s, decay)
    for op in ops:
        if isinstance(op, int):
            for _ in range(op):
                structure.update()
        else:
            added = update_tree(structure, op, s)
            if added:
                structure.add_history(fresh(added[0]))
        assert structure.size() == sum(structure.size(detail=True).values())


@pytest.mark.parametrize("method", ["est", "fest", "fest-exact"])
def test_lazy_learner_runs_like_the_eager_reference(method):
    """The learners' default (lazy) against eager: same episodes, same structure."""
    s = READINGS["working"]
    runs = {}
    for decay in DECAY_MODES:
        env = fest.make("room")
        learner = make_learner(method, env, s, np.random.default_rng(4))
        learner.structure = fest.learning.methods.make_structure(method, s, env, decay_mode=decay)
        assert learner.structure.decay_mode == decay
        results = [learner.run_episode(seed=2 if e == 0 else None) for e in range(6)]
        runs[decay] = ([(r.steps, r.reward, r.tree_size, r.active_steps) for r in results],
                       learner.structure)
    assert runs["eager"][0] == runs["lazy"][0]
    eager, lazy = runs["eager"][1], runs["lazy"][1]
    assert eager.size(detail=True) == lazy.size(detail=True)
    if method == "est":
        paths_eager, paths_lazy = eager.paths(), lazy.paths()
        assert paths_eager.keys() == paths_lazy.keys()
        for path, (psi, cont) in paths_eager.items():
            assert psi == pytest.approx(paths_lazy[path][0], rel=1e-12)
            assert cont.keys() == paths_lazy[path][1].keys()
    else:
        assert [(c.states, c.actions, c.R) for c in eager.continuations()] == \
            [(c.states, c.actions, c.R) for c in lazy.continuations()]


@pytest.mark.parametrize("decay", DECAY_MODES)
@pytest.mark.parametrize("method", ["est", "fest"])
def test_memory_bytes_are_the_bytes_of_the_detail(method, decay):
    env, s = fest.make("room"), READINGS["working"]
    learner = SequenceLearner(env, s, np.random.default_rng(0),
                              structure=make_structure(method, s, env, decay_mode=decay))
    for e in range(3):
        learner.run_episode(seed=0 if e == 0 else None)
    structure = learner.structure
    assert structure.size() > 0
    assert structure.memory_bytes() == structure.size(detail=True, memory=True)["bytes"]


def test_memory_detail_adds_deep_bytes():
    est = ExtendedSequenceTree(Settings())
    est.add_history(History([(0, 0), (1, 0), (1, 1)], [0, 1], [0.0, 1.0]))
    detail = est.size(detail=True, memory=True)
    assert detail.pop("bytes") > 0 and detail == est.size(detail=True)
