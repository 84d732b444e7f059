"""Tests of fest.learning.hexq (HEXQ, thesis Sec. 2.4.2.1 / Alg. 6, Hengst 2002) on taxi-loc and
taxi."""

from __future__ import annotations

from collections import deque

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fest
from fest.domains.taxi import LANDMARKS, TaxiLocEnv, xy_to_loc
from fest.errors import InvalidSettingsError
from fest.experiments import runs as experiments
from fest.learning import methods
from fest.learning.hexq import HEXQ, Exit, HEXQError, Transition, variable_order
from fest.models.dp import value_iteration
from fest.settings import READINGS, Settings

PICKUP, PUTDOWN = 4, 5
ALL_INSTANCES = [(p, d) for p in LANDMARKS for d in LANDMARKS if p != d]


def brute_force_exits(envs, variable, random_starts=False):
    """(value of ``variable``, action) pairs whose step, in some non-terminal state reachable
    from a start (the start state, or any valid state with ``random_starts``) of some
    instance, changes another variable or ends the episode: read off ``to_mdp()``."""
    pairs = set()
    for env in envs:
        mdp, states = env.to_mdp(), env.valid_states()
        starts = states if random_starts else [s for s, _ in env.initial_distribution()]
        todo = [env.state_index(s) for s in starts if not env.is_terminal(s)]
        seen = set(todo)
        while todo:
            i = todo.pop()
            s = states[i]
            for a in range(mdp.n_actions):
                for j in np.flatnonzero(mdp.P[a, i]):
                    s2 = states[j]
                    others = [k for k in range(len(s)) if k != variable]
                    if mdp.terminal[j] or any(s[k] != s2[k] for k in others):
                        pairs.add((s[variable], a))
                    if not mdp.terminal[j] and j not in seen:
                        seen.add(j)
                        todo.append(j)
    return pairs


def level1_exits(hexq):
    return {(p.state[1], p.action) for p in hexq.levels[0].exits}


def optimal_steps(env):
    """Primitive steps of the value-iteration greedy policy from the start (deterministic)."""
    sol = value_iteration(env.to_mdp())
    s, _ = env.reset(seed=0)
    for n in range(1, 1000):
        s, _, done, _, _ = env.step(int(sol.policy[env.state_index(s)]))
        if done:
            return n
    raise AssertionError("the optimal policy does not reach the goal")


def test_order_puts_loc_below_pass_and_dest():
    lowest = []
    for seed in range(10):
        hexq = HEXQ(fest.make("taxi-loc"), rng=seed, exploration_steps=2000)
        hexq.discover()
        lowest.append(hexq.order_names[0])
        # the order is the ranking of the change counts (counted here independently)
        counts = {v.name: sum(t.state[i] != t.next_state[i] for t in hexq.transitions)
                  for i, v in enumerate(hexq.env.variables)}
        ranked = sorted(counts, key=lambda n: -counts[n])
        assert counts[ranked[0]] > counts[ranked[1]]
        assert hexq.order_names[0] == ranked[0]
    assert lowest.count("loc") >= 9


def test_variable_order_breaks_ties_by_env_order():
    t = [Transition((0, 0, 0), 0, 0.0, (1, 0, 1), False)]
    assert variable_order(t, 3) == [0, 2, 1]


def test_level1_exits_over_all_passenger_destination_pairs_are_the_landmarks():
    envs = [TaxiLocEnv(passenger=p, destination=d) for p, d in ALL_INSTANCES]
    hexq = HEXQ(envs[0], rng=3, exploration_steps=20_000, random_starts=True)
    hexq.discover(envs)
    hand = {(xy_to_loc(*xy), a) for xy in LANDMARKS.values() for a in (PICKUP, PUTDOWN)}
    assert brute_force_exits(envs, variable=2, random_starts=True) == hand
    assert level1_exits(hexq) == hand
    # one region: every cell reaches every exit by moves
    assert len(hexq.levels[0].regions) == 1


