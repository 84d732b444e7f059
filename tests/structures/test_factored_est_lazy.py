"""Lazy decay (fest.structures.decay, FactoredEST(decay_mode="lazy")) against the eager reference.

docs/internals.md#decay: a lazy implementation "must give the same structure and the same
numbers as the eager one, and a test must show that". Random add/update sequences are replayed
on both and compared after every operation: the structure as a networkx graph with all its
values (psi, xi, R to 1e-12 relative, entry links by name), sizes, every stored continuation,
the actions_at answer of every state and the cursor's steps along every continuation.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.errors import InvalidModelError, InvalidSettingsError
from fest.learning.methods import make_learner
from fest.settings import READINGS, Settings
from fest.structures.decay import DecayedValue, LazyDecay, RawSlots, Saved, restore, saved
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History
from tests.helpers.replay import apply, steps_of
from tests.helpers.strategies import random_walks, tree_settings

N_VARS, N_VALUES, N_ACTIONS = 3, 3, 3
ALL_STATES = [(a, b, c) for a in range(N_VALUES) for b in range(N_VALUES)
              for c in range(N_VALUES)]
REL = 1e-12


# -- LazyDecay against a brute-force eager clock -----------------------------------------

@settings(max_examples=60, deadline=None)
@given(decay=st.sampled_from([0.5, 0.9, 0.95, 0.99, 1.0]),
       threshold=st.sampled_from([0.0, 0.01, 0.3, 1.0, 2.5]),
       ops=st.lists(st.one_of(st.none(), st.tuples(st.integers(0, 4), st.floats(0.0, 5.0))),
                    max_size=60))
def test_lazy_decay_matches_multiplying_every_value_at_every_update(decay, threshold, ops):
    """ops: None = one update; (key, x) = key's value becomes its current value + x."""
    clock, stamps = LazyDecay(decay, threshold), {}
    eager: dict[int, float] = {}
    for op in ops:
        if op is None:
            for key in list(eager):
                eager[key] *= decay
            gone = sorted(k for k, v in eager.items() if v < threshold)
            for key in gone:
                del eager[key], stamps[key]
            assert sorted(clock.advance()) == gone
        else:
            key, x = op
            value = (clock.read(*stamps[key]) if key in stamps else 0.0) + x
            eager[key] = (eager.get(key, 0.0)) + x
            stamps[key] = (value, clock.touch(key, value))
        for key, (value, stamp) in stamps.items():
            assert math.isclose(clock.read(value, stamp), eager[key], rel_tol=REL, abs_tol=0)
    assert len(clock._heap) <= len(clock) + len(clock) // 4 + 65  # stale ones compacted away


def test_a_forgotten_key_is_not_kept_alive_by_the_clock():
    """A removed item (and what it references) is garbage once its structure forgets it."""
    class Key:
        pass

    clock = LazyDecay(0.9, 0.01)
    keys = [Key() for _ in range(10)]
    for key in keys:
        clock.touch(key, 5.0)
    refs = [weakref.ref(key) for key in keys[:5]]
    for key in keys[:5]:
        clock.forget(key)
    del key, keys[:5]
    assert all(ref() is None for ref in refs)
    assert len(clock) == 5 and clock.advance() == []


def test_a_value_written_once_reads_exactly_as_repeated_multiplication():
    clock, value = LazyDecay(0.99, 0.0), 1.0
    stamp = clock.touch("k", 1.0)
    for _ in range(500):
        clock.advance()
        value *= 0.99
    assert clock.read(1.0, stamp) == value


def test_expiry_is_the_first_update_below_the_threshold():
    clock = LazyDecay(0.95, 0.01)  # 0.95**89 = 0.0104, 0.95**90 = 0.0099 (Exercise 07.1)
    assert clock.expiry(1.0, 0) == 90
    assert clock.expiry(1.0, 7) == 97
    assert LazyDecay(0.95, 0.0).expiry(1.0, 0) is None
    assert LazyDecay(1.0, 0.5).expiry(1.0, 0) is None
    assert LazyDecay(1.0, 0.5).expiry(0.25, 2) == 3  # written below: pruned at the next one
    assert LazyDecay(0.5, 2.0).expiry(1.0, 3) == 4  # below at the first update


