"""SPITI and TeXDYNA: seeded runs, the runner, exits against HEXQ's, options reaching exits.

- Same seed, same numbers, through :func:`fest.experiments.run` (the methods are in METHODS).
- Acting: Q values within the planner's tie tolerance are tied (drawn uniformly), and the
  reproduction's run 9 on taxi, whose near-flat values ranked by rounding would hold the taxi
  away from the passenger for 36 episodes of 10,000 steps, finishes every episode.
- SPITI's planning phase on its model is SVI warm-started (checked in tests/test_iti.py); here
  a SPITI run on taxi-loc ends with episodes of optimal length, and a skipped planning phase
  (``skip_unchanged``) is one that would have given the same value.
- TeXDYNA's exits, from a model learned on uniform samples of taxi-loc, include HEXQ's exits
  of the level of ``loc`` (pickup at the passenger's landmark, putdown at the destination);
  on a hand-made corridor they are the hand-worked ones, and "reach x = k, then move" is an
  option whose discounted run is worked by hand.
- Every option, run in the true (deterministic) taxi domains from every state of its
  initiation set, fires its exit within its step limit without leaving the set; its SMDP
  value is the discounted return of that run (with a step cost) followed by SPITI's Q.
- MODIFIED-SPITI: ties and exploration go to the primitives unless asked otherwise; an
  exploratory step interrupts a running option only when exploration is fair.
- TeXDYNA finishes every episode on coffee, taxi-loc and taxi and its greedy policy is the
  optimum (shortest path; coffee: value iteration's expected steps).
"""

from __future__ import annotations

import numpy as np
import pytest

import fest
from fest.errors import InvalidSettingsError
from fest.learning.hexq import HEXQ
from fest.learning.iti import ModelLearner
from fest.learning.spiti import SPITI
from fest.learning.texdyna import Exit, TeXDYNA, find_exits, make_option
from fest.models.dp import shortest_steps, value_iteration
from fest.models.tree import Tree, Variable
from fest.settings import READINGS
from tests.helpers.models import learn_model

WORKING = READINGS["working"]


@pytest.mark.parametrize("method", ["spiti", "texdyna"])
def test_same_seed_same_numbers(method):
    first = fest.experiments.run("coffee", method, runs=2, episodes=4, seed=3, progress=False)
    second = fest.experiments.run("coffee", method, runs=2, episodes=4, seed=3, progress=False)
    columns = ["steps", "reward", "tree_size", "active_steps"]
    assert first[columns].equals(second[columns])
    assert (first.steps > 0).all()


@pytest.mark.parametrize("method", ["spiti", "texdyna"])
def test_values_that_differ_by_rounding_only_are_tied(method):
    """Taxi's four moves worth the same up to one unit of the 12th decimal (as after a
    planning phase whose value kept a residue of 1e-7) and the two others far less: the
    greedy choice draws the four moves uniformly, as SVI keeps them all in its policy."""
    env = fest.make("taxi")
    agent = (SPITI if method == "spiti" else TeXDYNA)(env, WORKING, rng=0)
    q = [8.3427e-8, 8.3428e-8, 8.3427e-8, 8.3428e-8, -10.0, -10.0]
    agent.q_trees = {a: Tree.leaf(v) for a, v in zip(env.actions, q, strict=True)}
    agent._converged = True  # TeXDYNA: no option is valued after a converged plan
    s, _ = env.reset(seed=0)
    counts = np.bincount([agent.choose(s, 0.0) for _ in range(400)], minlength=6)
    assert counts[4:].tolist() == [0, 0]
    assert counts[:4].min() > 60  # each of the four moves about 100 times in 400
    assert fest.learning.spiti.tie_to_best(q) == [8.3428e-8] * 4 + [-10.0, -10.0]
    assert fest.learning.spiti.tie_to_best([1.0, 1.0 - 1e-6]) == [1.0, 1.0 - 1e-6]


