"""One learner contract over every method (fest.learning.methods, fest.learning.episode.Learner).

Every method of ``METHODS`` is made by ``make_learner`` on every domain a reproduction plan
runs it on, and its learner must: satisfy the ``Learner`` protocol; be made again as
``type(learner)(env, settings, rng)``; give the same episode for the same seed; and, with
``run_episode(learn=False)``, act without changing anything it learned.
"""

from __future__ import annotations

import dataclasses
import importlib
import json

import numpy as np
import pytest

import fest
from fest.experiments.reproduction import (
    BASE_METHODS,
    CHAPTER4_DOMAINS,
    STRUCTURE_DOMAINS,
    STRUCTURE_METHODS,
)
from fest.experiments.runs import TIMING_COLUMNS
from fest.learning import (
    METHODS,
    EpisodeResult,
    Learner,
    SequenceLearner,
    make_learner,
    make_structure,
)
from fest.learning.hexq import HEXQ, HEXQError
from fest.learning.spiti import SPITI
from fest.serialize import to_dict
from fest.settings import READINGS

#: Episodes end within this many steps here: the contract, not the learning, is under test.
MAX_STEPS = 60
SETTINGS = READINGS["working"].replace(max_steps=MAX_STEPS)


def _planned() -> list[tuple[str, str]]:
    """(method, domain) for every domain a plan runs each method on; the other methods
    (fest-exact, fest-delta) on the Chapter 4 domains, as the notebooks run them."""
    pairs = [(m, d) for d in CHAPTER4_DOMAINS for m in BASE_METHODS]
    pairs += [("hexq", "taxi-loc")]
    pairs += [(m, d) for d in STRUCTURE_DOMAINS for m in STRUCTURE_METHODS]
    pairs += [(m, d) for d in ("coffee", "taxi", "room") for m in ("fest-exact", "fest-delta")]
    assert {m for m, _ in pairs} == set(METHODS)
    return pairs


PLANNED = _planned()


def _learned(learner: Learner) -> str:
    """Everything a learner has learned, as text (two equal texts: nothing changed)."""
    if isinstance(learner, SequenceLearner):  # a row read for the first time is zeros: unlearned
        table = learner.q.Q
        state = {"q": {str(s): table[s].tolist() for s in sorted(table.table)
                       if np.any(table[s])},
                 "traces": to_dict(learner.q)["traces"],
                 "structure": None if learner.structure is None else to_dict(learner.structure)}
    elif isinstance(learner, HEXQ):
        state = {str(key): {str(ls): row.tolist() for ls, row in table.items()}
                 for key, table in learner.E.items()}
    else:
        assert isinstance(learner, SPITI)
        state = {"samples": learner.model.n_samples, "leaves": learner.model.n_leaves(),
                 "value": repr(learner.value),
                 "q": {a: repr(t) for a, t in learner.q_trees.items()},
                 "options": sorted(map(str, getattr(learner, "options", {})))}
    return json.dumps(state, sort_keys=True, default=str)


def _row(result: EpisodeResult) -> dict:
    return {k: v for k, v in dataclasses.asdict(result).items() if k not in TIMING_COLUMNS}


@pytest.mark.parametrize(("method", "domain"), PLANNED, ids=[f"{m}-{d}" for m, d in PLANNED])
def test_every_learner_keeps_the_contract(method: str, domain: str) -> None:
    learner = make_learner(method, domain, SETTINGS, np.random.default_rng(3))
    assert isinstance(learner, Learner)
    assert learner.settings == SETTINGS and isinstance(learner.rng, np.random.Generator)
    assert (learner.structure is not None) == (method not in ("q", "hexq", *STRUCTURE_METHODS))
    env = fest.make(domain)
    options = {"structure": make_structure(method, SETTINGS, env)} \
        if isinstance(learner, SequenceLearner) else {}
    again = type(learner)(env, SETTINGS, 3, **options)  # the one constructor shape
    first = learner.run_episode(seed=0)
    assert isinstance(first, EpisodeResult) and 0 < first.steps <= MAX_STEPS
    assert _row(again.run_episode(seed=0)) == _row(first)  # a seed and a Generator of it
    if learner.structure is not None:
        assert first.tree_size == learner.structure.size()


