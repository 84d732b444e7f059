"""Tests of fest.experiments.runs (run_one, factories, sweep) and fest.experiments.results (run
files)."""

from __future__ import annotations

import functools
import io
import json
import os
import subprocess
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor

import numpy as np
import pandas as pd
import pytest

import fest
from fest.errors import InvalidSettingsError, ResultsError, UnknownNameError
from fest.experiments import results
from fest.experiments import runs as experiments
from fest.experiments.reproduction import NOTEBOOK_RESULTS, PLANS
from fest.experiments.results import load_run_files, read_run, run_path, write_run
from fest.experiments.runs import (
    TIMING_COLUMNS,
    Job,
    ResultsFileWarning,
    grid,
    run,
    run_one,
    sweep,
)
from fest.learning.methods import make_env, make_learner
from fest.settings import READINGS, Settings
from tests.helpers import ROOT


def numbers(df: pd.DataFrame) -> pd.DataFrame:
    """Every column but the wall times ("same numbers": docs/internals.md#seeding)."""
    return df.drop(columns=list(TIMING_COLUMNS)).reset_index(drop=True)


class SerialExecutor(Executor):
    """Runs each task at submit, in this process: the simplest Executor there is."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


def small_grid(runs=3):
    return grid(["coffee", "example"], ["q", "est"], runs=runs, episodes=4, seed=1,
                readings=READINGS)


def reference(jobs):
    """The table a sweep must return, computed by the serial `run`, job by job."""
    parts = []
    for job in jobs:
        df = run(job.domain, job.method, job.runs, job.episodes, job.seed, job.settings,
                 job.domain_options, progress=False)
        df.insert(0, "method", job.method)
        df.insert(0, "options", results.options_slug(job.domain_options))
        df.insert(0, "domain", job.domain if isinstance(job.domain, str) else "?")
        df.insert(0, "reading", job.reading)
        parts.append(df)
    return pd.concat(parts, ignore_index=True)


# --- run_one, keep, factories -------------------------------------------------------------

def test_run_one_recomputes_any_run_alone():
    s = READINGS["working"]
    df, learners = run("coffee", "est", runs=3, episodes=5, seed=4, settings=s, progress=False,
                       keep=True)
    alone, learner = run_one("coffee", "est", run=2, episodes=5, seed=4, settings=s)
    assert numbers(alone).equals(numbers(df[df.run == 2]))
    assert len(learners) == 3
    for r, lrn in enumerate(learners):  # the kept learners are the final ones
        assert lrn.structure.size() == df[df.run == r].tree_size.iloc[-1]
    assert learner.structure.paths() == learners[2].structure.paths()
    assert learner.q.Q.table.keys() == learners[2].q.Q.table.keys()
    assert all(np.array_equal(learner.q.Q[k], learners[2].q.Q[k])
               for k in learner.q.Q.table)


@pytest.mark.parametrize("reading", ["working", "literal"])
def test_runs_reproduce_the_committed_notebook_results(reading):
    """The learners still take the steps, rewards and sizes the committed results hold.

    Notebook 09 and the claims read data/results/notebook/results.csv; recomputing the
    first episodes of run 1 (the second run: its env is made afresh) of every base method
    must give them again, at the file's 4 significant digits.
    """
    committed = pd.read_csv(NOTEBOOK_RESULTS, keep_default_na=False)
    plan = PLANS["quick"]
    columns = ["steps", "reward", "reward_per_step", "tree_size", "active_steps", "truncated"]
    for domain in ("coffee", "taxi", "room"):
        for method in ("q", "est", "fest"):
            stored = committed[(committed.reading == reading) & (committed.domain == domain)
                               & (committed.method == method) & (committed.run == 1)]
            got = run(domain, method, runs=2, episodes=6, seed=plan.seed,
                      settings=plan.settings(reading), progress=False)
            got = pd.read_csv(io.StringIO(got[got.run == 1].to_csv(index=False,
                                                                   float_format="%.4g")))
            pd.testing.assert_frame_equal(got[columns],
                                          stored[columns].head(6).reset_index(drop=True),
                                          check_dtype=False, obj=f"{method} on {domain}")


def room_factory(**options):
    return fest.make("room", **options)


def test_factory_is_seeded_by_the_env_name_and_gets_the_options():
    by_name = run("taxi", "q", runs=2, episodes=2, seed=0, progress=False,
                  domain_options={"step_reward": -1.0})
    by_factory = run(functools.partial(fest.make, "taxi"), "q", runs=2, episodes=2, seed=0,
                     progress=False, domain_options={"step_reward": -1.0})
    assert numbers(by_name).equals(numbers(by_factory))
    assert (by_name.reward < 0).any()  # the option reached the env
    assert make_env(room_factory).name == "room"
    assert make_learner("q", room_factory, Settings(), np.random.default_rng(0)).env.name == "room"
    assert make_learner("q", "coffee", Settings(), np.random.default_rng(0)).env.name == "coffee"


def test_factory_errors_name_the_problem():
    class Nameless:
        actions = ("a",)

        def reset(self, seed=None, options=None):
            return (0,), {}

        def step(self, a):
            return (0,), 0.0, True, False, {}

    with pytest.raises(InvalidSettingsError, match="has no name"):
        run(Nameless, "q", runs=1, episodes=1, seed=0, progress=False)
    with pytest.raises(InvalidSettingsError, match="returned 3"):
        make_env(lambda: 3)
    with pytest.raises(InvalidSettingsError, match="a domain name, a factory"):
        make_env(42)
    with pytest.raises(InvalidSettingsError, match="cannot be applied to an existing env"):
        make_env(fest.make("room"), {"gamma": 0.5})
    with pytest.raises(UnknownNameError, match="unknown domain 'tax'"):
        run("tax", "q", runs=1, episodes=1, seed=0, progress=False)


# --- sweep: equality with the serial reference, executors and worker counts --------------

def test_sweep_equals_serial_run_for_any_worker_count(tmp_path):
    jobs = small_grid()
    one = sweep(jobs, executor=ProcessPoolExecutor(1), out=tmp_path / "one", progress=False)
    two = sweep(jobs, out=tmp_path / "two", workers=2, progress=False)
    serial = sweep(jobs, executor=SerialExecutor(), out=tmp_path / "serial", progress=False)
    expected = numbers(reference(jobs))
    for table in (one, two, serial):
        assert list(table.columns) == [*results.KEY_COLUMNS, *results.COLUMNS]
        assert numbers(table).equals(expected)
    loaded = load_run_files(tmp_path / "two")  # every file of the folder, in path order
    key = [*results.KEY_COLUMNS, "run", "episode"]
    assert numbers(loaded.sort_values(key)).equals(numbers(two.sort_values(key)))


def test_sweep_on_a_dask_cluster_equals_the_local_sweep(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    jobs = small_grid(runs=2)
    local = sweep(jobs, out=tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(jobs, executor=client.get_executor(pure=False),
                       out=tmp_path / "dask", progress=False)
    assert numbers(remote).equals(numbers(local))


# --- resuming, corruption, mismatches --------------------------------------------------------

def test_killed_sweep_resumes_to_the_same_table(tmp_path):
    jobs = small_grid(runs=3)
    whole = sweep(jobs, executor=SerialExecutor(), out=tmp_path / "whole", progress=False)
    out = tmp_path / "resumed"
    # a "kill": only part of the grid finished (fewer runs, fewer jobs) ...
    sweep(small_grid(runs=2)[:5], executor=SerialExecutor(), out=out, progress=False)
    files = sorted(out.glob("*/*/*/run-*.json"))
    assert len(files) == 10
    files[0].unlink()  # ... one run file is missing, one truncated mid-write
    files[1].write_text(files[1].read_text()[:100])
    kept = {p: p.read_bytes() for p in files[2:]}
    with pytest.warns(ResultsFileWarning, match="corrupt"):
        resumed = sweep(jobs, executor=SerialExecutor(), out=out, progress=False)
    assert numbers(resumed).equals(numbers(whole))
    assert all(p.read_bytes() == b for p, b in kept.items())  # finished runs were skipped
    assert len(list(out.glob("*/*/*/run-*.json"))) == 24
    assert not list(out.rglob("*.tmp"))


def test_results_under_other_settings_are_never_mixed(tmp_path):
    job = Job("coffee", "q", runs=2, episodes=3, reading="mine")
    sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False)
    changed = Job("coffee", "q", runs=2, episodes=3, reading="mine",
                  settings=Settings(alpha=0.5))
    with pytest.raises(ResultsError, match=r"different settings\.alpha \(stored 0\.01, "
                                           r"requested 0\.5\)"):
        sweep([changed], executor=SerialExecutor(), out=tmp_path, progress=False)
    with pytest.raises(ResultsError, match="different episodes"):
        sweep([Job("coffee", "q", runs=2, episodes=4, reading="mine")],
              executor=SerialExecutor(), out=tmp_path, progress=False)
    with pytest.raises(InvalidSettingsError, match="different seed"):
        sweep([job, Job("coffee", "q", runs=2, episodes=3, seed=1, reading="mine")],
              executor=SerialExecutor(), out=tmp_path / "new", progress=False)
    # without an explicit label, other settings get their own folder
    auto = Job("coffee", "q", runs=1, episodes=3, settings=Settings(alpha=0.5))
    assert auto.reading.startswith("custom-")
    assert Job("coffee", "q", runs=1, episodes=3).reading == "literal"


# --- pairing and bytes -------------------------------------------------------------------

@pytest.mark.parametrize("domain", ["taxi-loc", "taxi"])
@pytest.mark.parametrize("reading", ["working", "literal"])
def test_paired_est_and_fest_take_identical_steps(domain, reading):
    """Same streams: on taxi the two structures propose the same sequences, so every episode
    of run i has the same length and return for EST and factored-EST (the thesis' tree
    store). Under the literal reading taxi episodes hit the cap, so the returns tell them
    apart."""
    s = READINGS[reading].replace(max_steps=500)
    est = run(domain, "est", runs=4, episodes=8, seed=3, settings=s, progress=False)
    fest_ = run(domain, "fest", runs=4, episodes=8, seed=3, settings=s, progress=False)
    unpaired = run(domain, "fest", runs=4, episodes=8, seed=3, settings=s, progress=False,
                   pairing="unpaired")
    for column in ("steps", "reward"):
        assert est[column].tolist() == fest_[column].tolist()
    assert unpaired["reward"].tolist() != est["reward"].tolist()


def test_paired_methods_share_the_first_episode_and_unpaired_ones_do_not():
    """Episode 1 runs with an empty tree, so a paired EST run repeats Q-learning's episode."""
    s = READINGS["working"]
    q = run("room", "q", runs=5, episodes=1, seed=2, settings=s, progress=False)
    est = run("room", "est", runs=5, episodes=1, seed=2, settings=s, progress=False)
    assert q["steps"].tolist() == est["steps"].tolist()
    est_u = run("room", "est", runs=5, episodes=1, seed=2, settings=s, progress=False,
                pairing="unpaired")
    assert est_u["steps"].tolist() != q["steps"].tolist()
    with pytest.raises(InvalidSettingsError, match="pairing"):
        run("room", "q", runs=1, episodes=1, seed=0, pairing="both")


