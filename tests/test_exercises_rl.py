"""The exercise checks of notebooks 03 and 04: a right answer (worked by hand here) passes,
a wrong one fails with the hint for that mistake."""

import math

from fest.settings import Settings
from fest.structures.history import History
from fest.teaching import exercises as ex


def test_q_update():
    # Q = 1, r = 2, next row [3, 5], alpha 0.1, gamma 0.9: target 2 + 4.5 = 6.5, 1 + 0.55
    right = ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 1.55)
    assert right and "1.55" in right.message
    assert "step alpha" in ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 6.5).hint
    assert "gamma is missing" in ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 1.6).hint
    assert "max over" in ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 1.46).hint
    # terminal: target is r alone, 1 + 0.1 (2 - 1)
    assert ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 1.1, terminated=True)
    wrong = ex.check_q_update(1.0, 2.0, [3.0, 5.0], 0.1, 0.9, 1.55, terminated=True)
    assert not wrong and "terminal" in wrong.hint
    assert not ex.check_q_update(1.0, 2.0, [3.0], 0.1, 0.9, "one point five")


def test_boltzmann_probabilities():
    q, tau = [1.0, 2.0, 2.0], 0.5
    z = [math.exp(v / tau) for v in q]
    right = [v / sum(z) for v in z]
    assert ex.check_boltzmann_probabilities(q, tau, right)
    assert "add up to 1" in ex.check_boltzmann_probabilities(q, tau, z).hint
    z1 = [math.exp(v) for v in q]
    no_tau = [v / sum(z1) for v in z1]
    assert "temperature" in ex.check_boltzmann_probabilities(q, tau, no_tau).hint
    z2 = [math.exp(v * tau) for v in q]
    times = [v / sum(z2) for v in z2]
    assert "do not multiply" in ex.check_boltzmann_probabilities(q, tau, times).hint
    assert not ex.check_boltzmann_probabilities(q, tau, [0.5, 0.5])
    assert not ex.check_boltzmann_probabilities(q, tau, None)


def test_est_stored_return():
    # Two adds of the sequence (a1, a3) from state (0,): returns with gamma 0.5 are
    # 1 + 0.5 * 2 = 2 and then 3 + 0.5 * 2 = 4; with alpha 0.25 R = 2 + 0.25 (4 - 2) = 2.5.
    s = Settings(alpha=0.25, gamma=0.5)
    hs = [History([(0,), (1,), (2,)], [1, 3], [1.0, 2.0]),
          History([(0,), (1,), (2,)], [1, 3], [3.0, 2.0])]
    assert ex.check_est_stored_return(hs, s, (1,), (0,), 2.5)
    assert ex.check_est_stored_return(hs, s, (1, 3), (1,), 2.0)  # both adds store 2
    assert "not the mean" in ex.check_est_stored_return(hs, s, (1,), (0,), 3.0).hint
    assert "does not replace" in ex.check_est_stored_return(hs, s, (1,), (0,), 4.0).hint
    assert not ex.check_est_stored_return(hs, s, (3,), (0,), 2.5)  # nothing stored there
    assert not ex.check_est_stored_return(hs, s, (1,), (0,), "R")