@pytest.mark.parametrize("method", sorted(METHODS))
def test_an_evaluation_episode_of_a_fresh_learner_changes_nothing(method: str) -> None:
    """Before any learning: HEXQ has no hierarchy to act with (discovering it is learning)
    and says so; every other learner acts on what it has, which is nothing, and keeps it."""
    learner = make_learner(method, "taxi-loc", SETTINGS, np.random.default_rng(2))
    if method == "hexq":
        with pytest.raises(HEXQError, match="learn=False"):
            learner.run_episode(seed=0, learn=False)
        assert learner.levels == []
        return
    before = _learned(learner)
    assert learner.run_episode(seed=0, learn=False).steps > 0
    assert _learned(learner) == before


@pytest.mark.parametrize(("method", "domain"), PLANNED, ids=[f"{m}-{d}" for m, d in PLANNED])
def test_an_evaluation_episode_changes_nothing_learned(method: str, domain: str) -> None:
    learner = make_learner(method, domain, SETTINGS, np.random.default_rng(5))
    for e in range(3):
        learner.run_episode(seed=0 if e == 0 else None)
    before = _learned(learner)
    result = learner.run_episode(learn=False)
    assert _learned(learner) == before
    assert result.steps > 0 and result.update_seconds == 0.0
    learner.run_episode()  # learning goes on from where it was


class _Recording:
    """An environment that records the actions it is given."""

    def __init__(self, env):
        self.env, self.actions_taken = env, []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, a):
        self.actions_taken.append(a)
        return self.env.step(a)


def test_evaluation_is_greedy_whatever_epsilon_says() -> None:
    """With epsilon 1 a learning episode acts at random; an evaluation episode takes the
    greedy action of Q at every step."""
    env = _Recording(fest.make("room"))
    learner = SequenceLearner(env, SETTINGS.replace(epsilon=1.0), rng=0)
    best = np.array([0.0, 0.0, 1.0, 0.0])
    learner.q.values = lambda s: best  # action 2 is greedy everywhere
    learner.run_episode(seed=0, learn=False)
    assert set(env.actions_taken) == {2}
    env.actions_taken.clear()
    learner.run_episode(seed=0)
    assert len(set(env.actions_taken)) > 1


#: Episodes of the finishing test, and its bound: the working reading's max_steps.
FINISH_EPISODES = 3
FINISH_SETTINGS = READINGS["working"]
#: Planned pairs whose finishing a stronger test checks (8 episodes or more, the working
#: reading, no episode truncated): ``(method, domain) -> (module, test)``, not run twice.
FINISHED_ELSEWHERE = {
    ("texdyna", "taxi"): ("test_spiti_texdyna",
                          "test_texdyna_finishes_every_episode_and_learns_the_optimum"),
    ("texdyna", "taxi-loc"): ("test_spiti_texdyna",
                              "test_texdyna_finishes_every_episode_and_learns_the_optimum"),
    ("spiti", "taxi"): ("test_spiti_texdyna",
                        "test_reproduction_run_9_on_taxi_finishes_every_episode"),
}
FINISHING = [p for p in PLANNED if p not in FINISHED_ELSEWHERE]


def test_the_finishing_tests_elsewhere_exist_and_run_those_pairs() -> None:
    for (method, domain), (module, name) in FINISHED_ELSEWHERE.items():
        assert (method, domain) in PLANNED
        test = getattr(importlib.import_module(f"tests.learning.{module}"), name)
        marks = getattr(test, "pytestmark", [])
        assert "slow" in {m.name for m in marks}, name
        values = {str(x) for m in marks if m.name == "parametrize" for v in m.args[1]
                  for x in (v if isinstance(v, tuple) else (v,))}
        assert method in values | {name.split("_")[1]} and domain in values | {"taxi"}, name


@pytest.mark.slow
@pytest.mark.parametrize(("method", "domain"), FINISHING, ids=[f"{m}-{d}" for m, d in FINISHING])
def test_every_learner_finishes_its_first_episodes(method: str, domain: str) -> None:
    """With the settings the plans run (max_steps 10,000) and a fixed seed, no episode of the
    first few reaches max_steps: the learner gets to the goal, it does not wander."""
    learner = make_learner(method, domain, FINISH_SETTINGS, np.random.default_rng(0))
    results = [learner.run_episode(seed=0 if e == 0 else None) for e in range(FINISH_EPISODES)]
    assert not any(r.truncated for r in results), [r.steps for r in results]
    assert all(r.steps < FINISH_SETTINGS.max_steps for r in results)
