"""`fest bench`: the quick run's schema and numbers, the goals, and the timing harness.

No test asserts a speed: a timing is either from a fake clock (exact) or only checked to be a
finite number consistent with the others.
"""

import argparse
import gc
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import fest
from fest.bench import bytes as bytes_profile
from fest.bench import harness as timing
from fest.bench import structures, suite, throughput
from fest.bench.config import Config, Goal
from fest.commands import bench
from fest.domains.taxi import gym_to_xy
from fest.errors import InvalidSettingsError, UnknownNameError
from fest.models.dp import policy_iteration
from fest.settings import Settings
from fest.structures.decay import DECAY_MODES
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST

#: Values that may be None, and why: the optional libraries, and q has no structure to decay.
MAY_BE_NONE = {("env_steps", "ratio"): "gymnasium missing",
               ("env_steps", "gymnasium_steps_per_second"): "gymnasium missing",
               ("value_iteration", "ratio"): "pymdptoolbox missing",
               ("agent_episodes", "q", "decay_mode"): "q has no structure"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    lines: list[str] = []
    results = bench.run_and_print(Config.quick(), out=out, echo=lines.append)
    return results, lines, out


def _leaves(tree, path=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, (*path, k))
    else:
        yield path, tree


def _no_units(measures, path) -> bool:
    """True for a per-unit number or a units ratio of measures 8-9 where a structure holds no
    units (the quick run's few episodes can leave one pruned empty): n/a, not a number."""
    if path[0] not in ("bytes_per_unit", "bytes_vs_units"):
        return False
    row = measures[path[0]][path[1]]
    if path[2].startswith("ratio/"):
        mode = path[2].split("/")[1]
        return path[3] in ("units", "bytes_over_units", "packed_bytes_over_units") and \
            not (row[f"est/{mode}"]["units"] and row[f"fest/{mode}"]["units"])
    return path[3].endswith("per_unit") and row[path[2]]["units"] == 0


@pytest.mark.slow
def test_quick_run_has_every_measure_with_finite_numbers(quick):
    results, lines, _ = quick
    assert tuple(results["measures"]) == suite.MEASURES
    for path, value in _leaves(results["measures"]):
        if value is None:
            assert path in MAY_BE_NONE or _no_units(results["measures"], path), path
            continue
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            assert math.isfinite(value), (path, value)
            assert value >= 0, (path, value)
    # one printed line per measure, in order, after the two header lines, each with its goal
    assert lines[0].startswith("machine: ") and "numpy" in lines[0]
    measure_lines = lines[2:2 + len(suite.MEASURES)]
    for key, line in zip(suite.MEASURES, measure_lines, strict=True):
        goal = suite.GOALS[key]
        verdict = results["goals"][key]
        if goal is None:
            assert line.startswith(f"{suite.TITLES[key]} (no goal): "), line
            assert verdict == {"goal": None, "met": None}
        else:
            met = {True: "met", False: "missed", None: "n/a"}[verdict["met"]]
            assert line.startswith(f"{suite.TITLES[key]} (goal {goal.text}: {met}"), line
            assert ("; why: " in line) == (verdict["met"] is False and key in suite.PROFILED)
            assert verdict == {"goal": goal.text, "met": goal.met(results["measures"][key])}
    assert [line.split()[0] for line in measure_lines] == ["1", "2", "3", "4", "5", "6", "memory",
                                                          "7", "8", "9"]


@pytest.mark.slow
def test_json_file_schema(quick):
    results, lines, out = quick
    written = json.loads(out.read_text())
    assert written == json.loads(json.dumps(results))
    assert set(written) >= {"machine", "config", "learner_settings", "measures", "failures",
                            "goals", "measure_seconds", "bench_seconds", "profile"}
    assert written["failures"] == {}
    assert written["config"]["decay_mode"] == "auto"
    machine = written["machine"]
    for key in ("platform", "cpu", "cores", "python", "numpy"):
        assert machine[key], key
    assert machine["numpy"] == np.__version__
    assert written["learner_settings"]["lambda_"] == 0.0
    assert written["config"]["repeats"] >= timing.MIN_REPEATS
    assert set(written["measure_seconds"]) == set(written["goals"]) == set(suite.MEASURES)
    measures = written["measures"]
    assert set(measures["update_time"]) == {"taxi/episode", "taxi/history", "room/episode",
                                           "room/history"}
    assert set(measures["size_distractors"]) == {"k=0", "k=8", "k=32", "k=128"}
    assert set(measures["agent_episodes"]) == {"q", "est", "fest"}
    assert set(measures["memory"]) == {"none", "q", "est", "fest"}
    profile = open(written["profile"]).read()
    assert profile.count("=== ") == 8 + 3 and "cumulative" in profile  # update, training
    for section in ("objects kept after the replay", "where the bytes go",
                    "would a struct-of-arrays layout reach the goals"):
        assert section in profile, section
    assert lines[-1] == f"wrote {out} and {written['profile']} in {results['bench_seconds']:.0f} s"


@pytest.mark.slow
def test_measure_values_are_consistent(quick):
    measures = quick[0]["measures"]
    for row in measures["size_distractors"].values():
        assert row["ratio_units"] == pytest.approx(row["est_units"] / row["fest_units"])
        assert row["ratio_bytes"] == pytest.approx(row["est_bytes"] / row["fest_bytes"])
        for name in ("est", "fest"):
            # the size after the last episode is the final size; one entry per episode
            assert len(row[f"{name}_growth"]) == row["episodes"]
            assert row[f"{name}_growth"][-1] == row[f"{name}_units"]
            for decay in DECAY_MODES:
                update = row["update"][f"{name}/{decay}"]
                assert len(update["episode_seconds"]) == row["episodes"]
                # medians per episode and of the total come from the same laps
                assert max(update["episode_seconds"]) <= update["seconds"]
    for name in ("est", "fest"):
        for target in Config.quick().lazy_sizes:
            assert measures["lazy_decay"][f"{name}/{target}"]["size"] >= target
    vi = measures["value_iteration"]
    if vi["ratio"] is not None:
        assert vi["fest_error"] <= vi["target_error"] and vi["pymdptoolbox_error"] <= 1e-6
    for m, row in measures["agent_episodes"].items():
        assert row["episodes_per_second"] == pytest.approx(row["episodes"] / row["seconds"])
        assert row["decay_mode"] == (None if m == "q" else "lazy")  # the learners' default
    # measure 1 compares each structure at the faster of the decays it timed
    for row in measures["update_time"].values():
        for name, seconds in (("fest", row["seconds_a"]), ("est", row["seconds_b"])):
            timed = {k: v for k, v in row["seconds"].items() if k.startswith(f"{name}/")}
            assert set(timed) == {f"{name}/{d}" for d in DECAY_MODES}
            assert seconds == timed[f"{name}/{row['decay_mode'][name]}"] == min(timed.values())
    # both schedules replay the same recorded episodes
    for domain in ("taxi", "room"):
        cases = measures["update_time"]
        assert cases[f"{domain}/episode"]["steps"] == cases[f"{domain}/history"]["steps"]


# --- the harness ------------------------------------------------------------------------------

def test_interleaved_rotates_the_order_and_times_only_the_call():
    order = []
    now = [0.0]

    def maker(name, cost):
        now[0] += 100.0  # preparing the work is not timed
        return lambda: (order.append(name), now.__setitem__(0, now[0] + cost))

    times = timing.interleaved({"a": lambda: maker("a", 1.0), "b": lambda: maker("b", 3.0),
                                "c": lambda: maker("c", 2.0)}, 4, clock=lambda: now[0])
    assert times == {"a": [1.0] * 4, "b": [3.0] * 4, "c": [2.0] * 4}
    assert order == list("abc" "bca" "cab" "abc")


def test_interleaved_freezes_the_collector_while_timing_and_restores_it():
    seen = []

    def call():
        seen.append((gc.get_freeze_count() > 0, gc.isenabled()))

    enabled = gc.isenabled()
    gc.unfreeze()  # a clean start whatever ran before in this process
    timing.interleaved({"a": lambda: call}, 2)
    assert seen == [(True, enabled)] * 2
    assert gc.get_freeze_count() == 0 and gc.isenabled() == enabled

    def broken():
        raise RuntimeError("broken work")

    with pytest.raises(RuntimeError, match="broken work"):
        timing.interleaved({"a": lambda: broken}, 1)
    assert gc.get_freeze_count() == 0 and gc.isenabled() == enabled
    # a freeze made by the caller is left as it was
    gc.freeze()
    try:
        timing.interleaved({"a": lambda: call}, 1)
        # still frozen (objects that died meanwhile may have left the permanent generation)
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()


def test_paired_ratio_is_the_median_of_paired_ratios():
    rng = np.random.default_rng(0)
    den = rng.uniform(1, 2, size=9)
    num = 2.0 * den
    num[3] *= 50  # one disturbed repetition does not move the median
    assert timing.paired_ratio(num, den) == pytest.approx(2.0)
    # pairing matters: a slow moment hits both members of a pair
    assert timing.paired_ratio([2, 20, 200], [1, 10, 100]) == 2.0
    with pytest.raises(InvalidSettingsError, match="equally long"):
        timing.paired_ratio([1.0], [1.0, 2.0])
    with pytest.raises(InvalidSettingsError, match="positive"):
        timing.paired_ratio([1.0], [0.0])


def test_compare_is_a_over_b_with_the_median_seconds():
    fake = [0.0]
    costs = iter([1.0, 4.0, 1.0, 8.0, 3.0, 4.0, 1.0, 2.0, 1.0, 4.0])

    def tick():
        return lambda: fake.__setitem__(0, fake[0] + next(costs))

    # the order rotates (b first in repetitions 1 and 3), so the costs fall as follows
    result = timing.compare(tick, tick, 5, clock=lambda: fake[0])
    a, b = [1.0, 8.0, 3.0, 2.0, 1.0], [4.0, 1.0, 4.0, 1.0, 4.0]
    # the median of the paired ratios, not the ratio of the medians (2 / 4)
    assert result.ratio == 0.75
    assert result.ratio == float(np.median(np.divide(a, b)))
    assert (result.seconds_a, result.seconds_b) == (float(np.median(a)), float(np.median(b)))
    assert result.to_dict() == {"ratio": result.ratio, "seconds_a": result.seconds_a,
                                "seconds_b": result.seconds_b}


def test_deep_sizeof_counts_shared_objects_once_and_skips_types():
    class Slotted:
        __slots__ = ("a", "b")

        def __init__(self, a, b):
            self.a, self.b = a, b

    shared = [1.5]
    obj = Slotted(shared, shared)
    expected = sys.getsizeof(obj) + sys.getsizeof(shared) + sys.getsizeof(1.5)
    assert timing.deep_sizeof(obj) == expected
    assert timing.deep_sizeof({"k": shared}) == (sys.getsizeof({"k": shared})
                                                 + sys.getsizeof("k") + sys.getsizeof(shared)
                                                 + sys.getsizeof(1.5))
    assert timing.deep_sizeof([shared], skip=(list,)) == 0
    by_type = {}
    total = timing.deep_sizeof({"k": shared}, by_type=by_type)
    assert by_type == {"dict": [1, sys.getsizeof({"k": shared}), 1],
                       "str": [1, sys.getsizeof("k"), 0],
                       "list": [1, sys.getsizeof(shared), 1],
                       "float": [1, sys.getsizeof(1.5), 0]}
    assert sum(b for _, b, _ in by_type.values()) == total


def test_deep_sizeof_reads_slots_raw_not_through_a_computed_attribute():
    class Stored:
        __slots__ = ("a", "value")

    class Computed(Stored):
        __slots__ = ("raw",)
        value = property(lambda self: self.raw * 0.5)  # a new float at every read

    obj = Computed()
    obj.raw = 3.0  # "value" and "a" are never set: only the raw float is held
    assert timing.deep_sizeof(obj) == sys.getsizeof(obj) + sys.getsizeof(3.0)
    assert timing.deep_sizeof(obj) == timing.deep_sizeof(obj)  # no temporaries, no id reuse


@pytest.mark.parametrize("decay", DECAY_MODES)
def test_item_counts_add_up_to_the_units(decay):
    env = fest.make("taxi")
    episodes = structures.policy_episodes(fest.make("distractors", k=0), 4, 60, 0.1, seed=0)
    s = Settings()
    for structure in (ExtendedSequenceTree(s, decay_mode=decay),
                      FactoredEST(s, variables=env.variables, decay_mode=decay)):
        for h in episodes:
            update_tree(structure, h, s)
        by_type = {}
        timing.deep_sizeof(structure, skip=(Settings,), by_type=by_type)
        c = bytes_profile.item_counts(structure, by_type)
        if isinstance(structure, ExtendedSequenceTree):
            units = 3 * c["nodes"] + (len(env.variables) + 2) * c["tuples"]
        else:
            units = (3 * c["nodes"] + 2 * c["tree_edges"] + 2 * c["leaves"]
                     + 2 * c["graph_nodes"] + c["links"] + 3 * c["entries"])
        assert units == structure.size() > 0
        assert c["dict_entries"] >= c["nodes"]  # every edge sits in a children dict
        assert (c["live_records"] > 0) == (decay == "lazy")


def test_soa_estimate_and_tables_by_hand():
    assert bytes_profile.table_bytes(4) == (8 * 12, 0.5)  # the smallest table: 8 slots
    assert bytes_profile.table_bytes(5) == (16 * 12, 5 / 16)
    assert bytes_profile.table_bytes(6, 4, 4, 0.75) == (8 * 8, 6 / 8)
    counts = {"nodes": 10, "tuples": 20, "live_records": 30}
    eager = bytes_profile.soa_estimate(counts, k=2, lazy=False, per_dict_entry=100.0)
    # a node row: action, parent, psi (16 B); a tuple row: 2 values, node, xi, R (28 B)
    assert eager["columns"] == 10 * 16 + 20 * 28 and eager["heap"] == 0
    assert eager["dict_index"] == 30 * 100.0
    assert eager["table_index"] == (32 + 64) * 12  # 10 keys in 32 slots, 20 in 64
    lazy = bytes_profile.soa_estimate(counts, k=2, lazy=True, per_dict_entry=100.0)
    assert lazy["columns"] == eager["columns"] + 30 * 4  # a stamp per decaying item
    assert lazy["heap"] == 30 * 8 * 1.25
    assert 50 < bytes_profile.dict_entry_bytes(1000) < 200


def test_lookups_find_what_is_stored():
    est = ExtendedSequenceTree(Settings())
    est.add_history(fest.structures.History([(0, 1), (1, 1)], [2], [1.0]))
    seconds = bytes_profile.lookup_seconds(est, number=10)
    assert set(seconds) == {"child/children", "child/dict", "child/table",
                            "tuple/continuation", "tuple/dict", "tuple/table"}
    keys, values, mask = bytes_profile._table({7: 70, 15: 150, 23: 230})
    assert [bytes_profile._probe(keys, values, mask, k) for k in (7, 15, 23, 8)] == \
        [70, 150, 230, -1]


def test_harness_validation():
    with pytest.raises(InvalidSettingsError, match="at least one"):
        timing.interleaved({}, 5)
    with pytest.raises(InvalidSettingsError, match="repeats must be an integer >= 1, got 0"):
        timing.interleaved({"a": lambda: lambda: None}, 0)


# --- goals ------------------------------------------------------------------------------------

def test_goals_are_met_missed_or_not_applicable():
    at_most = Goal("a/b", "<=", 1.6, lambda measure: measure)
    assert at_most.text == "a/b <= 1.6"
    assert at_most.met([1.0, 1.6]) is True and at_most.met([1.0, 1.7]) is False
    assert at_most.met([1.0, None]) is None and at_most.met([]) is None
    at_least = Goal("a/b", ">=", 1, lambda measure: measure)
    assert at_least.met([1.0, 3.0]) is True and at_least.met([0.9]) is False
    with pytest.raises(InvalidSettingsError, match="op must be"):
        Goal("a/b", "<", 1, lambda measure: measure)
    # lazy flat in size: lazy seconds at the largest size over those at the smallest
    lazy = {"est/10": {"lazy_seconds": 1.0}, "est/1000": {"lazy_seconds": 3.0},
            "est/100": {"lazy_seconds": 9.0}, "fest/10": {"lazy_seconds": 2.0},
            "fest/1000": {"lazy_seconds": 2.0}}
    assert structures._lazy_growth(lazy) == [3.0, 1.0]
    assert structures.LAZY_DECAY_GOAL.met(lazy) is False
    assert structures._lazy_growth({"est/1": {"lazy_seconds": None},
                                    "est/2": {"lazy_seconds": None}}) == [None]
    update = {"taxi/episode": {"ratio": 1.5}, "room/episode": {"ratio": 1.7}}
    assert structures.UPDATE_TIME_GOAL.met(update) is False
    assert throughput.VALUE_ITERATION_GOAL.met({"ratio": 0.4}) is True
    assert throughput.ENV_STEPS_GOAL.met({"ratio": None}) is None
    assert set(suite.GOALS) == set(suite.MEASURES)


def test_printed_line_names_the_goal_and_verdict():
    row = {"ratio": 0.5, "fest_steps_per_second": 10.0, "gymnasium_steps_per_second": 20.0}
    for met, word in ((True, "met"), (False, "missed"), (None, "n/a")):
        results = {"failures": {}, "measures": {"env_steps": row},
                   "goals": {"env_steps": {"goal": "fest/gymnasium >= 1", "met": met}}}
        assert bench._line("env_steps", results, Config.quick()) == (
            f"{suite.TITLES['env_steps']} (goal fest/gymnasium >= 1: {word}): 0.50x (10 vs "
            "20 steps/s)")


def test_a_missed_goal_points_to_the_profile_sections():
    results = {"failures": {}, "measures": {"update_time": {"taxi/episode": {
        "ratio": 1.7, "seconds_a": 0.017, "seconds_b": 0.01,
        "decay_mode": {"est": "lazy", "fest": "lazy"}}}},
        "goals": {"update_time": {"goal": "x <= 1.6", "met": False}}}
    line = bench._line("update_time", results, Config.quick(), Path("p.txt"))
    assert f"missed; why: p.txt, sections {suite.PROFILED['update_time']}):" in line
    results["goals"]["update_time"]["met"] = True
    assert "why" not in bench._line("update_time", results, Config.quick(), Path("p.txt"))
    assert set(suite.PROFILED) <= set(suite.MEASURES)


# --- the work the measures time ----------------------------------------------------------------

def test_loosest_parameter_matches_a_linear_scan():
    exact = np.zeros(3)
    for scale in (1e2, 3.0, 1e-3, 1e-5):
        def solve(p, scale=scale):
            return np.full(3, scale * p)
        brute = next(p for p in throughput.VI_PARAMETERS
                     if scale * p <= throughput.VI_TARGET_ERROR)
        assert throughput._loosest(solve, exact) == (brute, pytest.approx(scale * brute))
    with pytest.raises(InvalidSettingsError, match="no stopping parameter"):
        throughput._loosest(lambda p: np.ones(3), exact)


def test_vi_mdp_is_solved_alike_by_both_libraries():
    mdptoolbox = pytest.importorskip("mdptoolbox.mdp")
    mdp = throughput._random_sparse_mdp(40, 3, 4, 0.95, np.random.default_rng(1))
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


def test_decay_choices():
    # (built once, compared lazy/eager, of which measure 1 takes the faster)
    expected = {"auto": ("lazy", ("eager", "lazy"), ("eager", "lazy")),
                "eager": ("eager", ("eager",), ("eager",)),
                "lazy": ("lazy", ("eager", "lazy"), ("lazy",))}
    for decay, (built, compared, fastest_of) in expected.items():
        config = Config.quick(decay_mode=decay)
        assert (config.built_mode, config.compared_modes, config.fastest_of) == (
            built, compared, fastest_of)
    # every structure the measures build takes each decay as asked
    for build in structures._structures(fest.make("taxi").variables).values():
        for decay in DECAY_MODES:
            assert build(Settings(), decay).decay_mode == decay


def test_recorded_episodes_replay_in_the_environment():
    episodes = structures._learner_episodes("taxi", "est", 2, seed=3)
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
    episodes = structures.policy_episodes(env, 3, 40, 0.1, seed=0)
    assert len(episodes) == 3
    for h in episodes:
        assert 1 <= len(h) <= 40 and env.is_terminal(h.states[-1])
        assert all(len(s) == 9 for s in h.states)
    # the base trajectories do not depend on k (the policy has its own generator)
    base = structures.policy_episodes(fest.make("distractors", base="taxi", k=0), 3, 40, 0.1, 0)
    assert [[s[:4] for s in h.states] for h in episodes] == [h.states for h in base]


def test_grow_reaches_the_target_size():
    env = fest.make("taxi")
    est = ExtendedSequenceTree(Settings())
    histories = []
    structures._grow(est, histories, structures._random_walks(env, np.random.default_rng(0), 10),
                     2000)
    assert est.size() >= 2000
    # no more than needed: without the last history it was below the target
    smaller = ExtendedSequenceTree(Settings())
    for h in histories[:-1]:
        smaller.add_history(h)
    assert smaller.size() < 2000


def test_gym_action_map_moves_alike():
    gymnasium = pytest.importorskip("gymnasium")
    genv = gymnasium.make("Taxi-v4").unwrapped
    env = fest.make("taxi")
    for a in range(4):  # the moves, from the open cell (3, 3) (gym row 2, col 2)
        genv.reset(seed=0)
        genv.s = genv.encode(2, 2, 0, 1)
        row, col, _, _ = genv.decode(genv.step(throughput.GYM_TAXI_ACTIONS[a])[0])
        env.reset(options={"state": env.encode({"Dest": "G", "Pass": "G", "x": 3, "y": 3})})
        labels = env.decode(env.step(a)[0])
        assert gym_to_xy(row, col) == (labels["x"], labels["y"]), env.actions[a]


def test_growth_matches_an_independent_replay():
    config = Config.quick()
    row = structures.measure_size_distractors(
        Config(**{**vars(config), "distractor_ks": (3,)}))["k=3"]
    env = fest.make("distractors", base="taxi", k=3)
    settings = Settings(max_steps=config.size_max_steps)
    episodes = structures.policy_episodes(env, config.size_episodes, config.size_max_steps,
                                          settings.epsilon, config.seed)
    est = ExtendedSequenceTree(settings)  # eager: the measure's lazy structure grows alike
    sizes = []
    for h in episodes:
        update_tree(est, h, settings)
        sizes.append(est.size())
    assert row["est_growth"] == sizes


# --- the command ------------------------------------------------------------------------------

def _parser():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser


def _args(tmp_path, *extra):
    return _parser().parse_args(["--quick", "--out", str(tmp_path / "b.json"), *extra])


def test_arguments_and_validation(monkeypatch):
    parser = _parser()
    args = parser.parse_args([])
    assert (args.quick, args.repeats, args.seed, args.update_committed) == (False, 5, 0, False)
    # by default the results go to the current folder, not to the committed data/bench.json
    assert args.out == bench.DEFAULT_OUT and "data" not in bench.DEFAULT_OUT.parts
    assert bench.COMMITTED_OUT.parts[-2:] == ("data", "bench.json")
    with pytest.raises(SystemExit):
        parser.parse_args(["--repeats", "4"])
    with pytest.raises(SystemExit):  # one place for the results
        parser.parse_args(["--out", "b.json", "--update-committed"])
    with pytest.raises(InvalidSettingsError, match="repeats must be an integer >= 5, got 3"):
        Config(repeats=3)
    with pytest.raises(InvalidSettingsError, match="seed"):
        Config(seed=-1)
    with pytest.raises(InvalidSettingsError, match="decay_mode must be one of"):
        Config(decay_mode="fast")
    with pytest.raises(SystemExit):
        parser.parse_args(["--decay-mode", "fast"])
    calls = []
    monkeypatch.setattr(bench, "run_and_print",
                        lambda config, **options: calls.append(options) or {"failures": {}})
    assert bench.main(parser.parse_args(["--update-committed"])) == 0
    assert bench.main(parser.parse_args([])) == 0
    assert [c["out"] for c in calls] == [bench.COMMITTED_OUT, bench.DEFAULT_OUT]


def test_a_failing_measure_is_reported_and_the_others_still_run(tmp_path, monkeypatch):
    def broken(config):
        return {}["missing"]  # a KeyError raised inside the measure

    monkeypatch.setattr(suite, "measure_lazy_decay", broken)
    lines: list[str] = []
    results = bench.run_and_print(Config.quick(), out=tmp_path / "b.json", echo=lines.append,
                                  only=["lazy_decay", "env_steps"])
    assert results["measures"]["lazy_decay"] is None
    assert results["goals"]["lazy_decay"]["met"] is None
    failure = results["failures"]["lazy_decay"]
    assert failure["error"] == "KeyError: 'missing'"
    assert failure["where"].endswith("in broken") and "test_bench.py" in failure["where"]
    assert "Traceback" in failure["traceback"]
    failed = next(line for line in lines if line.startswith("2 "))
    assert "FAILED, KeyError: 'missing'" in failed and "in broken" in failed
    # the measure after it was measured and printed as usual
    assert results["measures"]["env_steps"]["fest_steps_per_second"] > 0
    assert any(line.startswith("4 env steps/s") and "FAILED" not in line for line in lines)
    assert set(results["measures"]) == {"lazy_decay", "env_steps"}
    assert json.loads((tmp_path / "b.json").read_text())["failures"]["lazy_decay"]["where"]
    assert lines[-1] == "1 measure(s) failed: lazy_decay"


def test_main_exit_code_is_1_when_a_measure_fails(tmp_path, monkeypatch):
    assert bench.main(_args(tmp_path, "--only", "env_steps")) == 0
    assert json.loads((tmp_path / "b.json").read_text())["measures"]["env_steps"]["steps"] == 300

    def broken(config):
        raise RuntimeError("lazy decay is broken")

    monkeypatch.setattr(suite, "measure_env_steps", broken)
    assert bench.main(_args(tmp_path, "--only", "env_steps")) == 1


@pytest.mark.slow
@pytest.mark.parametrize("decay", ["eager", "lazy"])
def test_decay_option_decides_what_is_built_and_timed(decay, monkeypatch):
    made = []
    real = structures._structures

    def spy(variables):
        def recorded(build):
            def make(settings, chosen):
                made.append(chosen)
                return build(settings, chosen)
            return make
        return {name: recorded(build) for name, build in real(variables).items()}

    def short(domain, *args):  # instead of recording a learner's episodes
        walks = structures._random_walks(fest.make(domain), np.random.default_rng(0), 10)
        return [next(walks) for _ in range(2)]

    monkeypatch.setattr(structures, "_structures", spy)
    monkeypatch.setattr(structures, "_learner_episodes", short)
    lines: list[str] = []
    config = Config.quick(decay_mode=decay)
    results = bench.run_and_print(config, echo=lines.append, only=["update_time", "lazy_decay"])
    assert results["failures"] == {}
    assert f"--decay-mode {decay}" in lines[1]
    # measure 1 times only the decay asked for; measure 2 compares lazy with eager unless eager
    assert all(row["decay_mode"] == {"est": decay, "fest": decay}
               and set(row["seconds"]) == {f"est/{decay}", f"fest/{decay}"}
               for row in results["measures"]["update_time"].values())
    lazy_rows = results["measures"]["lazy_decay"].values()
    if decay == "eager":
        assert set(made) == {"eager"}
        assert all(row["ratio"] is None for row in lazy_rows)
        assert "n/a (--decay-mode eager)" in lines[3]
        assert results["goals"]["lazy_decay"]["met"] is None
    else:
        assert set(made) == {"eager", "lazy"}
        assert all(row["ratio"] is not None for row in lazy_rows)


def test_unknown_measure_is_refused():
    with pytest.raises(UnknownNameError, match="unknown measure"):
        suite.run_bench(Config.quick(), only=["speed"])
