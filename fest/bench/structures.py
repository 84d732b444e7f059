"""Measures 1-3 of ``fest bench``: update time and size of the sequence structures.

``update_time`` replays recorded learner episodes into EST and F-EST (Alg. 5), ``lazy_decay``
times one ``update()`` of each decay at growing sizes, ``size_distractors`` feeds both
structures the same episodes of distractors with more and more irrelevant variables. Each
measure's goal is the constant next to it.
"""

from __future__ import annotations

import cProfile
import gc
import io
import statistics
import time
import tracemalloc
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from fest.bench.bytes import BYTES_GOAL, RATIO_TOLERANCE, write_bytes_profile
from fest.bench.config import LEARNER_SETTINGS, Config, Goal, write_profile
from fest.bench.harness import deep_sizeof, interleaved, paired_ratio
from fest.domains import make
from fest.learning.methods import make_learner
from fest.models.dp import value_iteration
from fest.models.factored import Variable
from fest.settings import READINGS, Settings
from fest.structures.decay import DECAY_MODES
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History

__all__ = ["BYTES_PER_UNIT_GOAL", "BYTES_VS_UNITS_GOAL", "LAZY_DECAY_GOAL", "LAZY_UPDATES",
           "SIZE_DISTRACTORS_GOAL", "UPDATE_TIME_GOAL", "measure_bytes_per_unit",
           "measure_bytes_vs_units", "measure_lazy_decay", "measure_size_distractors",
           "measure_update_time", "policy_episodes"]

#: A structure the measures build: ``(settings, decay) -> structure``.
Builder = Callable[[Settings, str], Any]