@pytest.mark.parametrize("decay, threshold", [(0.0, 0.1), (1.5, 0.1), (0.5, -1.0),
                                              (0.5, float("nan")), (True, 0.1)])
def test_lazy_decay_rejects_bad_parameters(decay, threshold):
    with pytest.raises(InvalidSettingsError, match=r"decay|threshold"):
        LazyDecay(decay, threshold)


def test_decayed_value_descriptor_reads_through_the_clock():
    class Item:
        __slots__ = ("_clock", "_stamp", "_value")
        xi = DecayedValue()

        def __init__(self, clock):
            self._clock = clock
            self.xi = 2.0

    clock = LazyDecay(0.5, 0.3)
    item = Item(clock)
    assert Item.xi.name == "xi"
    clock.advance()
    assert item.xi == 1.0
    item.xi += 1.0  # written at update 1: 2.0, expires when 2 * 0.5**k < 0.3, k = 3
    assert clock.advance() == [] and clock.advance() == []
    assert clock.advance() == [item]


def test_a_restored_value_reads_and_expires_as_the_saved_one():
    class Item(RawSlots):
        __slots__ = ("_clock", "_stamp", "_value")
        xi = DecayedValue()

        def __init__(self, clock):
            self._clock = clock
            self.xi = 1.0

    original = LazyDecay(0.5, 0.3)
    original.advance()
    item = Item(original)  # written at update 1; 0.25 < 0.3 after two more updates
    original.advance()
    copy_clock = LazyDecay(0.5, 0.3)
    copy_clock.restore(original.now)
    copy = Item(copy_clock)
    restore(copy, "xi", saved(item, "xi"))
    assert saved(copy, "xi") == saved(item, "xi") == Saved(1.0, 1) and copy.xi == item.xi
    with pytest.raises(InvalidModelError, match="holds no value"):
        copy_clock.restore(0)
    assert (original.advance(), copy_clock.advance()) == ([item], [copy])
    with pytest.raises(InvalidModelError, match="stamp 4"):
        copy_clock.rewrite("k", 1.0, 4)  # after now
    with pytest.raises(InvalidModelError, match="pruned by update 2"):
        copy_clock.rewrite("k", 1.0, 0)  # would be gone by now
    with pytest.raises(InvalidModelError, match="needs a stamp"):
        restore(copy, "xi", Saved(1.0))


# -- FactoredEST(decay_mode="lazy") against decay_mode="eager" -------------------------------------

def test_unknown_decay_is_rejected():
    with pytest.raises(InvalidSettingsError, match="'sometimes'"):
        FactoredEST(Settings(), decay_mode="sometimes")


def _close(a, b, where="") -> None:
    """Equal nested values, floats to REL (relative)."""
    if isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=REL, abs_tol=0), f"{where}: {a!r} != {b!r}"
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), f"{where}: {a!r} != {b!r}"
        for k in a:
            _close(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), f"{where}: {a!r} != {b!r}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _picture(f: FactoredEST, states: list) -> dict:
    """Everything observable about a structure, as plain nested values."""
    G = f.to_networkx()
    conts = [(c.states, c.actions, c.R, c.xi) for c in f.continuations()]
    cursor_steps = []
    for states, actions, _, _ in conts:
        cursor = f.activate(states[0], actions[0])
        cursor_steps.append([cursor.next_action(s) for s in (*states[1:], states[0])])
    return {"nodes": {str(n): dict(d) for n, d in sorted(G.nodes(data=True), key=str)},
            "edges": {str((u, v)): dict(d) for u, v, d in sorted(G.edges(data=True), key=str)},
            "size": f.size(detail=True),
            "continuations": conts,
            "actions_at": [f.actions_at(s) for s in states],
            "cursor": cursor_steps}


def _same(eager: FactoredEST, lazy: FactoredEST, where: str, states=ALL_STATES) -> None:
    _close(_picture(eager, states), _picture(lazy, states), where)


def episodes():
    """A random walk: each step changes a random subset of the variables (or none)."""
    return random_walks(N_VARS, N_VALUES, N_ACTIONS)


SETTINGS = tree_settings()
OPS = st.lists(st.one_of(episodes(), st.integers(1, 4)), min_size=1, max_size=14)


