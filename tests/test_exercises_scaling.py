"""The exercise checks of notebook 10 (scaling): a right answer passes, a wrong one fails with
the hint for that mistake. References are computed here independently of the checks."""

import math

from fest.teaching import exercises as ex


def _least_squares_slope(xs, ys):
    # the textbook closed form of the least-squares slope, on natural logarithms
    u = [math.log(v) for v in xs]
    w = [math.log(v) for v in ys]
    mu, mw = sum(u) / len(u), sum(w) / len(w)
    return (sum((a - mu) * (b - mw) for a, b in zip(u, w, strict=True))
            / sum((a - mu) ** 2 for a in u))


def test_loglog_slope_right_and_wrong():
    xs, ys = [8, 32, 128], [52640, 154322, 580017]
    slope = _least_squares_slope(xs, ys)
    right = ex.check_loglog_slope(xs, ys, slope)
    assert right and f"x^{slope:.2f}" in right.message
    # an exact power law: y = 5 x^1.5
    assert ex.check_loglog_slope([1, 4, 9], [5, 40, 135], 1.5)
    mx, my = sum(xs) / 3, sum(ys) / 3
    linear = (sum((a - mx) * (b - my) for a, b in zip(xs, ys, strict=True))
              / sum((a - mx) ** 2 for a in xs))
    assert "linear axes" in ex.check_loglog_slope(xs, ys, linear).hint
    assert "swapped" in ex.check_loglog_slope(xs, ys, 1 / slope).hint
    # with three log-equally spaced x the end-point slope is the fit: take four uneven points
    xs4, ys4 = [1, 2, 4, 8], [1, 10, 20, 400]
    ends = math.log(ys4[-1] / ys4[0]) / math.log(xs4[-1] / xs4[0])
    assert abs(ends - _least_squares_slope(xs4, ys4)) > 0.1
    assert "end points" in ex.check_loglog_slope(xs4, ys4, ends).hint
    assert ex.check_loglog_slope(xs4, ys4, _least_squares_slope(xs4, ys4))
    wrong = ex.check_loglog_slope(xs, ys, slope + 0.1)
    assert not wrong and "polyfit" in wrong.hint


def test_loglog_slope_bad_input_gives_a_verdict():
    assert "leave out k = 0" in ex.check_loglog_slope([0, 8], [1, 2], 1.0).message
    assert "equal length" in ex.check_loglog_slope([1, 2, 3], [1, 2], 1.0).message
    assert "two different" in ex.check_loglog_slope([2, 2], [1, 2], 1.0).message
    assert "a number" in ex.check_loglog_slope([1, 2], [1, 2], "one").message
    assert not ex.check_loglog_slope("ab", [1, 2], 1.0)


def est_tuples(est):
    """Stored continuation tuples of an EST, counted from its networkx drawing's states."""
    return sum(len(data.get("continuation", ())) for _, data in est.to_networkx().nodes(data=True))