# -- recorded and synthetic work ---------------------------------------------------------------
class _Recorder:
    """An environment proxy that keeps the History of every terminated episode."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.variables, self.actions = env.variables, env.actions
        self.episodes: list[History] = []

    def reset(self, seed: int | None = None, options: Any = None) -> tuple[Any, dict]:
        s, info = self.env.reset(seed=seed, options=options)
        self._states, self._actions, self._rewards = [s], [], []
        return s, info

    def step(self, a: int) -> tuple[Any, float, bool, bool, dict]:
        s, r, terminated, truncated, info = self.env.step(a)
        self._states.append(s)
        self._actions.append(a)
        self._rewards.append(r)
        if terminated:
            self.episodes.append(History(self._states, self._actions, self._rewards))
        return s, r, terminated, truncated, info

    def is_terminal(self, s: Any) -> bool:
        return self.env.is_terminal(s)


def _learner_episodes(domain: str | tuple[str, Mapping[str, Any]], method: str, episodes: int,
                      seed: int, settings: Settings = LEARNER_SETTINGS) -> list[History]:
    """The terminated episodes of one learning run of ``episodes`` episodes, as Histories.

    ``domain`` is a name, or ``(name, options of fest.make)``.
    """
    name, options = (domain, {}) if isinstance(domain, str) else domain
    env = _Recorder(make(name, **options))
    learner = make_learner(method, env, settings, np.random.default_rng(seed))
    for e in range(episodes):
        learner.run_episode(seed=seed if e == 0 else None)
    return env.episodes


def _replay(structure: Any, episodes: list[History], settings: Settings) -> Callable[[], None]:
    """The call that runs UPDATE-TREE (Alg. 5) for every recorded episode, in order."""
    def run() -> None:
        for h in episodes:
            update_tree(structure, h, settings)
    return run


def _structures(variables: Any) -> dict[str, Builder]:
    """The structures compared, by name: EST, and F-EST (mode "thesis") over ``variables``."""
    return {"est": lambda settings, mode: ExtendedSequenceTree(settings, decay_mode=mode),
            "fest": lambda settings, mode: FactoredEST(settings, mode="thesis",
                                                        variables=variables, decay_mode=mode)}


def _random_walks(env: Any, rng: np.random.Generator, length: int) -> Iterable[History]:
    """Endless random-walk histories of ``env`` (uniform actions, at most ``length`` steps)."""
    while True:
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        states, actions, rewards = [s], [], []
        for a in rng.integers(len(env.actions), size=length).tolist():
            s, r, terminated, _, _ = env.step(a)
            states.append(s)
            actions.append(a)
            rewards.append(r)
            if terminated:
                break
        yield History(states, actions, rewards)


def _grow(structure: Any, histories: list[History], walks: Iterable[History],
          target: int) -> None:
    """Add histories (reused from ``histories``, then new ones from ``walks``, appended) until
    ``structure.size() >= target``; sizes are checked in batches so that growing stays linear."""
    added = 0
    walks = iter(walks)
    while (size := structure.size()) < target:
        batch = max(1, int((target - size) / (size / added) / 2)) if added else 1
        for _ in range(batch):
            if added == len(histories):
                histories.append(next(walks))
            structure.add_history(histories[added])
            added += 1


# -- measure 1 ----------------------------------------------------------------------------------
#: The goal of ``update_time``.
UPDATE_TIME_GOAL = Goal("F-EST/EST update time (every case)", "<=", 1.6,
                        lambda measure: [row["ratio"] for row in measure.values()])


def measure_update_time(config: Config, profile: io.TextIOBase) -> dict[str, Any]:
    """F-EST / EST UPDATE-TREE time on taxi and room, both decay schedules.

    The episodes are recorded once from the EST learner (LEARNER_SETTINGS, ``config.seed``),
    then replayed into fresh structures at each repetition, for ``decay_every="episode"`` and
    ``"history"``. Each structure runs at its fastest implementation: every decay of
    ``config.fastest_of`` is timed (all interleaved) and the one with the smaller median is
    compared. ``seconds`` holds every median. The compared replays are profiled with cProfile
    into ``profile`` (top entries by own time and by cumulative time).
    """
    out: dict[str, Any] = {}
    for domain in ("taxi", "room"):
        env = make(domain)
        episodes = _learner_episodes(domain, "est", config.update_episodes, config.seed)
        builders = _structures(env.variables)
        for schedule in ("episode", "history"):
            settings = LEARNER_SETTINGS.replace(decay_every=schedule)
            makers = {f"{name}/{mode}": _replay_maker(build, mode, episodes, settings)
                      for name, build in builders.items() for mode in config.fastest_of}
            times = interleaved(makers, config.repeats)
            modes = {name: min(config.fastest_of,
                                key=lambda d, n=name: statistics.median(times[f"{n}/{d}"]))
                      for name in builders}
            fest_times, est_times = times[f"fest/{modes['fest']}"], times[f"est/{modes['est']}"]
            out[f"{domain}/{schedule}"] = {
                "ratio": paired_ratio(fest_times, est_times),
                "seconds_a": statistics.median(fest_times),
                "seconds_b": statistics.median(est_times), "decay_mode": modes,
                "seconds": {key: statistics.median(t) for key, t in times.items()},
                "episodes": len(episodes), "steps": sum(len(h) for h in episodes)}
            for name, mode in modes.items():
                profiler = cProfile.Profile()
                profiler.runcall(makers[f"{name}/{mode}"]())
                write_profile(profile, f"{name} UPDATE-TREE on {domain}, decay_every="
                                        f"{schedule!r}, decay_mode={mode}, "
                                        f"{len(episodes)} episodes", profiler)
            _write_objects(profile, f"{domain}/{schedule}", out[f"{domain}/{schedule}"],
                           {name: _kept_objects(build, modes[name], episodes, settings)
                            for name, build in builders.items()})
    return out


def _kept_objects(build: Builder, mode: str, episodes: list[History],
                  settings: Settings) -> tuple[int, int]:
    """(memory blocks the structure holds after the replay, its units), by tracemalloc."""
    gc.collect()
    tracemalloc.start()
    try:
        structure = build(settings, mode)
        _replay(structure, episodes, settings)()
        gc.collect()
        blocks = sum(stat.count for stat in tracemalloc.take_snapshot().statistics("filename"))
    finally:
        tracemalloc.stop()
    return blocks, int(structure.size())


def _write_objects(stream: io.TextIOBase, case: str, row: Mapping[str, Any],
                   kept: Mapping[str, tuple[int, int]]) -> None:
    """Why F-EST/EST update time is what it is: the objects each structure makes and keeps.

    Both structures touch one psi and one xi per stored step (the same lazy clocks); what
    differs is what a new item costs: an EST node is a node and a tuple, an F-EST graph
    node a graph, a graph node, its entry dict and an entry (Python objects, each
    allocated, initialised and later scanned by the collector).
    """
    (fest_blocks, fest_units), (est_blocks, est_units) = kept["fest"], kept["est"]
    stream.write(
        f"\n### {case}: F-EST/EST update time {row['ratio']:.2f} (goal {UPDATE_TIME_GOAL.bound:g})"
        f"; objects kept after the replay (tracemalloc blocks) F-EST {fest_blocks}, EST "
        f"{est_blocks}: {fest_blocks / max(est_blocks, 1):.2f}x, for "
        f"{fest_units / max(est_units, 1):.2f}x the units. Both touch one psi and one xi per "
        "stored step through the same lazy clocks; F-EST also walks a difference graph per "
        "step and makes several Python objects per new item (graph, graph node, its entry "
        "dict, entry, dependant record) where EST makes one or two (node, tuple): the time "
        "above 1 follows the objects made, which only a layout without an object per item "
        "(struct of arrays) would remove.\n")


def _replay_maker(build: Builder, mode: str, episodes: list[History],
                  settings: Settings) -> Callable[[], Callable[[], None]]:
    """A maker (:func:`interleaved`): a fresh structure, then the replay of ``episodes``."""
    return lambda: _replay(build(settings, mode), episodes, settings)


# -- measure 2 ----------------------------------------------------------------------------------
def _lazy_growth(measure: Mapping[str, Any]) -> list[float | None]:
    """Per structure: lazy ``update()`` seconds at the largest size / at the smallest."""
    by_name: dict[str, list[tuple[int, float | None]]] = {}
    for key, row in measure.items():
        name, target = key.split("/")
        by_name.setdefault(name, []).append((int(target), row["lazy_seconds"]))
    out: list[float | None] = []
    for rows in by_name.values():
        (_, smallest), *_, (_, largest) = sorted(rows)
        out.append(None if smallest is None or largest is None else largest / smallest)
    return out


#: The goal of ``lazy_decay`` (lazy flat in size): at 1e5 / at 1e3 stored units, full size.
LAZY_DECAY_GOAL = Goal("lazy update time at the largest / at the smallest size (each structure)",
                       "<=", 2, _lazy_growth)


#: ``update()`` calls per timed call of ``lazy_decay`` (one lazy update is about a
#: microsecond, too short to time alone).
LAZY_UPDATES = 10


def _updates(structure: Any) -> Callable[[], None]:
    def call() -> None:
        for _ in range(LAZY_UPDATES):
            structure.update()
    return call


def measure_lazy_decay(config: Config) -> dict[str, Any]:
    """Lazy / eager ``update()`` time at the sizes of ``config.lazy_sizes`` (units).

    For each structure and size, random-walk histories of taxi (50 steps, seeded) are added
    until ``size()`` reaches the size; the same histories build the lazy twin. Each
    repetition times :data:`LAZY_UPDATES` calls of ``update()`` of each, reported per call
    (Table 4.1's decays: a value of 1 survives 89 updates of psi, so the repetitions prune
    nothing and every one sees the same size). With ``config.decay_mode == "eager"`` only the
    eager time is measured and the ratio is None.
    """
    env = make("taxi")
    out: dict[str, Any] = {}
    for name, build in _structures(env.variables).items():
        for target in config.lazy_sizes:
            rng = np.random.default_rng([config.seed, target])
            histories: list[History] = []
            built = {}
            for mode in config.compared_modes:
                built[mode] = build(Settings(), mode)
                _grow(built[mode], histories, _random_walks(env, rng, 50), target)
            times = interleaved({d: (lambda s=s: _updates(s)) for d, s in built.items()},
                                config.repeats)
            times = {d: [t / LAZY_UPDATES for t in ts] for d, ts in times.items()}
            row: dict[str, Any] = {"size": int(built["eager"].size()),
                                   "eager_seconds": statistics.median(times["eager"]),
                                   "lazy_seconds": None, "ratio": None}
            if "lazy" in built:
                row.update(lazy_seconds=statistics.median(times["lazy"]),
                           ratio=paired_ratio(times["lazy"], times["eager"]))
            out[f"{name}/{target}"] = row
    return out


# -- measure 3 ----------------------------------------------------------------------------------
def _largest_k(measure: Mapping[str, Any]) -> Mapping[str, Any]:
    return measure[max(measure, key=lambda key: int(key.split("=")[1]))]


#: The goal of ``size_distractors`` (units, the thesis' measure): EST over F-EST with
#: delta-coded starts at the largest k, on both workloads.
SIZE_DISTRACTORS_GOAL = Goal(
    "EST/F-EST (delta starts) size in units at the largest k, near-optimal and Q(0) episodes",
    ">=", 10, lambda measure: [_largest_k(measure)["ratio_units_delta"],
                              _largest_k(measure).get("q_learner", {}).get("ratio_units_delta")])


def policy_episodes(env: Any, episodes: int, max_steps: int, epsilon: float,
                    seed: int) -> list[History]:
    """Terminated episodes (<= ``max_steps``) of the base domain's optimal policy, epsilon-greedy.

    The policy acts on the base part of the state only; its random choices come from a
    Generator of its own, so the base trajectories are the same for every k.

    Parameters
    ----------
    env : DistractorsEnv
        A distractors environment (it has ``base_env``, whose model value iteration solves).
    episodes : int
        How many terminated episodes to return.
    max_steps : int
        Episodes longer than this are dropped (as the learner drops truncated ones).
    epsilon : float
        Probability of a uniformly random action at each step.
    seed : int
        Seeds the first reset and the policy's Generator.

    Returns
    -------
    list of History

    Examples
    --------
    >>> env = make("distractors", k=2)
    >>> episodes = policy_episodes(env, 2, 50, 0.1, seed=0)
    >>> len(episodes), all(env.is_terminal(h.states[-1]) and len(h) <= 50 for h in episodes)
    (2, True)
    """
    base = env.base_env
    policy = value_iteration(base.to_mdp()).policy
    n, n_actions = len(base.variables), len(env.actions)
    rng = np.random.default_rng(seed)
    out = []
    s, _ = env.reset(seed=seed)
    while len(out) < episodes:
        states, actions, rewards = [s], [], []
        for _ in range(max_steps):
            if rng.random() < epsilon:
                a = int(rng.integers(n_actions))
            else:
                a = int(policy[base.state_index(s[:n])])
            s, r, terminated, _, _ = env.step(a)
            states.append(s)
            actions.append(a)
            rewards.append(r)
            if terminated:
                out.append(History(states, actions, rewards))
                break
        s, _ = env.reset()
    return out


def _delta(variables: Any) -> Builder:
    """F-EST (mode "thesis") with delta-coded start states over ``variables``."""
    return lambda settings, mode: FactoredEST(settings, mode="thesis", variables=variables,
                                               decay_mode=mode, starts="delta")


def _sizes(builders: Mapping[str, Builder], episodes: list[History], settings: Settings,
           mode: str, deep: bool = True) -> dict[str, Any]:
    """Units (after each episode and at the end) of each structure fed UPDATE-TREE on
    ``episodes``, with ``deep`` its parts and deep bytes; ``ratio_units``/``ratio_bytes``: EST
    over F-EST, ``..._delta``: EST over F-EST with delta-coded starts (for the builders
    given)."""
    row: dict[str, Any] = {}
    for name, build in builders.items():
        structure = build(settings, mode)
        growth = []
        for h in episodes:
            update_tree(structure, h, settings)
            growth.append(int(structure.size()))
        row[f"{name}_units"] = int(structure.size())
        row[f"{name}_growth"] = growth
        if deep:
            row[f"{name}_detail"] = structure.size(detail=True)
            row[f"{name}_bytes"] = deep_sizeof(structure, skip=(Settings, Variable))
    for suffix, name in (("", "fest"), ("_delta", "fest-delta")):
        if name in builders:
            row[f"ratio_units{suffix}"] = row["est_units"] / max(row[f"{name}_units"], 1)
            if deep:
                row[f"ratio_bytes{suffix}"] = row["est_bytes"] / max(row[f"{name}_bytes"], 1)
    return row


def measure_size_distractors(config: Config) -> dict[str, Any]:
    """EST / F-EST size (units and deep bytes) on distractors (base taxi) for each k.

    EST, F-EST and F-EST with delta-coded starts (``fest-delta``) get UPDATE-TREE (Table 4.1
    settings, ``max_steps`` capped) on the same episodes: the taxi optimal policy with the
    thesis epsilon (0.1) of random actions, episodes over the cap dropped as the learner drops
    truncated ones. The structures measured are built with ``config.built_mode``.
    ``<name>_growth`` is the size after each episode; ``update`` holds, per
    ``"<name>/<decay>"``, the median UPDATE-TREE seconds of the whole replay and of each
    episode (:func:`_replay_laps`, EST and F-EST). At the largest k, ``q_learner`` holds the
    units of EST and of F-EST with delta-coded starts for the first
    ``config.q_workload_episodes`` terminated episodes of a Q(0) learner (Table 4.1 with
    ``lambda_=0``, ``max_steps=config.agent_max_steps``): long, exploratory episodes (about
    10^8 EST units at k = 128: no deep bytes there, they would take minutes to count); none
    when ``config.q_workload_episodes`` is 0 (the goal is then n/a).
    """
    settings = Settings(max_steps=config.size_max_steps)
    out: dict[str, Any] = {}
    largest = max(config.distractor_ks)
    for k in config.distractor_ks:
        env = make("distractors", base="taxi", k=k)
        episodes = policy_episodes(env, config.size_episodes, config.size_max_steps,
                                   settings.epsilon, config.seed)
        builders = _structures(env.variables)
        sized = {**builders, "fest-delta": _delta(env.variables)}
        row: dict[str, Any] = {"episodes": len(episodes),
                               "steps": sum(len(h) for h in episodes),
                               **_sizes(sized, episodes, settings, config.built_mode)}
        row["update"] = _replay_laps(builders, episodes, settings, config)
        if k == largest and config.q_workload_episodes:
            learner_settings = LEARNER_SETTINGS.replace(max_steps=config.agent_max_steps)
            q_episodes = _learner_episodes(("distractors", {"base": "taxi", "k": k}), "q",
                                           config.q_workload_episodes, config.seed,
                                           learner_settings)
            row["q_learner"] = {"episodes": len(q_episodes),
                                "steps": sum(len(h) for h in q_episodes),
                                **_sizes({n: sized[n] for n in ("est", "fest-delta")},
                                         q_episodes, learner_settings, config.built_mode,
                                         deep=False)}
        out[f"k={k}"] = row
    return out


def _replay_laps(builders: Mapping[str, Builder], episodes: list[History],
                 settings: Settings, config: Config) -> dict[str, dict[str, Any]]:
    """Median UPDATE-TREE seconds of replaying ``episodes``, in total and per episode.

    ``config.lap_repeats`` timed calls per structure and decay of ``config.compared_modes``,
    interleaved; each call replays every episode into a fresh structure and records the time
    of each episode's UPDATE-TREE (the clock read between episodes costs well under a
    microsecond).
    """
    laps: dict[str, list[list[float]]] = {}

    def maker(key: str, build: Builder, mode: str) -> Callable[[], Callable[[], None]]:
        def prepare() -> Callable[[], None]:
            structure = build(settings, mode)

            def call() -> None:
                times = []
                for h in episodes:
                    begin = time.perf_counter()
                    update_tree(structure, h, settings)
                    times.append(time.perf_counter() - begin)
                laps.setdefault(key, []).append(times)
            return call
        return prepare
    makers = {f"{name}/{mode}": maker(f"{name}/{mode}", build, mode)
              for name, build in builders.items() for mode in config.compared_modes}
    totals = interleaved(makers, config.lap_repeats)
    return {key: {"seconds": statistics.median(totals[key]), "episode_seconds": [
        statistics.median(column) for column in zip(*laps[key], strict=True)]} for key in makers}


# -- footprints: bytes against units ----------------------------------------------------------
#: The domains of ``bytes_vs_units`` (options of ``fest.make``), and of ``bytes_per_unit``.
FOOTPRINT_DOMAINS: dict[str, tuple[str, dict[str, Any]]] = {
    "coffee": ("coffee", {}), "taxi": ("taxi", {}), "room": ("room", {}),
    "distractors": ("distractors", {"base": "taxi", "k": 8})}
PER_UNIT_DOMAINS = ("taxi", "room")


def _footprints(config: Config, domains: Iterable[str],
                kept: dict[str, Any] | None = None) -> dict[str, Any]:
    """Units and deep bytes of EST and F-EST after the same episodes, per domain.

    The episodes are those of an EST learner ("working" reading, ``config.footprint_episodes``
    episodes, ``config.seed``); on distractors, whose first learner episodes are thousands of
    distinct states long (minutes of UPDATE-TREE), those of measure 3 (the epsilon-greedy
    optimal taxi policy, ``config.size_episodes`` episodes of at most
    ``config.size_max_steps`` steps). Each structure gets UPDATE-TREE on them with the
    learners' default decay (lazy) and, for comparison, eager decay. Next to the deep bytes,
    ``packed_bytes`` is the ``nbytes`` of the structure's packed copy
    (:mod:`fest.structures.packed`: the same items in flat arrays) and ``ratio/<decay>``
    holds F-EST/EST in units, deep bytes and packed bytes. ``kept`` receives the structures,
    by ``"<domain>/<name>/<decay>"``.
    """
    settings = READINGS["working"].replace(max_steps=config.agent_max_steps)
    out: dict[str, Any] = {}
    for key in domains:
        name, options = FOOTPRINT_DOMAINS[key]
        env = make(name, **options)
        if name == "distractors":
            episodes = policy_episodes(env, config.size_episodes, config.size_max_steps,
                                       settings.epsilon, config.seed)
        else:
            episodes = _learner_episodes((name, options), "est", config.footprint_episodes,
                                         config.seed, settings)
        variables = env.variables
        row: dict[str, Any] = {"episodes": len(episodes), "steps": sum(map(len, episodes))}
        for mode in DECAY_MODES:
            for structure_name, build in _structures(variables).items():
                structure = build(settings, mode)
                for h in episodes:
                    update_tree(structure, h, settings)
                units = structure.size()
                bytes_ = structure.memory_bytes()
                packed = structure.pack().nbytes
                if kept is not None:
                    kept[f"{key}/{structure_name}/{mode}"] = structure
                row[f"{structure_name}/{mode}"] = {
                    "units": units, "bytes": bytes_, "bytes_per_unit": _per(bytes_, units),
                    "packed_bytes": packed, "packed_bytes_per_unit": _per(packed, units)}
            est, fest = row[f"est/{mode}"], row[f"fest/{mode}"]
            ratio = row[f"ratio/{mode}"] = {
                "units": _per(fest["units"], est["units"]),
                "bytes": fest["bytes"] / max(est["bytes"], 1),
                "packed_bytes": fest["packed_bytes"] / max(est["packed_bytes"], 1)}
            for what in ("bytes", "packed_bytes"):
                ratio[f"{what}_over_units"] = None if not ratio["units"] else \
                    ratio[what] / ratio["units"]
        out[key] = row
    return out


def _per(amount: float, units: int) -> float | None:
    """``amount / units``; None (n/a) when a structure holds no units (pruned empty)."""
    return amount / units if units else None


#: The goal of ``bytes_per_unit`` (the learners' default decay, lazy): on what is stored, the
#: packed copy (the live structures' deep bytes are printed next to it).
BYTES_PER_UNIT_GOAL = Goal("packed bytes per unit, EST and F-EST, lazy decay", "<=", BYTES_GOAL,
                           lambda measure: [row[f"{n}/lazy"]["packed_bytes_per_unit"]
                                           for row in measure.values() for n in ("est", "fest")])


def measure_bytes_per_unit(config: Config, profile: io.TextIOBase) -> dict[str, Any]:
    """Packed and deep bytes per unit of EST and F-EST on taxi and room (:func:`_footprints`).

    Where the bytes go, and what a struct-of-arrays layout of the same items would take,
    goes to ``profile`` (:func:`fest.bench.bytes.write_bytes_profile`).
    """
    kept: dict[str, Any] = {}
    measure = _footprints(config, PER_UNIT_DOMAINS, kept)
    write_bytes_profile(profile, kept)
    return measure


#: The goal of ``bytes_vs_units``: |(F-EST/EST in packed bytes) / (F-EST/EST in units) - 1|
#: (the ratio in deep bytes is printed next to it).
BYTES_VS_UNITS_GOAL = Goal(
    "|(F-EST/EST packed bytes) / (F-EST/EST units) - 1|, lazy decay", "<=", RATIO_TOLERANCE,
    lambda measure: [None if (r := row["ratio/lazy"]["packed_bytes_over_units"]) is None
                     else abs(r - 1) for row in measure.values()])


def measure_bytes_vs_units(config: Config) -> dict[str, Any]:
    """F-EST/EST in packed and in deep bytes against F-EST/EST in units, on coffee, taxi,
    room and distractors (k = 8) (:func:`_footprints`)."""
    return _footprints(config, FOOTPRINT_DOMAINS)
