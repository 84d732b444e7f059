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

