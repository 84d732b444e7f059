"""The exercise checks of notebook 08 (HEXQ): variable order, level-1 exits, the first optimal
episode; references worked by hand."""

from __future__ import annotations

from fest.domains.taxi import TaxiLocEnv
from fest.learning.hexq import Transition
from fest.models.factored import Variable
from fest.teaching import exercises as ex
from tests.helpers.exercises import first_optimal, generic, not_yet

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


def order(transitions, n_variables, *, increasing=False, ties_reversed=False):
    changes = [sum(t.state[i] != t.next_state[i] for t in transitions) for i in range(n_variables)]
    sign = 1 if increasing else -1
    return sorted(range(n_variables),
                  key=lambda i: (sign * changes[i], -i if ties_reversed else i))


def test_variable_order_fn():
    assert ex.check_variable_order_fn(order)
    not_yet(ex.check_variable_order_fn(lambda t, n: order(t, n, increasing=True)),
            "decreasing order")
    not_yet(ex.check_variable_order_fn(lambda t, n: order(t, n, ties_reversed=True)),
            "lower index first")
    not_yet(ex.check_variable_order_fn(
        lambda t, n: [sum(x.state[i] != x.next_state[i] for x in t) for i in range(n)]),
        "not the change counts")
    generic(ex.check_variable_order_fn(lambda t, n: list(range(n))))
    assert "list of variable indices" in ex.check_variable_order_fn(lambda t, n: 3).message




def test_first_optimal_episode_fn():
    assert ex.check_first_optimal_episode_fn(first_optimal)
    not_yet(ex.check_first_optimal_episode_fn(
        lambda s, o: next((e for e, n in enumerate(s) if n <= o), None)), "counted from 1")
    not_yet(ex.check_first_optimal_episode_fn(lambda s, o: first_optimal(s, o - 1)),
            "exactly the optimal count")
    not_yet(ex.check_first_optimal_episode_fn(lambda s, o: first_optimal(s, o) or -1),
            "return None")
    generic(ex.check_first_optimal_episode_fn(lambda s, o: 3))


# "go to B" with Q 0.5 took 6 steps of reward -1 and stopped where the values are NEXT
NEXT = [0.2, 0.1, 0.0, 2.0, -1.0]
R_TOTAL = -(1 - 0.9**6) / (1 - 0.9)           # -1 - 0.9 - ... - 0.9^5
RIGHT = 0.5 + 0.1 * (R_TOTAL + 0.9**6 * 2.0 - 0.5)


def test_smdp_update_right_and_each_mistake():
    assert ex.check_smdp_update(0.5, [-1.0] * 6, NEXT, 0.1, 0.9, RIGHT)
    assert ex.check_smdp_update(0.5, [-1.0] * 6, NEXT, 0.1, 0.9, str(RIGHT))
    for wrong, hint in [
        (R_TOTAL + 0.9**6 * 2.0, "step alpha"),
        (0.5 + 0.1 * (-6.0 + 0.9**6 * 2.0 - 0.5), "inside the option"),
        (0.5 + 0.1 * (R_TOTAL + 0.9 * 2.0 - 0.5), "not gamma"),
        (0.5 + 0.1 * (R_TOTAL + 0.9**5 * 2.0 - 0.5), "gamma^(k-1)"),
        (0.5 + 0.1 * (R_TOTAL + 0.9**6 * 0.26 - 0.5), "not their mean"),
        (42.0, "gamma^k max Q(s', .)"),
    ]:
        verdict = ex.check_smdp_update(0.5, [-1.0] * 6, NEXT, 0.1, 0.9, wrong)
        assert not verdict and hint in verdict.hint, (wrong, verdict)
        assert f"{RIGHT:g}" not in repr(verdict), verdict
    assert "expected a number" in ex.check_smdp_update(0.5, [1.0], [0.0], 0.1, 0.9,
                                                       "x").message
