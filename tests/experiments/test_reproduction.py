"""The plan of the Chapter 4 reproduction (fest.experiments.reproduction): its jobs, and the
separation of the sizes' folders."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fest
from fest.errors import InvalidSettingsError
from fest.experiments import reproduction as P
from fest.learning.methods import make_learner
from fest.settings import READINGS


def test_plans_and_jobs() -> None:
    quick = P.PLANS["quick"]
    assert (quick.runs, quick.episodes) == (10, 50) and P.PLANS["full"].runs == 100
    assert quick.settings("literal").max_steps == 300
    assert quick.settings("working") == READINGS["working"]
    assert P.Plan(runs=100, episodes=50, seed=3).size == "full"
    jobs = P.plan_jobs(quick, ["coffee", "taxi-loc"], ["literal"])
    assert [(j.domain, j.method, j.settings.max_steps, j.runs) for j in jobs] == [
        ("coffee", m, 300, 10) for m in ("q", "est", "fest")] + [
        ("taxi-loc", m, 300, 10) for m in ("q", "est", "fest", "hexq")] + [
        (d, m, 300, 2) for d in ("coffee", "taxi-loc") for m in ("spiti", "texdyna")]
    # SPITI and TeXDYNA read only what the readings share: they run under one of them
    both = P.plan_jobs(quick, ["coffee"], ["literal", "working"])
    assert [(j.reading, j.method) for j in both if j.method in P.STRUCTURE_METHODS] == [
        ("working", "spiti"), ("working", "texdyna")]
    used = {name: {getattr(READINGS[r], name) for r in READINGS}
            for name in ("epsilon", "gamma", "max_steps")}
    assert all(len(values) == 1 for values in used.values()), used
    assert P.Plan(runs=10, episodes=50, max_steps={"literal": 300}).size == "custom"
    with pytest.raises(InvalidSettingsError, match="runs"):
        P.Plan(runs=0, episodes=5)
    with pytest.raises(InvalidSettingsError, match="reading"):
        quick.settings("nosuch")


def test_check_separate_refuses_crossing_sizes(tmp_path) -> None:
    P.check_separate("full", [tmp_path / "data/results/full", tmp_path / "docs/claims.md"])
    for size, other in (("quick", "full"), ("full", "quick"), ("custom", "full")):
        with pytest.raises(InvalidSettingsError, match=other):
            P.check_separate(size, [tmp_path / "data" / "results" / other])


def test_expected_seconds_come_from_the_last_run_of_the_same_jobs(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(P.os, "cpu_count", lambda: 4)
    plan = P.Plan(runs=2, episodes=3)
    jobs = P.plan_jobs(plan, ["coffee"], ["working"])
    assert P.expected_seconds(plan, jobs, 2, tmp_path) is None  # nothing measured yet
    meta = {"size": "custom", "runs": 2, "structure_runs": None, "experiments_seconds": 120.0,
            "workers": 1, "jobs": P.job_labels(jobs)}
    (tmp_path / P.META_FILE).write_text(json.dumps(meta))
    seconds, source = P.expected_seconds(plan, jobs, 2, tmp_path)
    assert seconds == 60.0 and str(tmp_path.as_posix()) in source
    assert P.expected_seconds(plan, jobs, 1, tmp_path)[0] == 120.0
    # other jobs, or as many runs, measured nothing comparable
    assert P.expected_seconds(plan, jobs[:1], 2, tmp_path) is None
    assert P.expected_seconds(P.Plan(runs=3, episodes=3), jobs, 2, tmp_path) is None
    assert P.expected_seconds(P.Plan(runs=2, episodes=3, structure_runs=1), jobs, 2,
                              tmp_path) is None
    # the quick plan's own jobs fall back on the reference, scaled by the workers
    quick = P.PLANS["quick"]
    alone, _ = P.expected_seconds(quick, P.plan_jobs(quick), 1, tmp_path)
    pair, source = P.expected_seconds(quick, P.plan_jobs(quick), 2, tmp_path)
    assert alone == 2 * pair == P.QUICK_REFERENCE["seconds"] * 2 and "measured" in source


@pytest.mark.parametrize("method", ["spiti", "texdyna"])
def test_structure_learners_run_alike_under_every_reading(method) -> None:
    """Why the plan runs SPITI and TeXDYNA under one reading only."""
    steps = {}
    for reading, settings in READINGS.items():
        learner = make_learner(method, fest.make("coffee"), settings, np.random.default_rng(5))
        steps[reading] = [learner.run_episode(seed=1 if e == 0 else None).steps
                          for e in range(4)]
    assert len({tuple(s) for s in steps.values()}) == 1, steps