@pytest.mark.parametrize("method", ["est", "fest"])
def test_measure_bytes_records_the_deep_and_packed_bytes_after_each_episode(method):
    s = READINGS["working"]
    rows, learner = run_one("taxi", method, run=0, episodes=3, seed=0, settings=s,
                            measure_bytes=True)
    detail = learner.structure.size(detail=True, memory=True)
    assert rows["tree_bytes"].iloc[-1] == detail["bytes"]
    assert (rows["tree_bytes"] > rows["tree_size"]).all()  # a unit takes more than a byte
    # after episode k: the packed bytes of the structure a k-episode run ends with
    for k in (1, 2, 3):
        _, shorter = run_one("taxi", method, run=0, episodes=k, seed=0, settings=s)
        assert rows["tree_packed_bytes"].iloc[k - 1] == shorter.structure.pack().nbytes
    assert (rows["tree_packed_bytes"] < rows["tree_bytes"]).all()
    plain, _ = run_one("taxi", method, run=0, episodes=3, seed=0, settings=s)
    measured = ["tree_bytes", "tree_packed_bytes"]
    assert (plain[measured] == 0).all().all()
    assert numbers(plain.drop(columns=measured)).equals(numbers(rows.drop(columns=measured)))
    q, _ = run_one("taxi", "q", run=0, episodes=2, seed=0, settings=s, measure_bytes=True)
    assert (q[measured] == 0).all().all()