def test_level1_exits_on_the_thesis_instance_are_pickup_at_B_and_putdown_at_Y():
    """Cell 5, B to Y: Dest is the current target (B, then Y), so a pickup only ever
    succeeds at B and a putdown only ever delivers at Y; the other landmarks are no exits."""
    env = fest.make("taxi-loc")
    hexq = HEXQ(env, rng=0, exploration_steps=10_000)
    hexq.discover()
    b, y = xy_to_loc(*LANDMARKS["B"]), xy_to_loc(*LANDMARKS["Y"])
    assert brute_force_exits([env], variable=2) == {(b, PICKUP), (y, PUTDOWN)}
    assert level1_exits(hexq) == {(b, PICKUP), (y, PUTDOWN)}
    assert hexq.exits(1) == [(20, "putdown"), (23, "pickup")]
    assert hexq.order_names == ["loc", "Pass", "Dest"]


def test_to_networkx_marks_regions_and_exit_self_loops():
    hexq = HEXQ(fest.make("taxi-loc"), rng=0, exploration_steps=10_000)
    hexq.discover()
    g = hexq.to_networkx(1)
    assert set(g.nodes) == {(0, c) for c in range(25)}
    assert {d["region"] for _, d in g.nodes(data=True)} == {0}
    b = xy_to_loc(*LANDMARKS["B"])
    assert g.edges[(0, b), (0, b)]["exit"] and "pickup" in g.edges[(0, b), (0, b)]["actions"]
    assert g.nodes[(0, b)]["exit_actions"] == ["pickup"]
    # moves between cells are never exits, and the move graph is the taxi map's
    moves = [(u, v) for u, v, d in g.edges(data=True) if u != v]
    assert not any(g.edges[e]["exit"] for e in moves)
    assert nx.is_strongly_connected(g)
    with pytest.raises(InvalidSettingsError, match="level 9"):
        hexq.to_networkx(9)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), domain=st.sampled_from(["taxi-loc", "taxi"]),
       steps=st.integers(4000, 12_000))
def test_regions_partition_and_reach_their_exits(seed, domain, steps):
    hexq = HEXQ(fest.make(domain), rng=seed, exploration_steps=steps)
    try:
        levels = hexq.discover()
    except HEXQError as error:  # a short exploration may miss a delivery: said, not hidden
        assert "no exit" in str(error) or "cannot be reached" in str(error)
        return
    for lv in levels[:-1]:
        seen = [n for r in lv.regions for n in r]
        assert sorted(seen) == sorted(set(seen)) == sorted(lv.region_of)
        exits = set(lv.exits)
        for (ls, a), nxt in lv.transitions.items():
            if Exit(ls, a) not in exits:
                assert all(lv.region_of[n] == lv.region_of[ls] for n in nxt)
        for k, region in enumerate(lv.regions):
            targets = {lv.exits[i].state for i in lv.region_exits[k]}
            for start in region:
                if not any(ls == start for ls, _ in lv.transitions):
                    continue
                reached, todo = {start}, deque([start])  # BFS over non-exit transitions
                while todo:
                    u = todo.popleft()
                    for (ls, a), nxt in lv.transitions.items():
                        if ls == u and Exit(ls, a) not in exits:
                            for n in set(nxt) - reached:
                                reached.add(n)
                                todo.append(n)
                assert targets and targets <= reached


def test_trained_hierarchy_is_optimal_from_the_thesis_start():
    env = fest.make("taxi-loc")
    best = optimal_steps(env)
    assert best == 15  # hand count: 6 moves + pickup, 7 moves + putdown
    hexq = HEXQ(env, settings=Settings(alpha=0.3), rng=1, exploration_steps=10_000)
    for e in range(150):
        hexq.run_episode(seed=0 if e == 0 else None)
    assert [hexq.run_episode(learn=False).steps for _ in range(3)] == [best] * 3


class _Recorder:
    """An environment that records the states it steps from."""

    def __init__(self, env):
        self.env, self.visited = env, []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def reset(self, *args, **kwargs):
        out = self.env.reset(*args, **kwargs)
        self.state, self.visited = out[0], []
        return out

    def step(self, a):
        self.visited.append((self.state, a))
        out = self.env.step(a)
        self.state = out[0]
        return out


