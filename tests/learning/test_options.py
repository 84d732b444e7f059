"""Tests of fest.learning.options: the SMDP Q-learning update by hand, the landmark options
against a breadth-first search over the taxi's own model, and greedy policies that reach
value iteration's optimum."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

import fest
from fest.domains.taxi import LANDMARKS, TaxiLocEnv, loc_to_xy, xy_to_loc
from fest.errors import (
    InvalidActionError,
    InvalidHistoryError,
    InvalidModelError,
    InvalidSettingsError,
    InvalidStateError,
)
from fest.learning.options import (
    Option,
    SMDPQLearning,
    landmark_options,
    one_step_option,
    taxi_cell,
)
from fest.models.dp import value_iteration
from fest.settings import Settings


def _optimal_steps(env) -> int:
    """Steps of value iteration's optimal policy from the start (deterministic taxi)."""
    policy = value_iteration(env.to_mdp()).policy
    s, _ = env.reset(seed=0)
    steps, done = 0, False
    while not done:
        s, _, done, _, _ = env.step(int(policy[env.state_index(s)]))
        steps += 1
    return steps


def _distances_to(goal_loc: int) -> dict[int, int]:
    """Moves from every cell to ``goal_loc``, by breadth-first search over the transitions
    of the enumerated taxi-loc model (not the options' own path finder)."""
    env = TaxiLocEnv()
    mdp = env.to_mdp()
    states = env.valid_states()
    moves = [env.actions.index(m) for m in ("north", "south", "east", "west")]
    fixed = states[0][:2]  # Dest and Pass as in the first state; only loc moves
    index = {s[2]: env.state_index(s) for s in states if s[:2] == fixed}
    loc_of = {i: loc for loc, i in index.items()}
    into: dict[int, set[int]] = {loc: set() for loc in index}
    for loc, i in index.items():
        for a in moves:
            j = int(np.argmax(mdp.P[a, i]))
            into[loc_of[j]].add(loc)
    distance, frontier = {goal_loc: 0}, deque([goal_loc])
    while frontier:
        c = frontier.popleft()
        for before in into[c]:
            if before not in distance:
                distance[before] = distance[c] + 1
                frontier.append(before)
    return distance


def test_smdp_update_by_hand():
    env = fest.make("taxi-loc")
    learner = SMDPQLearning(env, landmark_options(env), Settings(alpha=0.5, gamma=0.9))
    s, s2 = (2, 2, 5), (2, 2, 23)  # start, and the taxi at B
    learner.Q[s2][:] = [1.0, 2.0, 0.0, 0.5, 4.0, -1.0]
    # go to B (index 2) took 6 steps with discounted reward -3: target -3 + 0.9^6 * 4, but
    # "go to B" cannot start at B, so the max is over the five others: 4.0 (pickup)
    delta = learner.update(s, 2, -3.0, 6, s2, terminated=False)
    assert delta == pytest.approx(-3.0 + 0.531441 * 4.0)
    assert learner.Q[s][2] == pytest.approx(0.5 * (-3.0 + 0.531441 * 4.0))
    # an option that cannot start in s2 is left out of the max
    learner.Q[s2][:] = [1.0, 2.0, 9.0, 0.5, 4.0, -1.0]
    learner.Q[s][3] = 1.0
    learner.update(s, 3, 0.0, 1, s2, terminated=False)
    assert learner.Q[s][3] == pytest.approx(1.0 + 0.5 * (0.9 * 4.0 - 1.0))
    # no bootstrap from a terminal state
    learner.update(s, 0, 20.0, 3, s2, terminated=True)
    assert learner.Q[s][0] == pytest.approx(10.0)


def test_update_rejects_bad_input():
    env = fest.make("taxi-loc")
    learner = SMDPQLearning(env, landmark_options(env))
    with pytest.raises(InvalidActionError):
        learner.update((2, 2, 5), 6, 0.0, 1, (2, 2, 6), False)
    with pytest.raises(InvalidHistoryError):
        learner.update((2, 2, 5), 0, float("nan"), 1, (2, 2, 6), False)
    with pytest.raises(InvalidSettingsError):
        learner.update((2, 2, 5), 0, 0.0, 0, (2, 2, 6), False)