@pytest.mark.slow
@pytest.mark.parametrize("method", ["spiti"])  # TeXDYNA acts alike: tested by the tie test
def test_reproduction_run_9_on_taxi_finishes_every_episode(method):
    """Run 9 of ``fest reproduce`` (seed 0, working reading). Its first 4 episodes end with a
    learned pickup reward that mixes the legal pickup at G with illegal ones (mean -8.7), so
    every waiting state is worth the same, 0 up to a residue; if rounding ranked the moves,
    the greedy taxi would keep to x <= 3 and episodes 5-40 would reach 10,000 steps. With
    ties at random it reaches G, and 8 episodes end with the shortest greedy path."""
    rows, agent = fest.experiments.run_one("taxi", method, run=9, episodes=8, seed=0,
                                           settings=WORKING)
    assert not rows.truncated.any()
    greedy = [agent.run_episode(learn=False) for _ in range(3)]
    assert {r.steps for r in greedy} == {shortest_steps(agent.env)}


def test_bad_parameters():
    env = fest.make("coffee")
    with pytest.raises(InvalidSettingsError, match="plan_every"):
        SPITI(env, plan_every=0)
    with pytest.raises(InvalidSettingsError, match="max_sweeps"):
        TeXDYNA(env, max_sweeps=0)
    with pytest.raises(InvalidSettingsError, match="rng"):
        SPITI(env, rng="seed")


@pytest.mark.slow
def test_spiti_learns_an_optimal_greedy_policy_on_taxi_loc():
    env = fest.make("taxi-loc")
    agent = SPITI(env, rng=1)
    for e in range(15):
        agent.run_episode(seed=0 if e == 0 else None)
    agent.plan()
    s, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps, terminated = 0, False
    while not terminated and steps < 100:
        q = agent.q_values(s)
        best = [a for a, v in enumerate(q) if v == max(q)]
        s, _, terminated, _, _ = env.step(best[int(rng.integers(len(best)))])
        steps += 1
    assert steps == shortest_steps(env) == 15


@pytest.fixture(scope="module")
def taxi_loc_model():
    env = fest.make("taxi-loc")
    model, states = learn_model(env, 15_000, seed=1)
    return env, model, states


def test_exits_include_hexqs_exits(taxi_loc_model):
    _, model, _ = taxi_loc_model
    exits = find_exits(model)
    hexq = HEXQ(fest.make("taxi-loc"), rng=0, exploration_steps=5000)
    hexq.discover()
    assert hexq.order_names[:2] == ["loc", "Pass"]
    ours = {(dict(e.context).get("loc"), e.action) for e in exits if e.variable == "Pass"}
    assert set(hexq.exits(1)) <= ours
    for e in exits:  # every change was observed at a leaf of its context
        assert e.change[0] != e.change[1]
        if e.variable in dict(e.context):
            assert dict(e.context)[e.variable] == e.change[0]


def test_every_option_reaches_its_exit_from_its_initiation_set(taxi_loc_model):
    env, model, states = taxi_loc_model
    rng = np.random.default_rng(0)
    options = [make_option(model, e, env.fmdp.gamma) for e in find_exits(model) if e.context]
    assert len(options) >= 3
    assert any(all(name == e.variable for name, _ in e.context)
               for e in (o.exit for o in options))  # "reach loc = k, then move" is one
    for option in options:
        starts = [s for s in states if option.initiation(env.decode(s))]
        assert starts
        for s in starts:
            for _ in range(option.limit):
                labels = env.decode(s)
                assert option.initiation(labels)
                action = option.action(labels, rng)
                fired = option.exit.holds(labels) and action == option.exit.action
                s = env.fmdp.sample(s, env.actions.index(action), rng)
                if fired:
                    break
            else:
                pytest.fail(f"{option.exit} not reached from {env.decode(s)}")


# -- a hand-made corridor: x in 0..3, "left" and "right" move by one, stopped at the ends --
CORRIDOR = [Variable("x", (0, 1, 2, 3))]


def _corridor_model() -> ModelLearner:
    model = ModelLearner(CORRIDOR, ["left", "right"], min_samples=4)
    for _ in range(10):
        for x in range(4):
            model.update((x,), 0, 0.0, (max(x - 1, 0),), False)
            model.update((x,), 1, 0.0, (min(x + 1, 3),), False)
    return model