def test_a_run_locked_in_on_a_detour_never_tried_the_shortcut():
    """Why greedy HEXQ can keep a 17-step path under Table 4.1 (alpha 0.01, epsilon 0.1, E
    from 0, exit pseudo-reward +1: every untried action looks worse than a tried one): run 1
    of seed 3 after the thesis' 50 episodes. Where its path to the passenger at B leaves every
    shortest path (breadth-first search on the true moves), the shortest path's move has never
    been updated in that sub-MDP (E exactly 0), and the detour's move has a positive E."""
    rows, hexq = experiments.run_one("taxi-loc", "hexq", run=1, episodes=50, seed=3,
                                     settings=READINGS["working"])
    assert not rows.truncated.any()
    env = hexq.env = _Recorder(hexq.env)
    assert hexq.run_episode(learn=False).steps == 17 == optimal_steps(env.env) + 2
    names = [v.name for v in env.variables]
    loc, pass_ = names.index("loc"), names.index("Pass")
    moves = range(4)  # north, south, east, west

    def after(s, a):
        return env.fmdp.sample(s, a, np.random.default_rng(0))

    start = env.visited[0][0]
    at_b = [s for s in env.valid_states() if s[pass_] == start[pass_]]
    goal = xy_to_loc(*LANDMARKS["B"])
    dist, todo = {goal: 0}, deque([goal])  # moves are symmetric: BFS from B
    by_loc = {s[loc]: s for s in at_b}
    while todo:
        cell = todo.popleft()
        for a in moves:
            nxt = after(by_loc[cell], a)[loc]
            if nxt not in dist:
                dist[nxt] = dist[cell] + 1
                todo.append(nxt)
    pickup = hexq.levels[0].exit_index[Exit((0, goal), PICKUP)]
    E = hexq.E[(1, pickup)]
    for s, a in env.visited:
        if s[loc] == goal:
            pytest.fail("the path to B is a shortest one")
        if dist[after(s, a)[loc]] != dist[s[loc]] - 1:  # the detour starts here
            shortest = [b for b in moves if dist[after(s, b)[loc]] == dist[s[loc]] - 1]
            row = E[(0, s[loc])]
            assert row[a] > 0 and shortest and all(row[b] == 0.0 for b in shortest)
            return


def test_taxi_xy_levels_y_then_x():
    """Walls only block east/west moves, so y changes more often than x: y is level 1 and
    east/west are its exits (they change x); Pass and Dest are the upper levels. Level 2
    (x) sees each abstract action's next x as a function of x and the exit alone (the exit
    fixes the row the move is made in), although it does not see y."""
    env = fest.make("taxi")
    hexq = HEXQ(env, rng=0, exploration_steps=20_000)
    levels = hexq.discover()
    assert hexq.order_names == ["y", "x", "Pass", "Dest"]
    assert level1_exits(hexq) == brute_force_exits([env], variable=3)
    assert len(levels) == 4
    assert all(len(nxt) == 1 for nxt in levels[1].transitions.values())


def test_unsuitable_domains_raise_clear_errors():
    with pytest.raises(HEXQError, match="at least two variables"):
        HEXQ(fest.make("example"), rng=0).discover()
    with pytest.raises(HEXQError, match="no exit"):  # no delivery seen in 30 random steps
        HEXQ(fest.make("taxi-loc"), rng=0, exploration_steps=30).run_episode()
    with pytest.raises(InvalidSettingsError, match="exploration_steps"):
        HEXQ(fest.make("taxi-loc"), exploration_steps=0)


def test_same_seed_same_numbers_and_exploration_accounting():
    def episodes(count):
        hexq = HEXQ(fest.make("taxi-loc"), rng=7, exploration_steps=3000,
                    count_exploration=count)
        return [hexq.run_episode(seed=0 if e == 0 else None) for e in range(5)]

    a, b, c = episodes(False), episodes(False), episodes(True)
    assert a == b
    assert c[0].steps == a[0].steps + 3000
    assert c[1:] == a[1:]


def test_runs_through_fest_experiments_with_the_learner_columns():
    assert "hexq" in methods.METHODS
    df = experiments.run("taxi-loc", "hexq", runs=2, episodes=4, seed=0, progress=False)
    again = experiments.run("taxi-loc", "hexq", runs=2, episodes=4, seed=0, progress=False)
    assert list(df.columns) == list(experiments.COLUMNS)
    assert (df[["tree_size", "active_steps", "update_seconds"]] == 0).all().all()
    assert (df.steps > 0).all() and not df.truncated.any()
    assert df.equals(again)
    assert np.allclose(df.reward_per_step, df.reward / df.steps)