@pytest.mark.parametrize("name", list(LANDMARKS))
def test_go_to_landmark_takes_a_shortest_path_from_every_cell(name):
    goal = xy_to_loc(*LANDMARKS[name])
    distance = _distances_to(goal)
    for loc in range(25):
        if loc == goal:
            continue
        env = TaxiLocEnv(start=loc, step_reward=-1)
        option = next(o for o in landmark_options(env) if o.name == f"go to {name}")
        s, _ = env.reset(seed=0)
        out = option.execute(env, s, gamma=0.5)
        assert out.steps == distance[loc]
        assert taxi_cell(env, out.state) == LANDMARKS[name]
        assert out.state[:2] == s[:2]  # a move never changes Dest or Pass
        assert out.undiscounted == -distance[loc]
        assert out.reward == pytest.approx(-sum(0.5**j for j in range(distance[loc])))
        assert not out.terminated and not out.truncated


def test_landmark_options_on_taxi_xy_agree_with_taxi_loc():
    xy, loc = fest.make("taxi"), fest.make("taxi-loc")
    assert [o.name for o in landmark_options(xy)] == [o.name for o in landmark_options(loc)]
    assert taxi_cell(xy, xy.reset(seed=0)[0]) == (1, 1)
    assert taxi_cell(loc, loc.reset(seed=0)[0]) == loc_to_xy(5)
    with pytest.raises(InvalidModelError):
        landmark_options(fest.make("coffee"))


def test_option_execute_stops_at_the_budget_and_refuses_a_bad_start():
    env = TaxiLocEnv(start=5)
    go_b = landmark_options(env)[2]
    s, _ = env.reset(seed=0)
    out = go_b.execute(env, s, gamma=0.9, budget=2)
    assert (out.steps, out.truncated) == (2, True)
    at_b = TaxiLocEnv(start=xy_to_loc(*LANDMARKS["B"]))
    with pytest.raises(InvalidStateError):
        go_b.execute(at_b, at_b.reset(seed=0)[0], gamma=0.9)


def test_option_and_learner_refuse_bad_definitions():
    with pytest.raises(InvalidModelError):
        Option("", {(0,)}, {(0,): 0}, set())
    with pytest.raises(InvalidModelError):
        Option("o", set(), {}, set())
    with pytest.raises(InvalidModelError):
        Option("o", {(0,)}, {(1,): 0}, set())
    with pytest.raises(InvalidModelError):
        Option("o", {(0,)}, {(0,): -1}, set())
    env = fest.make("taxi-loc")
    with pytest.raises(InvalidModelError):
        SMDPQLearning(env, [])
    pickup = one_step_option(env, "pickup")
    with pytest.raises(InvalidModelError):
        SMDPQLearning(env, [pickup, pickup])
    with pytest.raises(InvalidModelError):
        SMDPQLearning(env, [Option("far", {(2, 2, 5)}, {(2, 2, 5): 6}, set())])
    with pytest.raises(InvalidActionError):
        one_step_option(env, "jump")


def test_one_step_option_is_the_primitive():
    env = TaxiLocEnv(start=xy_to_loc(*LANDMARKS["B"]))
    s, _ = env.reset(seed=0)
    out = one_step_option(env, "pickup").execute(env, s, gamma=0.9)
    assert out.steps == 1
    assert env.decode(out.state)["Pass"] == "T"


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("domain,optimum,route", [
    ("taxi-loc", 15, ["go to B", "pickup", "go to Y", "putdown"]),
    ("taxi", 18, ["go to G", "pickup", "go to R", "putdown"]),
])
def test_greedy_policy_reaches_the_optimum_on_taxi(seed, domain, optimum, route):
    env = fest.make(domain, step_reward=-1)
    learner = SMDPQLearning(env, landmark_options(env), Settings(alpha=0.5, gamma=0.9,
                                                                 epsilon=0.1), rng=seed)
    for _ in range(40):
        learner.run_episode(seed=0)
    greedy = learner.run_episode(seed=0, learn=False)
    assert greedy.steps == _optimal_steps(fest.make(domain)) == optimum
    assert learner.decisions[-1] == 4
    assert learner.last_options == route


def test_runs_are_reproducible_by_seed():
    def steps(seed):
        env = fest.make("taxi-loc")
        learner = SMDPQLearning(env, landmark_options(env), rng=seed)
        return [learner.run_episode(seed=0).steps for _ in range(5)]

    assert steps(3) == steps(3)
    assert steps(3) != steps(4)


def test_episode_truncated_by_max_steps():
    env = fest.make("taxi-loc")
    learner = SMDPQLearning(env, landmark_options(env), Settings(max_steps=5), rng=0)
    result = learner.run_episode(seed=0)
    assert result.truncated and result.steps == 5
