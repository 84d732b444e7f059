"""The Factored-EST exercise checks (notebooks 05-07): a right answer passes, a wrong one
fails with the hint for that mistake. References are worked by hand here."""


import fest
from fest.settings import Settings
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History, history_diff
from fest.teaching import exercises as ex

TAXI = fest.make("taxi").variables
# <B,B,4,1> pickup <G,T,4,1>
BEFORE, AFTER = (2, 2, 3, 0), (1, 4, 3, 0)


def test_state_diff():
    assert ex.check_state_diff(BEFORE, AFTER, [(0, 1), (1, 4)])
    assert ex.check_state_diff(BEFORE, AFTER, {"Pass": "T", "Dest": "G"}, TAXI)
    old = ex.check_state_diff(BEFORE, AFTER, [(0, 2), (1, 2)])
    assert not old and "old values" in old.hint
    extra = ex.check_state_diff(BEFORE, AFTER, [(0, 1), (1, 4), (2, 3)])
    assert not extra and "only the variables" in extra.hint
    assert not ex.check_state_diff(BEFORE, AFTER, "Dest")
    assert ex.check_state_diff(BEFORE, BEFORE, [])


def test_replayed_state():
    h = History([(0, 0), (1, 0), (1, 1), (1, 2)], [0, 1, 1], [0.0] * 3)
    fh = history_diff(h)
    assert ex.check_replayed_state(fh, 2, (1, 1))
    off = ex.check_replayed_state(fh, 2, (1, 2))
    assert not off and "off by one" in off.hint
    assert not ex.check_replayed_state(fh, 2, (0, 1))
    assert not ex.check_replayed_state(fh, 2, 7)


def test_factored_count():
    # 3 variables, changes 1 + 2 + 0 + 1 = 4: factored 3 + 2 * 4 = 11, flat 5 states * 3 = 15
    h = History([(0, 0, 0), (1, 0, 0), (1, 1, 1), (1, 1, 1), (2, 1, 1)], [0] * 4, [0.0] * 4)
    assert ex.check_factored_count(h, 11)
    flat = ex.check_factored_count(h, 15)
    assert not flat and "flat" in flat.hint
    half = ex.check_factored_count(h, 3 + 4)
    assert not half and "two things" in half.hint
    assert not ex.check_factored_count(h, 11.0)


def test_tree_edges():
    # <0,1,2> <0,1,3> <1,1,2>: 3 + 1 + 3 = 7 edges
    states = [(0, 1, 2), (0, 1, 3), (1, 1, 2)]
    assert ex.check_tree_edges(states, 7)
    flat = ex.check_tree_edges(states, 9)
    assert not flat and "shared prefix" in flat.hint
    assert not ex.check_tree_edges(states, 6)


def test_fest_size():
    # east {x:4} south {y:3}: 2 edges (6) + tree 4 edges (8) + leaf 2 + graph node 2 + entry 3
    h = History([(2, 2, 2, 3), (2, 2, 3, 3), (2, 2, 3, 2)], [2, 1], [-1.0, -1.0])
    assert ex.check_fest_size(h, 21)
    est = ex.check_fest_size(h, 6 + 2 * (4 + 2))  # EST: 2 edges, 2 tuples of 4 + 2
    assert not est and "EST size" in est.hint
    assert not ex.check_fest_size(h, 20)


def test_conflation_share():
    # Stochastic pair from (0,0): x -> 1, y -> 1 in one, x -> 2, y -> 2 in the other: the two
    # depth-3 entries each answer for two paths, the two depth-2 entries for one: 2 of 4
    f = FactoredEST(Settings())
    f.add_history(History([(0, 0), (1, 0), (1, 1), (0, 0)], [0, 0, 0], [0.0] * 3))
    f.add_history(History([(0, 0), (2, 0), (2, 2), (0, 0)], [0, 0, 0], [0.0] * 3))
    assert ex.check_conflation_share(f, 0.5)
    pct = ex.check_conflation_share(f, 50)
    assert not pct and "percentage" in pct.hint
    assert not ex.check_conflation_share(f, 0.25)
    assert not ex.check_conflation_share(f, "half")