def test_corridor_exits_and_a_reach_then_act_option_by_hand():
    model = _corridor_model()
    exits = find_exits(model)
    assert {(e.action, e.change, e.context) for e in exits} == {
        ("left", (1, 0), (("x", 1),)), ("left", (2, 1), (("x", 2),)),
        ("left", (3, 2), (("x", 3),)), ("right", (0, 1), (("x", 0),)),
        ("right", (1, 2), (("x", 1),)), ("right", (2, 3), (("x", 2),))}
    option = make_option(model, Exit("x", "right", (1, 2), (("x", 1),)), 0.9)
    assert option.variables == ("x",) and option.limit == 4
    rng = np.random.default_rng(0)
    assert [option.action({"x": x}, rng) for x in range(4)] == ["right", "right", "left", "left"]
    run = option.occupancy((3,))  # left, left: x = 3 at t = 0, 2 at t = 1, arrived at t = 2
    assert run.running == pytest.approx({(3,): 1.0, (2,): 0.9})
    assert run.arrived == pytest.approx({(1,): 0.81}) and run.left == {}
    assert option.occupancy((1,)).arrived == {(1,): 1.0}  # in the context: act at once


@pytest.fixture(scope="module")
def costly_taxi_loc():
    """taxi-loc with a reward of -1 per step (the rewards along an option's way count),
    the model learned at random, planned to convergence."""
    env = fest.make("taxi-loc", step_reward=-1.0)
    model, states = learn_model(env, 8_000, seed=2)
    agent = TeXDYNA(env, WORKING, rng=0, max_sweeps=60)
    agent.model = model
    agent.plan()
    assert agent.value is not None and agent.options
    return agent, states


def test_option_value_is_the_discounted_return_of_its_run(costly_taxi_loc):
    """Independent reference: run the option in the true (deterministic) domain, sum the
    discounted true rewards, add gamma^k times SPITI's Q of the exit action (or V if the run
    leaves I) where it ends."""
    agent, states = costly_taxi_loc
    env, gamma = agent.env, agent.settings.gamma
    rng = np.random.default_rng(1)
    checked = 0
    for option in [o for o in agent.options.values() if o.exit.variable == "Pass"][:3]:
        exit_action = env.actions.index(option.exit.action)
        for s in [s for s in states if option.initiation(env.decode(s))][::7]:
            want, discount, at = 0.0, 1.0, s
            for _ in range(option.limit):
                labels = env.decode(at)
                if option.exit.holds(labels):
                    want += discount * agent.q_values(at)[exit_action]
                    break
                a = env.actions.index(option.action(labels, rng))
                after = env.fmdp.sample(at, a, rng)
                want += discount * env.fmdp.reward(at, a, after)
                discount, at = discount * gamma, after
                if not option.initiation(env.decode(at)):
                    want += discount * max(agent.q_values(at))
                    break
            assert agent.option_value(option, s) == pytest.approx(want, abs=1e-9)
            checked += 1
    assert checked >= 10


@pytest.fixture(scope="module")
def planned(taxi_loc_model):
    """TeXDYNA's planned model, exits and options for the model learned on taxi-loc."""
    env, model, _ = taxi_loc_model
    agent = TeXDYNA(env, WORKING, rng=0)
    agent.model = model
    agent.plan()
    return agent


@pytest.fixture
def planned_texdyna(planned, taxi_loc_model):
    """A fresh TeXDYNA with what ``planned`` planned (its options are not re-solved)."""
    env, model, states = taxi_loc_model
    agent = TeXDYNA(env, WORKING, rng=0)
    agent.model, agent.planned = model, planned.planned
    agent.value, agent.q_trees = planned.value, dict(planned.q_trees)
    agent.exits, agent.options = planned.exits, planned.options
    return agent, states


def test_ties_and_exploration_go_to_the_primitives(planned_texdyna):
    """Every value 0 (no reward seen yet): options tie with the primitives, which win; the
    exploratory draws are primitives, unless explore_options asks for the option set."""
    agent, states = planned_texdyna
    agent.q_trees = {a: Tree.leaf(0.0) for a in agent.env.actions}
    agent._q_memo, agent._value_memo = {}, {}
    for explore_options, epsilon in [(False, 0.0), (False, 1.0), (True, 1.0)]:
        agent.explore_options = explore_options
        started = available = 0
        for s in states[::5]:
            labels = agent.env.decode(s)
            available += any(o.initiation(labels) for o in agent.options.values())
            agent._running = None
            agent.choose(s, epsilon)
            started += agent._running is not None
        assert available > 10
        assert (started > 0) == explore_options