@pytest.mark.parametrize("decay_every", ["episode", "history"])
@pytest.mark.parametrize("mode", ["thesis", "exact"])
@settings(max_examples=20, deadline=None)
@given(base=SETTINGS, ops=OPS)
def test_lazy_equals_eager_after_every_operation(mode, decay_every, base, ops):
    """An episode is UPDATE-TREE (Alg. 5) written out; an int n is n more updates."""
    s = base.replace(decay_every=decay_every)
    eager, lazy = FactoredEST(s, mode=mode), FactoredEST(s, mode=mode, decay_mode="lazy")
    for k, op in enumerate(ops):
        for j, step in enumerate(steps_of(op, s)):
            for f in (eager, lazy):
                apply(f, step)
            _same(eager, lazy, f"op {k} step {j} ({step[0]})")


def test_lazy_equals_eager_on_a_learner_run():
    """The histories of a real run (room, working reading), fed to both, stay identical."""
    s = READINGS["working"].replace(xi_decay=0.9, psi_decay=0.8)
    env = fest.make("room")
    learner = make_learner("fest", env, s, np.random.default_rng(3))
    lazy = FactoredEST(s, variables=env.variables, decay_mode="lazy")
    episodes_seen = []
    original = learner.structure.add_probable

    def mirrored(batch, k):  # the learner's structure is eager: replay every history on lazy
        original(batch, k)
        episodes_seen.append(batch.history(k))

    learner.structure.add_probable = mirrored
    for e in range(6):
        learner.run_episode(seed=5 if e == 0 else None)
        for h in episodes_seen:
            lazy.add_history(h)
            lazy.update()  # decay_every="history"
        episodes_seen.clear()
        assert lazy.size(detail=True) == learner.structure.size(detail=True)
    _same(learner.structure, lazy, "room run", env.valid_states())


@pytest.mark.parametrize("mode", ["thesis", "exact"])
def test_an_entry_above_its_leaf_goes_with_the_leaf(mode):
    """Alg. 15's LS: an entry whose link is deleted goes, whatever its own xi (Alg. 10 6-8).

    Real histories never make an entry's xi exceed its link's (it is visited only with
    it), so the entries are given a large xi by hand, on both structures.
    """
    s = Settings(xi_decay=0.5, xi_threshold=0.3, psi_decay=0.99)
    h = History([(0, 0, 0), (1, 0, 0), (1, 1, 0), (1, 1, 1)], [0, 1, 2], [0.0, 0.0, 1.0])
    other = History([(2, 0, 0), (1, 0, 0), (1, 2, 0), (1, 2, 1)], [0, 1, 2], [0.0, 0.0, 1.0])
    eager, lazy = FactoredEST(s, mode=mode), FactoredEST(s, mode=mode, decay_mode="lazy")
    for f in (eager, lazy):
        f.add_history(h)
        f.add_history(other)
        for c in f.continuations():  # every entry, and the leaf of the other history
            if len(c.states) > 1 or c.states[0] == (2, 0, 0):
                c.stored.xi = 100.0
    for k in range(3):  # the leaf of h (xi 1) is deleted at the second update
        for f in (eager, lazy):
            f.update()
        _same(eager, lazy, f"update {k + 1}")
    assert [c.states[0] for c in lazy.continuations()] == [(2, 0, 0)] * 3


@pytest.mark.parametrize("mode", ["thesis", "exact"])
def test_a_deep_copy_of_a_lazy_structure_goes_on_like_the_original(mode):
    """Notebooks deepcopy structures; a copy must keep its own clocks and expiry queues."""
    import copy

    s = Settings(psi_decay=0.5, xi_decay=0.7, psi_threshold=0.3, xi_threshold=0.3)
    first = History([(0, 0, 0), (1, 0, 0), (1, 2, 0)], [0, 1], [0.0, 1.0])
    second = History([(0, 0, 0), (0, 1, 0), (0, 1, 1)], [2, 0], [1.0, 5.0])
    lazy = FactoredEST(s, mode=mode, decay_mode="lazy")
    lazy.add_history(first)
    lazy.update()
    twin = copy.deepcopy(lazy)
    for f in (lazy, twin):
        f.add_history(second)
        f.update()
        f.update()
    _same(lazy, twin, "after the copy")
