"""Packed structures answer what the live ones answer, exactly.

The reference is the live structure itself: after learner episodes on every domain (and
after random UPDATE-TREE sequences drawn by hypothesis) its packed copy must give the same
``actions_at`` for every state of the domain, the same cursor walks (``activate``, then
``next_action`` along the recorded episodes and along random states), the same stored values
(floats compared with ``==``), and a learner acting from the copy must run the same episode.
The byte count is checked against the arrays, the errors against the live ones.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.errors import InvalidActionError, InvalidStateError
from fest.learning.agents import SequenceLearner
from fest.learning.methods import make_learner, make_structure
from fest.settings import READINGS
from fest.structures.decay import DECAY_MODES
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History
from fest.structures.packed import HEADER_BYTES, PackedEST, PackedFactoredEST
from tests.helpers.strategies import EDGE_SETTINGS, random_walks, tree_settings

#: The domains EST and F-EST run on, with small options.
DOMAINS = {"example": {}, "coffee": {}, "taxi": {}, "room": {}, "taxi-loc": {},
           "distractors": {"base": "taxi", "k": 2}}
METHODS = ("est", "fest", "fest-exact", "fest-delta")
EPISODES = 6
SETTINGS = READINGS["working"].replace(max_steps=3000)


class _Recorder:
    """An environment proxy that keeps the History of every terminated episode."""

    def __init__(self, env):
        self.env, self.variables, self.actions = env, env.variables, env.actions
        self.episodes: list[History] = []

    def reset(self, seed=None, options=None):
        s, info = self.env.reset(seed=seed, options=options)
        self._h = ([s], [], [])
        return s, info

    def step(self, a):
        s, r, terminated, truncated, info = self.env.step(a)
        for column, value in zip(self._h, (s, a, r), strict=True):
            column.append(value)
        if terminated:
            self.episodes.append(History(*self._h))
        return s, r, terminated, truncated, info

    def is_terminal(self, s):
        return self.env.is_terminal(s)


@cache
def learned(domain: str, method: str, decay: str):
    """(env, structure, episodes) after EPISODES learner episodes (seeded)."""
    env = _Recorder(fest.make(domain, **DOMAINS[domain]))
    learner = make_learner(method, env, SETTINGS, np.random.default_rng(3))
    learner.structure = make_structure(method, SETTINGS, env, decay_mode=decay)
    for e in range(EPISODES):
        learner.run_episode(seed=5 if e == 0 else None)
    return env.env, learner.structure, env.episodes


def all_states(env):
    return itertools.product(*(range(len(v.values)) for v in env.variables))


def walk(structure, state, action, observed) -> list:
    """The cursor's answers after activating ``action`` in ``state``, along ``observed``."""
    cursor, answers = structure.activate(state, action), []
    for s in observed:
        answers.append(cursor.next_action(s))
        if answers[-1] is None:
            break
    return answers


def same_walks(live, packed, states) -> None:
    """Along ``states``: at every position, every usable root choice walks the rest alike."""
    for i, s in enumerate(states):
        choices = live.actions_at(s)
        assert packed.actions_at(s) == choices, s
        for action, _ in choices:
            assert walk(packed, s, action, states[i + 1:]) == \
                walk(live, s, action, states[i + 1:]), (s, action)


def psi_by_path(structure) -> dict:
    """Every action sequence of a live structure with the psi of its last edge."""
    out, stack = {}, [((), structure.root)]
    while stack:
        path, node = stack.pop()
        for action, edge in node.children.items():
            out[(*path, action)] = edge.psi
            stack.append(((*path, action), edge.child))
    return dict(sorted(out.items()))


#: At most this many continuations are looked up per structure (every k-th, all when fewer): a
#: packed lookup costs ~0.2 ms and the learned F-ESTs hold up to ~7,000 continuations.
LOOKUPS = 1000