def test_pairing_and_bytes_are_part_of_a_run_identity(tmp_path):
    job = Job("coffee", "est", runs=1, episodes=2, reading="mine")
    sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False)
    for other, name in [(dict(pairing="unpaired"), "pairing"),
                        (dict(measure_bytes=True), "measure_bytes")]:
        with pytest.raises(ResultsError, match=f"different {name}"):
            sweep([Job("coffee", "est", runs=1, episodes=2, reading="mine", **other)],
                  executor=SerialExecutor(), out=tmp_path, progress=False)
    with pytest.raises(InvalidSettingsError, match="pairing"):
        Job("coffee", "est", runs=1, episodes=2, pairing="no")


def test_code_change_is_refused_redone_or_kept(tmp_path, monkeypatch):
    job = Job("example", "est", runs=1, episodes=3)
    sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False)
    path = next(tmp_path.glob("*/*/*/run-*.json"))
    before = path.read_bytes()
    other = {"version": fest.__version__, "sources": "0" * 64}
    monkeypatch.setattr(experiments, "code_version", lambda: other)
    with pytest.raises(ResultsError, match="written by other code"):
        sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False)
    sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False, on_code_change="keep")
    assert path.read_bytes() == before
    monkeypatch.setattr(results, "code_version", lambda: other)  # what write_run records
    sweep([job], executor=SerialExecutor(), out=tmp_path, progress=False, on_code_change="redo")
    assert read_run(path).code == other


