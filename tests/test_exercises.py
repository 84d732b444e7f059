"""Every exercise check accepts a right answer and rejects a wrong one with a useful hint."""

import numpy as np
import pytest

from fest.models.mdp import MDP
from fest.teaching import exercises as ex


@pytest.fixture
def mdp():
    P = np.array([[[0.2, 0.8, 0.0], [0.0, 0.5, 0.5], [0, 0, 1]],
                  [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0, 0, 1]]])
    R = np.zeros((2, 3, 3))
    R[0, 0] = [1.0, 2.0, 0.0]
    R[1, 0, 2] = 3.0
    R[0, 1, 2] = 10.0
    return MDP(P, R, gamma=0.9, terminal=[2])


def _right_backup(mdp, V, s):
    return 0.0 if mdp.terminal[s] else float((mdp.r[:, s] + mdp.gamma * mdp.P[:, s] @ V).max())


def test_expected_reward(mdp):
    assert ex.check_expected_reward(mdp, 0, 0, 0.2 * 1 + 0.8 * 2)
    wrong = ex.check_expected_reward(mdp, 0, 0, 3.0)  # unweighted sum
    assert not wrong and "without weighting" in wrong.hint
    assert not ex.check_expected_reward(mdp, 0, 0, "two")


@pytest.mark.parametrize("wrong,hint", [
    (lambda m, V, s: float((m.r[:, s] + m.gamma * m.P[:, s] @ V).min()), "min"),
    (lambda m, V, s: 0.0 if m.terminal[s] else float((m.r[:, s] + m.P[:, s] @ V).max()),
     "gamma"),
    (lambda m, V, s: float((m.r[:, s] + m.gamma * m.P[:, s] @ V).max()), "terminal"),
    (lambda m, V, s: "x", "number"),
    (lambda m, V: 0.0, "backup(mdp, V, s)"),
])
def test_bellman_backup(wrong, hint):
    assert ex.check_bellman_backup(_right_backup)
    verdict = ex.check_bellman_backup(wrong)
    assert not verdict and hint in verdict.hint + verdict.message


def test_bellman_backup_lets_a_student_stub_raise():
    def stub(mdp, V, s):
        raise NotImplementedError
    with pytest.raises(NotImplementedError):
        ex.check_bellman_backup(stub)


def test_optimal_start_value():
    import fest
    from fest.models.dp import value_iteration

    env = fest.make("coffee")  # a random start: the expectation over both rain values
    V = value_iteration(env.to_mdp(), theta=1e-10).values
    right = sum(p * V[env.state_index(obs)] for obs, p in env.initial_distribution())
    assert ex.check_optimal_start_value(env, right)
    first = V[env.state_index(env.initial_distribution()[0][0])]
    assert not ex.check_optimal_start_value(env, first)
    assert not ex.check_optimal_start_value(env, "high")

