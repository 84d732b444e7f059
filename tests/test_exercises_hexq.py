"""The HEXQ exercise checks (notebook 08): a right answer passes, a wrong one fails with the
hint for that mistake. References are worked by hand here."""

from fest.domains.taxi import TaxiLocEnv
from fest.learning.hexq import Transition
from fest.models.factored import Variable
from fest.teaching import exercises as ex

XS = [Variable("a", (0, 1)), Variable("b", (0, 1, 2)), Variable("c", (0, 1))]
# changes: a 1, b 3, c 0 -> order b, a, c
STEPS = [Transition((0, 0, 0), 0, 0.0, (0, 1, 0), False),
         Transition((0, 1, 0), 1, 0.0, (1, 2, 0), False),
         Transition((1, 2, 0), 0, 0.0, (1, 0, 0), True)]


def test_variable_order():
    assert ex.check_variable_order(STEPS, XS, ["b", "a", "c"])
    reverse = ex.check_variable_order(STEPS, XS, ["c", "a", "b"])
    assert not reverse and "decreasing" in reverse.hint
    missing = ex.check_variable_order(STEPS, XS, ["b", "a"])
    assert not missing and "every variable once" in missing.hint
    assert not ex.check_variable_order(STEPS, XS, ["a", "b", "c"])
    assert not ex.check_variable_order(STEPS, XS, "bac")
    assert not ex.check_variable_order(STEPS, XS, 3)


def test_level1_exits_thesis_instance_and_another():
    # loc = row * 5 + col, row 0 at the top: B = (4, 1) -> 23, Y = (1, 1) -> 20,
    # R = (1, 5) -> 0, G = (5, 5) -> 4
    thesis = TaxiLocEnv()
    assert ex.check_level1_exits(thesis, "loc", {(23, "pickup"), (20, "putdown")})
    assert ex.check_level1_exits(thesis, "loc", [(23, 4), (20, 5)])  # action indices
    other = TaxiLocEnv(passenger="R", destination="G")
    assert ex.check_level1_exits(other, "loc", {(0, "pickup"), (4, "putdown")})
    assert not ex.check_level1_exits(other, "loc", {(23, "pickup"), (20, "putdown")})
    every = ex.check_level1_exits(thesis, "loc", {(c, "pickup") for c in (0, 4, 20, 23)}
                                  | {(20, "putdown")})
    assert not every and "current target" in every.hint
    moves = ex.check_level1_exits(thesis, "loc", {(23, "pickup"), (20, "putdown"),
                                                  (22, "east")})
    assert not moves and "moves" in moves.hint
    no_end = ex.check_level1_exits(thesis, "loc", {(23, "pickup")})
    assert not no_end and "ends the episode" in no_end.hint
    assert not ex.check_level1_exits(thesis, "xy", {(23, "pickup")})
    assert not ex.check_level1_exits(thesis, "loc", 23)


def test_first_optimal_episode():
    steps = [300, 40, 15, 20, 14]
    assert ex.check_first_optimal_episode(steps, 15, 3)
    zero_based = ex.check_first_optimal_episode(steps, 15, 2)
    assert not zero_based and "from 1" in zero_based.hint
    later = ex.check_first_optimal_episode(steps, 15, 5)
    assert not later and "earlier" in later.hint
    assert not ex.check_first_optimal_episode(steps, 15, None)
    assert not ex.check_first_optimal_episode(steps, 15, 3.0)
    assert ex.check_first_optimal_episode([30, 20], 15, None)
    assert not ex.check_first_optimal_episode([30, 20], 15, 2)