def test_run_files_detect_corruption(tmp_path):
    table = run("example", "q", runs=1, episodes=2, seed=0, progress=False)
    path = write_run(run_path(tmp_path, "r", "example", "", "q", 0), {"k": 1}, 0, table)
    assert numbers(read_run(path).table).equals(numbers(table))
    assert read_run(path).table.dtypes.equals(table.dtypes)
    record = json.loads(path.read_text())
    record["data"]["reward"][0] += 1.0  # an edited number: the checksum no longer matches
    path.write_text(json.dumps(record))
    with pytest.raises(ResultsError, match="checksum"):
        read_run(path)
    path.write_text("{\"format\": \"fest-run/3\", \"job\"")
    with pytest.raises(ResultsError, match="corrupt"):
        load_run_files(tmp_path)
    with pytest.raises(ResultsError, match="columns"):
        write_run(tmp_path / "x.json", {}, 0, table.drop(columns=["steps"]))


def test_job_and_sweep_validation(tmp_path):
    with pytest.raises(InvalidSettingsError, match="plain file name"):
        Job("coffee", "q", runs=1, episodes=1, reading="../up")
    with pytest.raises(InvalidSettingsError, match="JSON-serialisable"):
        Job("coffee", "q", runs=1, episodes=1, domain_options={"x": object()})
    with pytest.raises(UnknownNameError, match="unknown method 'sarsa'"):
        Job("coffee", "sarsa", runs=1, episodes=1)
    with pytest.raises(InvalidSettingsError, match="runs must be an integer >= 1"):
        Job("coffee", "q", runs=0, episodes=1)
    with pytest.raises(InvalidSettingsError, match="on_code_change"):
        sweep([], out=tmp_path, on_code_change="maybe")
    dict_job = sweep([{"domain": "example", "method": "q", "runs": 1, "episodes": 2}],
                     executor=SerialExecutor(), out=tmp_path, progress=False)
    assert dict_job.reading.unique().tolist() == ["literal"]


def test_progress_bar_has_an_eta_and_is_quiet_under_tqdm_disable(tmp_path):
    code = ("import sys\nfrom concurrent.futures import ThreadPoolExecutor\n"
            "from fest.experiments.runs import Job, sweep\n"
            "sweep([Job('example', 'q', runs=2, episodes=2)], executor=ThreadPoolExecutor(1), "
            f"out={str(tmp_path)!r} + '/' + sys.argv[1])\n")

    def stderr(disable, folder):
        env = {k: v for k, v in os.environ.items() if k != "TQDM_DISABLE"}
        if disable:
            env["TQDM_DISABLE"] = "1"
        env["PYTHONPATH"] = str(ROOT)
        return subprocess.run([sys.executable, "-c", code, folder], env=env, cwd=ROOT,
                              capture_output=True, text=True, check=True).stderr

    shown = stderr(False, "a")
    assert "sweep: 100%" in shown and "2/2 [" in shown and "<" in shown  # elapsed<remaining
    assert stderr(True, "b") == ""