def same_values(live, packed) -> None:
    assert packed.sequences() == psi_by_path(live)
    assert packed.size() == live.size()
    if isinstance(live, ExtendedSequenceTree):
        assert packed.paths() == live.paths()
        return
    continuations = list(live.continuations())
    for c in continuations[::max(1, -(-len(continuations) // LOOKUPS))]:
        assert packed.lookup(c.states, c.actions) == (c.R, c.xi)


@pytest.mark.parametrize("decay", DECAY_MODES)
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("domain", DOMAINS)
def test_packed_answers_as_the_learned_structure(domain, method, decay):
    env, live, episodes = learned(domain, method, decay)
    assert live.size() > 0
    packed = live.pack()
    assert isinstance(packed, PackedEST if method == "est" else PackedFactoredEST)
    states = list(all_states(env))
    for s in states:
        assert packed.actions_at(s) == live.actions_at(s), s
    assert any(live.actions_at(s) for s in states)
    for h in episodes:
        same_walks(live, packed, list(h.states))
    same_values(live, packed)


@pytest.mark.parametrize("method", METHODS)
def test_a_learner_acts_from_the_packed_copy_as_from_the_live_one(method):
    _, live, _ = learned("taxi", method, "lazy")
    packed = live.pack()
    results = []
    for structure in (live, packed):
        learner = SequenceLearner(fest.make("taxi"), SETTINGS, np.random.default_rng(8),
                                  structure=structure)
        results.append([(r.steps, r.reward, r.active_steps, r.tree_size) for r in
                        (learner.run_episode(seed=11 + e, learn=False) for e in range(3))])
    assert results[0] == results[1]
    assert sum(active for _, _, active, _ in results[0]) > 0


def test_packing_changes_nothing_in_the_live_structure():
    _, live, _ = learned("room", "fest", "lazy")
    before = (live.size(detail=True), [(c.states, c.actions, c.R, c.xi)
                                       for c in live.continuations()], live.clock)
    live.pack()
    assert before == (live.size(detail=True), [(c.states, c.actions, c.R, c.xi)
                                               for c in live.continuations()], live.clock)


@pytest.mark.parametrize("method", METHODS)
def test_nbytes_are_the_arrays_and_the_header(method):
    _, live, _ = learned("taxi", method, "eager")
    packed = live.pack()
    arrays = packed.arrays
    assert packed.nbytes == HEADER_BYTES + sum(a.nbytes for a in arrays.values())
    assert all(not a.flags.writeable for a in arrays.values())
    floats = {name for name, a in arrays.items() if a.dtype == np.float64}
    assert {"psi"} <= floats and all(a.dtype.itemsize <= 8 for a in arrays.values())
    with pytest.raises(ValueError):
        arrays["psi"][0] = 1.0


def _kinds():
    return [("est", None, None), ("fest", "thesis", "tree"), ("fest", "exact", "tree"),
            ("fest", "thesis", "delta"), ("fest", "exact", "delta")]


def build(kind, mode, starts, s, decay):
    if kind == "est":
        return ExtendedSequenceTree(s, decay_mode=decay)
    return FactoredEST(s, mode=mode, decay_mode=decay, n_variables=3, starts=starts)


@pytest.mark.parametrize("decay", DECAY_MODES)
@pytest.mark.parametrize(("kind", "mode", "starts"), _kinds())
@settings(max_examples=15, deadline=None)
@given(s=st.one_of(tree_settings(), EDGE_SETTINGS),
       eps=st.lists(random_walks(steps=(0, 10)), min_size=1, max_size=6),
       seed=st.integers(0, 2**16))
def test_packed_answers_as_random_histories_built_it(kind, mode, starts, decay, s, eps, seed):
    """Also with settings whose values land on a threshold or start below one (a psi
    threshold above 1: new edges stay, and are answered, until the next update)."""
    live = build(kind, mode, starts, s, decay)
    rng = np.random.default_rng(seed)
    states = list(itertools.product(range(3), repeat=3))
    for episode in eps:
        update_tree(live, episode, s)
        packed = live.pack()
        for state in states:
            assert packed.actions_at(state) == live.actions_at(state), state
        for h in eps:
            same_walks(live, packed, list(h.states))
        noise = [states[i] for i in rng.integers(len(states), size=8)]
        same_walks(live, packed, [episode.states[0], *noise])
        same_values(live, packed)


@pytest.mark.parametrize("method", METHODS)
def test_bad_states_and_actions_are_refused_as_by_the_live_structure(method):
    _, live, episodes = learned("taxi", method, "lazy")
    packed = live.pack()
    for wrong in [(0, 0), (0, 0, 0, 0, 0)]:
        with pytest.raises(InvalidStateError, match="values, expected 4"):
            packed.actions_at(wrong)
        with pytest.raises(InvalidStateError, match="values, expected 4"):
            packed.activate(wrong, 0)
    start = episodes[0].states[0]
    usable = {a for a, _ in live.actions_at(start)}
    unusable = next(a for a in range(len(fest.make("taxi").actions)) if a not in usable)
    for structure in (live, packed):
        with pytest.raises(InvalidActionError, match="usable there") as raised:
            structure.activate(start, unusable)
        message = str(raised.value)
        if structure is live:
            expected = message
    assert message == expected
    if method != "est":  # F-EST checks the values too
        for structure in (live, packed):
            with pytest.raises(InvalidStateError, match="of variable 1 is not an index"):
                structure.actions_at((0, 7, 0, 0))


@pytest.mark.parametrize("kind", ["est", "fest"])
def test_ties_go_to_the_lowest_action(kind):
    """Two sequences from (0,) through (1,), equal returns: actions 2 and 1 after 0."""
    s = READINGS["working"]
    live = ExtendedSequenceTree(s) if kind == "est" else FactoredEST(s, n_variables=1)
    for second in (2, 1):
        live.add_history(History([(0,), (1,), (2,)], [0, second], [0.0, 0.0]))
    packed = live.pack()
    for structure in (live, packed):
        assert structure.activate((0,), 0).next_action((1,)) == 1
    live.add_history(History([(0,), (1,)], [3], [0.0]))
    live.add_history(History([(0,), (1,)], [2], [0.0]))
    assert live.pack().actions_at((0,)) == live.actions_at((0,)) == [(0, 0.0), (2, 0.0),
                                                                        (3, 0.0)]


def test_an_empty_structure_packs_to_no_answers():
    for live in (ExtendedSequenceTree(READINGS["working"]),
                 FactoredEST(READINGS["working"], n_variables=2)):
        packed = live.pack()
        assert packed.actions_at((0, 1)) == [] and packed.sequences() == {}
        with pytest.raises(InvalidActionError):
            packed.activate((0, 1), 0)
