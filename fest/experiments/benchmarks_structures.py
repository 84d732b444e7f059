"""Figures 1-3 of ``fest bench``: update time and size of the sequence structures.

``update_time`` replays recorded learner episodes into EST and F-EST (Alg. 5), ``lazy_decay``
times one ``update()`` of each decay at growing sizes, ``size_distractors`` feeds both
structures the same episodes of distractors with more and more irrelevant variables. Each
figure's goal is the constant next to it.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import statistics
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from fest.domains import make
from fest.experiments.benchmarks_base import LEARNER_SETTINGS, Config, Goal
from fest.experiments.timing import deep_sizeof, interleaved, paired_ratio
from fest.learning.agents import make_learner
from fest.models.dp import value_iteration
from fest.models.factored import Variable
from fest.settings import Settings
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History

__all__ = ["LAZY_DECAY_GOAL", "SIZE_DISTRACTORS_GOAL", "UPDATE_TIME_GOAL", "figure_lazy_decay",
           "figure_size_distractors", "figure_update_time", "policy_episodes"]

#: A structure the figures build: ``(settings, decay) -> structure``.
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


def _learner_episodes(domain: str, method: str, episodes: int, seed: int) -> list[History]:
    """The terminated episodes of one learning run (LEARNER_SETTINGS), as Histories."""
    env = _Recorder(make(domain))
    learner = make_learner(method, env, LEARNER_SETTINGS, np.random.default_rng(seed))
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
    return {"est": lambda settings, decay: ExtendedSequenceTree(settings, decay=decay),
            "fest": lambda settings, decay: FactoredEST(settings, mode="thesis",
                                                        variables=variables, decay=decay)}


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


# -- figure 1 ----------------------------------------------------------------------------------
#: The goal of ``update_time``.
UPDATE_TIME_GOAL = Goal("F-EST/EST update time (every case)", "<=", 1.6,
                        lambda figure: [row["ratio"] for row in figure.values()])


def figure_update_time(config: Config, profile: io.TextIOBase) -> dict[str, Any]:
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
            makers = {f"{name}/{decay}": _replay_maker(build, decay, episodes, settings)
                      for name, build in builders.items() for decay in config.fastest_of}
            times = interleaved(makers, config.repeats)
            decays = {name: min(config.fastest_of,
                                key=lambda d, n=name: statistics.median(times[f"{n}/{d}"]))
                      for name in builders}
            fest_times, est_times = times[f"fest/{decays['fest']}"], times[f"est/{decays['est']}"]
            out[f"{domain}/{schedule}"] = {
                "ratio": paired_ratio(fest_times, est_times),
                "seconds_a": statistics.median(fest_times),
                "seconds_b": statistics.median(est_times), "decay": decays,
                "seconds": {key: statistics.median(t) for key, t in times.items()},
                "episodes": len(episodes), "steps": sum(len(h) for h in episodes)}
            for name, decay in decays.items():
                profiler = cProfile.Profile()
                profiler.runcall(makers[f"{name}/{decay}"]())
                _write_profile(profile, f"{name} UPDATE-TREE on {domain}, decay_every="
                                        f"{schedule!r}, decay={decay}, "
                                        f"{len(episodes)} episodes", profiler)
    return out


def _replay_maker(build: Builder, decay: str, episodes: list[History],
                  settings: Settings) -> Callable[[], Callable[[], None]]:
    """A maker (:func:`interleaved`): a fresh structure, then the replay of ``episodes``."""
    return lambda: _replay(build(settings, decay), episodes, settings)


def _write_profile(stream: io.TextIOBase, title: str, profiler: cProfile.Profile,
                   top: int = 15) -> None:
    stream.write(f"\n=== {title} ===\n")
    for key in ("tottime", "cumulative"):
        stats = pstats.Stats(profiler, stream=stream)
        stats.strip_dirs().sort_stats(key).print_stats(top)


# -- figure 2 ----------------------------------------------------------------------------------
def _lazy_growth(figure: Mapping[str, Any]) -> list[float | None]:
    """Per structure: lazy ``update()`` seconds at the largest size / at the smallest."""
    by_name: dict[str, list[tuple[int, float | None]]] = {}
    for key, row in figure.items():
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


def figure_lazy_decay(config: Config) -> dict[str, Any]:
    """Lazy / eager ``update()`` time at the sizes of ``config.lazy_sizes`` (units).

    For each structure and size, random-walk histories of taxi (50 steps, seeded) are added
    until ``size()`` reaches the size; the same histories build the lazy twin. Each
    repetition times one ``update()`` of each (the psi of a new edge is 1, so a few decays
    prune nothing: every repetition sees the same size). With ``config.decay == "eager"``
    only the eager time is measured and the ratio is None.
    """
    env = make("taxi")
    out: dict[str, Any] = {}
    for name, build in _structures(env.variables).items():
        for target in config.lazy_sizes:
            rng = np.random.default_rng([config.seed, target])
            histories: list[History] = []
            built = {}
            for decay in config.compared_decays:
                built[decay] = build(Settings(), decay)
                _grow(built[decay], histories, _random_walks(env, rng, 50), target)
            times = interleaved({d: (lambda s=s: s.update) for d, s in built.items()},
                                config.repeats)
            row: dict[str, Any] = {"size": int(built["eager"].size()),
                                   "eager_seconds": statistics.median(times["eager"]),
                                   "lazy_seconds": None, "ratio": None}
            if "lazy" in built:
                row.update(lazy_seconds=statistics.median(times["lazy"]),
                           ratio=paired_ratio(times["lazy"], times["eager"]))
            out[f"{name}/{target}"] = row
    return out


# -- figure 3 ----------------------------------------------------------------------------------
#: The goal of ``size_distractors`` (units, the thesis' measure).
SIZE_DISTRACTORS_GOAL = Goal("EST/F-EST size in units (every k)", ">=", 1,
                             lambda figure: [row["ratio_units"] for row in figure.values()])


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


def figure_size_distractors(config: Config) -> dict[str, Any]:
    """EST / F-EST size (units and deep bytes) on distractors (base taxi) for each k.

    Both structures get UPDATE-TREE (Table 4.1 settings, ``max_steps`` capped) on the same
    episodes: the taxi optimal policy with the thesis epsilon (0.1) of random actions, episodes
    over the cap dropped as the learner drops truncated ones. The structures measured are
    built with ``config.built_decay``. ``<name>_growth`` is the size after each episode;
    ``update`` holds, per ``"<name>/<decay>"``, the median UPDATE-TREE seconds of the whole
    replay and of each episode (:func:`_replay_laps`).
    """
    settings = Settings(max_steps=config.size_max_steps)
    out: dict[str, Any] = {}
    for k in config.distractor_ks:
        env = make("distractors", base="taxi", k=k)
        episodes = policy_episodes(env, config.size_episodes, config.size_max_steps,
                                   settings.epsilon, config.seed)
        row: dict[str, Any] = {"episodes": len(episodes),
                               "steps": sum(len(h) for h in episodes)}
        builders = _structures(env.variables)
        for name, build in builders.items():
            structure = build(settings, config.built_decay)
            growth = []
            for h in episodes:
                update_tree(structure, h, settings)
                growth.append(int(structure.size()))
            row[f"{name}_units"] = int(structure.size())
            row[f"{name}_growth"] = growth
            row[f"{name}_detail"] = structure.size(detail=True)
            row[f"{name}_bytes"] = deep_sizeof(structure, skip=(Settings, Variable))
        row["ratio_units"] = row["est_units"] / max(row["fest_units"], 1)
        row["ratio_bytes"] = row["est_bytes"] / max(row["fest_bytes"], 1)
        row["update"] = _replay_laps(builders, episodes, settings, config)
        out[f"k={k}"] = row
    return out


def _replay_laps(builders: Mapping[str, Builder], episodes: list[History],
                 settings: Settings, config: Config) -> dict[str, dict[str, Any]]:
    """Median UPDATE-TREE seconds of replaying ``episodes``, in total and per episode.

    ``config.lap_repeats`` timed calls per structure and decay of ``config.compared_decays``,
    interleaved; each call replays every episode into a fresh structure and records the time
    of each episode's UPDATE-TREE (the clock read between episodes costs well under a
    microsecond).
    """
    laps: dict[str, list[list[float]]] = {}

    def maker(key: str, build: Builder, decay: str) -> Callable[[], Callable[[], None]]:
        def prepare() -> Callable[[], None]:
            structure = build(settings, decay)

            def call() -> None:
                times = []
                for h in episodes:
                    begin = time.perf_counter()
                    update_tree(structure, h, settings)
                    times.append(time.perf_counter() - begin)
                laps.setdefault(key, []).append(times)
            return call
        return prepare
    makers = {f"{name}/{decay}": maker(f"{name}/{decay}", build, decay)
              for name, build in builders.items() for decay in config.compared_decays}
    totals = interleaved(makers, config.lap_repeats)
    return {key: {"seconds": statistics.median(totals[key]), "episode_seconds": [
        statistics.median(column) for column in zip(*laps[key], strict=True)]} for key in makers}