def test_exploration_interrupts_a_running_option_only_when_fair(planned_texdyna):
    agent, states = planned_texdyna
    env = agent.env
    option = next(o for o in agent.options.values() if o.exit.action == "pickup")
    s = next(s for s in states if option.initiation(env.decode(s))
             and not option.exit.holds(env.decode(s)))
    tied = option.solution.policy.evaluate(env.decode(s))
    for fair in (True, False):
        agent.explore_while_running = fair
        taken = set()
        for _ in range(40):
            agent._running, agent._run_steps, agent._last = option, 0, None
            taken.add(env.actions[agent.choose(s, 1.0)])  # epsilon 1: explore if allowed
            assert (agent._running is None) == fair
        assert len(taken) > len(tied) if fair else taken <= set(tied)


def test_a_skipped_planning_phase_would_not_have_changed_the_value():
    env = fest.make("coffee")
    agent = SPITI(env, WORKING, rng=0, plan_every=1, skip_unchanged=True)
    planned_every_step = SPITI(env, WORKING, rng=0, plan_every=1, skip_unchanged=False)
    skipped = 0
    observe = agent.observe

    def checked(s, a, r, s_next, terminated):
        nonlocal skipped
        plans = agent.plans
        seconds = observe(s, a, r, s_next, terminated)
        if agent.plans == plans:
            skipped += 1
            value, *_ = fest.learning.spiti.bellman_sweeps(
                agent.model.fmdp(agent.settings.gamma), agent.value, 1)
            for state in env.valid_states()[::3]:
                assert value.evaluate(state, env.variables) == pytest.approx(
                    agent.value.evaluate(state, env.variables), abs=1e-7)
        return seconds

    agent.observe = checked
    steps = sum(agent.run_episode(seed=0 if e == 0 else None).steps for e in range(6))
    assert 0 < skipped < steps and agent.plans == steps - skipped
    assert planned_every_step.run_episode(seed=0).steps > 0
    assert planned_every_step.plans == planned_every_step.model.n_samples


def _expected_optimal_steps(env) -> float:
    """Expected steps of value iteration's optimal policy from the start distribution (the
    linear equations of its step counts; a tie keeps the first best action)."""
    mdp = env.to_mdp()
    policy = value_iteration(mdp).policy
    n = len(policy)
    P = mdp.P[policy, np.arange(n)]
    keep = ~mdp.terminal
    steps = np.zeros(n)
    steps[keep] = np.linalg.solve(np.eye(keep.sum()) - P[keep][:, keep], np.ones(keep.sum()))
    return sum(p * steps[env.state_index(s)] for s, p in env.initial_distribution())


@pytest.mark.slow
@pytest.mark.parametrize(("domain", "episodes"), [("coffee", 20), ("taxi-loc", 8), ("taxi", 8)])
def test_texdyna_finishes_every_episode_and_learns_the_optimum(domain, episodes):
    """Table 4.1's working reading (max_steps 10,000). Seed 0 for the learner and the first
    reset, as the notebooks; the step counts of more runs are in docs/ambiguities.md."""
    env = fest.make(domain)
    agent = TeXDYNA(env, WORKING, rng=0)
    results = [agent.run_episode(seed=0 if e == 0 else None) for e in range(episodes)]
    assert not any(r.truncated for r in results)
    greedy = [agent.run_episode(learn=False) for _ in range(30 if domain == "coffee" else 3)]
    assert not any(r.truncated for r in greedy)
    if domain == "coffee":  # stochastic: the mean against the optimal policy's expectation
        assert np.mean([r.steps for r in greedy]) <= 1.25 * _expected_optimal_steps(env)
    else:
        assert {r.steps for r in greedy} == {shortest_steps(env)}


def test_after_a_converged_plan_options_are_not_valued(planned_texdyna):
    """An option worth more than every primitive starts when the last plan had not
    converged; after a converged plan (V optimal on the learned model, which no option
    beats) the best primitive is taken and no option is valued."""
    agent, states = planned_texdyna
    agent.q_trees = {a: Tree.leaf(0.0) for a in agent.env.actions}
    agent._q_memo = {}
    valued = []
    agent.option_value = lambda option, s: valued.append(option) or 1.0
    s = next(s for s in states
             if any(o.initiation(agent.env.decode(s)) for o in agent.options.values()))
    for converged in (False, True):
        agent._converged, agent._running, valued[:] = converged, None, []
        agent.choose(s, 0.0)
        assert (agent._running is not None) == (not converged) == bool(valued)
