"""Exercise checks of the Q-learning notebook (03): one update, Boltzmann action selection."""

from __future__ import annotations

import numpy as np

from fest.learning.policies import boltzmann_probabilities
from fest.learning.qlearning import QLearning
from fest.settings import Settings
from fest.teaching.exercises.base import Verdict, as_float

__all__ = ["check_boltzmann_probabilities", "check_q_update"]


def check_q_update(q_sa: float, reward: float, next_values: object, alpha: float,
                   gamma: float, answer: object, terminated: bool = False) -> Verdict:
    """Exercise: one Q-learning update by hand (Alg. 3 line 8).

    ``Q(s,a) <- (1 - alpha) Q(s,a) + alpha (r + gamma max_a' Q(s',a'))``, with no bootstrap
    when ``s'`` is terminal. The reference is :class:`fest.learning.qlearning.QLearning` with
    lambda 0, run on a table holding these values.

    Examples
    --------
    >>> check_q_update(0.0, 1.0, [0.5, 2.0], alpha=0.5, gamma=0.5, answer=1.0)
    [correct] Q-learning update: Q(s, a) becomes 1
    """
    name = "Q-learning update"
    nxt = np.asarray(next_values, dtype=float).ravel()
    learner = QLearning(max(nxt.size, 1), Settings(alpha=alpha, gamma=gamma, lambda_=0.0))
    s, s_next = (0,), (1,)
    learner.Q[s][0] = q_sa
    learner.Q[s_next][:] = nxt
    learner.update(s, 0, reward, s_next, terminated)
    expected = float(learner.Q[s][0])
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"Q(s, a) becomes {expected:g}")
    target = reward + (0.0 if terminated else gamma * float(nxt.max()))
    mistakes = {
        "that is the target r + gamma max Q(s', .); move Q(s, a) only a step alpha towards it":
            target,
        "gamma is missing: discount the value of the next state":
            q_sa + alpha * (reward + (0.0 if terminated else float(nxt.max())) - q_sa),
        "use the max over the next state's actions, not their mean":
            q_sa + alpha * (reward + (0.0 if terminated else gamma * float(nxt.mean())) - q_sa),
        "s' is terminal: there is nothing to bootstrap from, the target is r alone":
            q_sa + alpha * (reward + gamma * float(nxt.max()) - q_sa),
    }
    hint = "Q(s,a) + alpha * (r + gamma * max Q(s', .) - Q(s,a))"
    for text, wrong in mistakes.items():
        if abs(value - wrong) <= 1e-6:
            hint = text
            break
    return Verdict(name, False, f"got {value:g}, not the updated Q(s, a)", hint)


def check_boltzmann_probabilities(q_values: object, temperature: float,
                                  answer: object) -> Verdict:
    """Exercise: the Boltzmann (softmax) probabilities of one Q row (Eq. 2.6).

    The reference is :func:`fest.learning.policies.boltzmann_probabilities`.

    Examples
    --------
    >>> check_boltzmann_probabilities([0.0, np.log(3.0)], 1.0, [0.25, 0.75])
    [correct] Boltzmann probabilities: p(a) = exp(Q/tau) / sum exp(Q/tau) (tau = 1)
    """
    name = "Boltzmann probabilities"
    q = np.asarray(q_values, dtype=float).ravel()
    expected = boltzmann_probabilities(q, temperature)
    try:
        p = np.asarray(answer, dtype=float).ravel()
    except (TypeError, ValueError):
        return Verdict(name, False, f"expected one probability per action, got {answer!r}")
    if p.shape != expected.shape:
        return Verdict(name, False, f"expected {expected.size} probabilities, got {p.size}")
    if np.allclose(p, expected, atol=1e-6):
        return Verdict(name, True,
                       f"p(a) = exp(Q/tau) / sum exp(Q/tau) (tau = {temperature:g})")
    hint = "p(a) = exp(Q(s,a)/tau) / sum_b exp(Q(s,b)/tau)"
    if not np.isclose(p.sum(), 1.0, atol=1e-6):
        hint = "probabilities must add up to 1: divide by the sum over all actions"
    elif np.allclose(p, boltzmann_probabilities(q, 1.0), atol=1e-6):
        hint = "divide the values by the temperature tau before exponentiating"
    elif np.allclose(p, boltzmann_probabilities(q, 1.0 / temperature), atol=1e-6):
        hint = "divide by tau, do not multiply"
    return Verdict(name, False, f"got {np.round(p, 4).tolist()}, expected other values", hint)
