"""`fest bench` (fest/commands/bench.py): the quick run's schema and numbers, and the ratio logic.

No test asserts a speed: timings are either from a fake clock (exact) or compared as a ratio of
two workloads with a known relative cost, with a tolerant bound.
"""

import argparse
import json
import math
import time

import numpy as np
import pytest

import fest
from fest.commands import bench
from fest.errors import InvalidSettingsError

#: Ratio fields that may be None, and when (the module docstring says so).
MAY_BE_NONE = {"lazy_decay": "no lazy decay yet", "env_steps": "gymnasium missing",
               "value_iteration": "pymdptoolbox missing"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    lines: list[str] = []
    results = bench.run_bench(bench.Config.quick(), out=out, echo=lines.append)
    return results, lines, out


def _leaves(tree, path=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, (*path, k))
    else:
        yield path, tree


def test_quick_run_has_every_figure_with_finite_numbers(quick):
    results, lines, _ = quick
    assert tuple(results["figures"]) == bench.FIGURES
    lazy_exists = any("lazy" in bench.decay_modes(cls)
                      for cls, _ in bench._structures(None).values())
    for path, value in _leaves(results["figures"]):
        if value is None:
            # only the documented n/a ratios (and their lazy seconds) may be missing
            assert path[0] in MAY_BE_NONE, path
            if path[0] == "lazy_decay":
                assert not lazy_exists and path[-1] in ("ratio", "lazy_seconds"), path
            continue
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            assert math.isfinite(value), (path, value)
            assert value >= 0, (path, value)
    for row in results["figures"]["update_time"].values():
        assert row["ratio"] > 0 and row["seconds_a"] > 0 and row["seconds_b"] > 0
    # one printed line per figure, numbered as in the issue, after the two header lines
    assert lines[0].startswith("machine: ") and "numpy" in lines[0]
    starts = [line.split()[0] for line in lines[2:2 + len(bench.FIGURES)]]
    assert starts == ["1", "2", "3", "4", "5", "6", "memory:"]
    if not lazy_exists:
        assert "n/a (no lazy decay yet)" in lines[3]


def test_json_file_schema(quick):
    results, _, out = quick
    written = json.loads(out.read_text())
    assert written == json.loads(json.dumps(results))
    assert set(written) >= {"machine", "config", "learner_settings", "figures", "failures",
                            "figure_seconds", "bench_seconds", "profile"}
    assert written["failures"] == {}
    assert written["config"]["decay"] == "auto"
    machine = written["machine"]
    for key in ("platform", "cpu", "cores", "python", "numpy"):
        assert machine[key], key
    assert machine["numpy"] == np.__version__
    assert written["learner_settings"]["lambda_"] == 0.0
    assert written["config"]["repeats"] >= bench.MIN_REPEATS
    assert set(written["figure_seconds"]) == set(bench.FIGURES)
    figures = written["figures"]
    assert set(figures["update_time"]) == {"taxi/episode", "taxi/history", "room/episode",
                                           "room/history"}
    assert set(figures["size_distractors"]) == {"k=0", "k=8", "k=32", "k=128"}
    assert set(figures["agent_episodes"]) == {"q", "est", "fest"}
    assert set(figures["memory"]) == {"none", "q", "est", "fest"}
    profile = open(written["profile"]).read()
    assert profile.count("=== ") == 8 and "cumulative" in profile


def test_figure_values_are_consistent(quick):
    figures = quick[0]["figures"]
    for row in figures["size_distractors"].values():
        assert row["ratio_units"] == pytest.approx(row["est_units"] / row["fest_units"])
        assert row["ratio_bytes"] == pytest.approx(row["est_bytes"] / row["fest_bytes"])
        for name, (cls, _) in bench._structures(None).items():
            # the size after the last episode is the final size; one entry per episode
            assert len(row[f"{name}_growth"]) == row["episodes"]
            assert row[f"{name}_growth"][-1] == row[f"{name}_units"]
            for decay in bench._timed_modes(cls, "auto"):
                update = row["update"][f"{name}/{decay}"]
                assert len(update["episode_seconds"]) == row["episodes"]
                # medians per episode and of the total come from the same laps
                assert 0 < max(update["episode_seconds"]) <= update["seconds"]
    sizes = bench.Config.quick().lazy_sizes
    for name in ("est", "fest"):
        for target in sizes:
            assert figures["lazy_decay"][f"{name}/{target}"]["size"] >= target
    vi = figures["value_iteration"]
    if vi["ratio"] is not None:
        assert vi["fest_error"] <= vi["target_error"] and vi["pymdptoolbox_error"] <= 1e-6
    for row in figures["agent_episodes"].values():
        assert row["episodes_per_second"] == pytest.approx(row["episodes"] / row["seconds"])
    # figure 1 compares each structure at the faster of the decays it timed
    for row in figures["update_time"].values():
        for name, seconds in (("fest", row["seconds_a"]), ("est", row["seconds_b"])):
            timed = {k: v for k, v in row["seconds"].items() if k.startswith(f"{name}/")}
            cls = bench._structures(None)[name][0]
            assert set(timed) == {f"{name}/{d}" for d in bench.decay_modes(cls)}
            assert seconds == timed[f"{name}/{row['decay'][name]}"] == min(timed.values())
    # the episode-wise schedule decays fewer times than the history-wise one on the same work
    for domain in ("taxi", "room"):
        cases = figures["update_time"]
        assert cases[f"{domain}/episode"]["steps"] == cases[f"{domain}/history"]["steps"]


def test_interleaved_rotates_the_order_and_times_only_the_call():
    order = []
    now = [0.0]

    def maker(name, cost):
        now[0] += 100.0  # preparing the work is not timed
        return lambda: (order.append(name), now.__setitem__(0, now[0] + cost))

    times = bench.interleaved({"a": lambda: maker("a", 1.0), "b": lambda: maker("b", 3.0),
                               "c": lambda: maker("c", 2.0)}, 4, clock=lambda: now[0])
    assert times == {"a": [1.0] * 4, "b": [3.0] * 4, "c": [2.0] * 4}
    assert order == list("abc" "bca" "cab" "abc")


def test_paired_ratio_is_the_median_of_paired_ratios():
    rng = np.random.default_rng(0)
    den = rng.uniform(1, 2, size=9)
    num = 2.0 * den
    num[3] *= 50  # one disturbed repetition does not move the median
    assert bench.paired_ratio(num, den) == pytest.approx(2.0)
    # pairing matters: a slow moment hits both members of a pair
    assert bench.paired_ratio([2, 20, 200], [1, 10, 100]) == 2.0
    with pytest.raises(InvalidSettingsError, match="equally long"):
        bench.paired_ratio([1.0], [1.0, 2.0])
    with pytest.raises(InvalidSettingsError, match="positive"):
        bench.paired_ratio([1.0], [0.0])


def _work(n):
    total = 0
    for i in range(n):
        total += i * i
    return total


def test_compare_measures_a_known_relative_cost():
    # b does twice the work of a: the measured ratio (not a speed) is about 2
    n = 200_000
    start = time.perf_counter()
    _work(n)
    if time.perf_counter() - start < 1e-3:
        n *= 10
    result = bench.compare(lambda: lambda: _work(2 * n), lambda: lambda: _work(n), 7)
    assert 1.3 < result.ratio < 3.0
    fake = [0.0]
    tick = lambda units: lambda: lambda: fake.__setitem__(0, fake[0] + units)  # noqa: E731
    exact = bench.compare(tick(1.0), tick(4.0), 5, clock=lambda: fake[0])
    assert (exact.ratio, exact.seconds_a, exact.seconds_b) == (0.25, 1.0, 4.0)


def test_loosest_parameter_matches_a_linear_scan():
    exact = np.zeros(3)
    for scale in (1e2, 3.0, 1e-3, 1e-5):
        def solve(p, scale=scale):
            return np.full(3, scale * p)
        brute = next(p for p in bench.VI_PARAMETERS
                     if scale * p <= bench.VI_TARGET_ERROR)
        assert bench._loosest(solve, exact) == (brute, pytest.approx(scale * brute))
    with pytest.raises(InvalidSettingsError, match="no stopping parameter"):
        bench._loosest(lambda p: np.ones(3), exact)


def test_vi_mdp_is_solved_alike_by_both_libraries():
    mdptoolbox = pytest.importorskip("mdptoolbox.mdp")
    from fest.models.dp import policy_iteration

    mdp = bench._random_sparse_mdp(40, 3, 4, 0.95, np.random.default_rng(1))
    assert mdp.terminal.tolist() == [False] * 39 + [True]
    # independent exact reference: solve the Bellman equation of every state's best action by
    # brute-force iteration to machine precision with numpy only
    V = np.zeros(40)
    for _ in range(3000):
        V = np.where(mdp.terminal, 0.0, (mdp.r + 0.95 * mdp.P @ V).max(axis=0))
    np.testing.assert_allclose(policy_iteration(mdp, evaluation="exact").values, V, atol=1e-9)
    theirs = mdptoolbox.PolicyIteration(mdp.P, mdp.r.T, 0.95, eval_type=0)
    theirs.run()
    np.testing.assert_allclose(np.array(theirs.V), V, atol=1e-9)


def test_deep_sizeof_counts_shared_objects_once_and_skips_types():
    import sys

    class Slotted:
        __slots__ = ("a", "b")

        def __init__(self, a, b):
            self.a, self.b = a, b

    shared = [1.5]
    obj = Slotted(shared, shared)
    expected = sys.getsizeof(obj) + sys.getsizeof(shared) + sys.getsizeof(1.5)
    assert bench.deep_sizeof(obj) == expected
    assert bench.deep_sizeof({"k": shared}) == (sys.getsizeof({"k": shared}) + sys.getsizeof("k")
                                                + sys.getsizeof(shared) + sys.getsizeof(1.5))
    assert bench.deep_sizeof([shared], skip=(list,)) == 0


def test_decay_detection_by_signature():
    class Eager:
        def __init__(self, settings):
            self.settings = settings

    class Lazy:
        def __init__(self, settings, decay="eager"):
            self.settings, self.decay = settings, decay

    assert bench.decay_modes(Eager) == ("eager",)
    assert bench.decay_modes(Lazy) == ("eager", "lazy")
    assert bench.with_decay(Lazy, "lazy", settings=1).decay == "lazy"
    assert bench.with_decay(Eager, "eager", settings=1).settings == 1  # not passed: not taken
    with pytest.raises(InvalidSettingsError, match="Eager has no lazy decay"):
        bench.with_decay(Eager, "lazy", settings=1)
    with pytest.raises(InvalidSettingsError, match="'eager' or 'lazy', got 'auto'"):
        bench.with_decay(Lazy, "auto", settings=1)
    assert bench.chosen_decay(Lazy, "auto") == "lazy"
    assert bench.chosen_decay(Lazy, "eager") == "eager"
    assert bench.chosen_decay(Lazy, "lazy") == "lazy"
    assert bench.chosen_decay(Eager, "auto") == bench.chosen_decay(Eager, "eager") == "eager"
    with pytest.raises(InvalidSettingsError, match="--decay lazy: Eager has no decay"):
        bench.chosen_decay(Eager, "lazy")
    with pytest.raises(InvalidSettingsError, match="decay must be one of"):
        bench.chosen_decay(Lazy, "fast")
    # what the figures time: both decays only when lazy exists and eager is not forced
    assert bench._timed_modes(Lazy, "auto") == ("eager", "lazy")
    assert bench._timed_modes(Lazy, "eager") == ("eager",)
    assert bench._timed_modes(Eager, "auto") == ("eager",)
    assert bench._default_decay(Lazy) == "eager" and bench._default_decay(Eager) == "eager"


def test_recorded_episodes_replay_in_the_environment():
    episodes = bench._learner_episodes("taxi", "est", 2, seed=3)
    assert len(episodes) == 2
    env = fest.make("taxi")  # deterministic: the actions rebuild the states and rewards
    for h in episodes:
        s, _ = env.reset(seed=0)
        assert s == h.states[0]
        for i, a in enumerate(h.actions):
            s, r, terminated, _, _ = env.step(a)
            assert (s, r) == (h.states[i + 1], h.rewards[i])
        assert terminated


def test_policy_episodes_terminate_within_the_cap():
    env = fest.make("distractors", base="taxi", k=5)
    episodes = bench.policy_episodes(env, 3, 40, 0.1, seed=0)
    assert len(episodes) == 3
    for h in episodes:
        assert 1 <= len(h) <= 40 and env.is_terminal(h.states[-1])
        assert all(len(s) == 9 for s in h.states)
    # the base trajectories do not depend on k (the policy has its own generator)
    base = bench.policy_episodes(fest.make("distractors", base="taxi", k=0), 3, 40, 0.1, 0)
    assert [[s[:4] for s in h.states] for h in episodes] == [h.states for h in base]


def test_grow_reaches_the_target_size():
    from fest.settings import Settings
    from fest.structures.est import ExtendedSequenceTree

    env = fest.make("taxi")
    est = ExtendedSequenceTree(Settings())
    histories = []
    bench._grow(est, histories, bench._random_walks(env, np.random.default_rng(0), 10), 2000)
    assert est.size() >= 2000
    # no more than needed: without the last history it was below the target
    smaller = ExtendedSequenceTree(Settings())
    for h in histories[:-1]:
        smaller.add_history(h)
    assert smaller.size() < 2000


def test_gym_action_map_moves_alike():
    gymnasium = pytest.importorskip("gymnasium")
    from fest.domains.taxi import gym_to_xy

    genv = gymnasium.make("Taxi-v4").unwrapped
    env = fest.make("taxi")
    for a in range(4):  # the moves, from the open cell (3, 3) (gym row 2, col 2)
        genv.reset(seed=0)
        genv.s = genv.encode(2, 2, 0, 1)
        row, col, _, _ = genv.decode(genv.step(bench.GYM_TAXI_ACTIONS[a])[0])
        env.reset(options={"state": env.encode({"Dest": "G", "Pass": "G", "x": 3, "y": 3})})
        labels = env.decode(env.step(a)[0])
        assert gym_to_xy(row, col) == (labels["x"], labels["y"]), env.actions[a]


def test_arguments_and_validation(tmp_path):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args([])
    assert (args.quick, args.repeats, args.seed) == (False, 5, 0)
    assert str(args.out) == "data/bench.json"
    with pytest.raises(SystemExit):
        parser.parse_args(["--repeats", "4"])
    with pytest.raises(InvalidSettingsError, match="repeats must be an integer >= 5, got 3"):
        bench.Config(repeats=3)
    with pytest.raises(InvalidSettingsError, match="seed"):
        bench.Config(seed=-1)
    with pytest.raises(InvalidSettingsError, match="at least one"):
        bench.interleaved({}, 5)


def test_growth_matches_an_independent_replay():
    from fest.settings import Settings
    from fest.structures.est import ExtendedSequenceTree, update_tree

    config = bench.Config.quick()
    row = bench.figure_size_distractors(
        bench.Config(**{**vars(config), "distractor_ks": (3,)}))["k=3"]
    env = fest.make("distractors", base="taxi", k=3)
    settings = Settings(max_steps=config.size_max_steps)
    episodes = bench.policy_episodes(env, config.size_episodes, config.size_max_steps,
                                      settings.epsilon, config.seed)
    est = ExtendedSequenceTree(settings)
    sizes = []
    for h in episodes:
        update_tree(est, h, settings)
        sizes.append(est.size())
    assert row["est_growth"] == sizes


def _args(tmp_path, *extra):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser.parse_args(["--quick", "--out", str(tmp_path / "b.json"), *extra])


def test_a_failing_figure_is_reported_and_the_others_still_run(tmp_path, monkeypatch):
    def broken(config):
        return {}["missing"]  # a KeyError raised inside the figure

    monkeypatch.setattr(bench, "figure_lazy_decay", broken)
    lines: list[str] = []
    results = bench.run_bench(bench.Config.quick(), out=tmp_path / "b.json", echo=lines.append,
                              only=["lazy_decay", "env_steps"])
    assert results["figures"]["lazy_decay"] is None
    failure = results["failures"]["lazy_decay"]
    assert failure["error"] == "KeyError: 'missing'"
    assert failure["where"].endswith("in broken") and "test_bench.py" in failure["where"]
    assert "Traceback" in failure["traceback"]
    failed = next(line for line in lines if line.startswith("2 "))
    assert "FAILED, KeyError: 'missing'" in failed and "in broken" in failed
    # the figure after it was measured and printed as usual
    assert results["figures"]["env_steps"]["fest_steps_per_second"] > 0
    assert any(line.startswith("4 env steps/s") and "FAILED" not in line for line in lines)
    assert set(results["figures"]) == {"lazy_decay", "env_steps"}
    assert json.loads((tmp_path / "b.json").read_text())["failures"]["lazy_decay"]["where"]
    assert lines[-1] == "1 figure(s) failed: lazy_decay"


def test_main_exit_code_is_1_when_a_figure_fails(tmp_path, monkeypatch):
    assert bench.main(_args(tmp_path, "--only", "env_steps")) == 0

    def broken(config):
        raise RuntimeError("lazy decay is broken")

    monkeypatch.setattr(bench, "figure_env_steps", broken)
    assert bench.main(_args(tmp_path, "--only", "env_steps")) == 1


def test_decay_option(tmp_path, monkeypatch):
    args = _args(tmp_path, "--decay", "eager")
    assert args.decay == "eager"
    with pytest.raises(SystemExit):
        _args(tmp_path, "--decay", "fast")
    with pytest.raises(InvalidSettingsError, match="decay must be one of"):
        bench.Config(decay="fast")
    # --decay eager: the structures are built eager, and lazy is not timed
    made = []
    real = bench.with_decay

    def spy(cls, decay, **kwargs):
        made.append((cls.__name__, decay))
        return real(cls, decay, **kwargs)

    monkeypatch.setattr(bench, "with_decay", spy)
    def short(domain, *args):  # instead of recording a learner's episodes
        walks = bench._random_walks(fest.make(domain), np.random.default_rng(0), 10)
        return [next(walks) for _ in range(2)]

    monkeypatch.setattr(bench, "_learner_episodes", short)
    lines: list[str] = []
    results = bench.run_bench(bench.Config.quick(decay="eager"), echo=lines.append,
                              only=["update_time", "lazy_decay"])
    assert results["failures"] == {}
    assert {decay for _, decay in made} == {"eager"}
    assert all(row["ratio"] is None for row in results["figures"]["lazy_decay"].values())
    assert all(row["decay"] == {"est": "eager", "fest": "eager"}
               for row in results["figures"]["update_time"].values())
    assert "n/a (--decay eager)" in lines[3] and "--decay eager" in lines[1]
    # --decay lazy is refused before any work where a structure has no lazy decay
    class Eager:
        def __init__(self, settings):
            self.settings = settings

    monkeypatch.setattr(bench, "_structures", lambda variables: {"est": (Eager, {})})
    made.clear()
    with pytest.raises(InvalidSettingsError, match="--decay lazy: Eager"):
        bench.run_bench(bench.Config.quick(decay="lazy"), echo=lines.append)
    assert made == []


def test_unknown_figure_is_refused():
    from fest.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="unknown figure"):
        bench.run_bench(bench.Config.quick(), only=["speed"])
