"""Experiments: repeated seeded runs of a learner on a domain, as one results table.

``run`` is the serial reference form (Sec. 4.1: "100 experiments are run with 50
episodes"); every method of :data:`fest.learning.methods.METHODS` plugs into it. ``run_one`` is one
of its runs, with the learner kept for analysis. ``sweep`` runs a grid of jobs on any
``concurrent.futures.Executor`` (a process pool by default, a dask cluster through
``Client.get_executor(pure=False)``) and writes one file per finished run
(:mod:`fest.experiments.results`), so that a killed sweep resumes where it stopped.

Run ``i`` of a job draws its randomness from :func:`run_seed_sequence` of (seed, domain
name, i) only ("paired", the default: run ``i`` of every method sees the same environment and
agent streams, so methods can be compared run by run), or of (seed, domain name, method, i)
("unpaired"): any run can be recomputed alone, and the numbers do not depend on how runs are
spread over workers.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import warnings
import zlib
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from fest.checks import check_int
from fest.errors import InvalidSettingsError, ResultsError
from fest.experiments.results import (
    COLUMNS,
    code_version,
    first_difference,
    options_slug,
    read_run,
    run_path,
    table_of,
    write_run,
)
from fest.learning.episode import Learner
from fest.learning.methods import EnvSpec, check_method, make_env, make_learner
from fest.settings import READINGS, Settings, check_settings

__all__ = [
    "COLUMNS",
    "PAIRINGS",
    "TIMING_COLUMNS",
    "Job",
    "ResultsFileWarning",
    "grid",
    "run",
    "run_one",
    "run_seed_sequence",
    "sweep",
]

#: Columns that hold wall times: excluded when "same seed, same numbers" is checked.
TIMING_COLUMNS = ("update_seconds", "active_seconds")
#: How runs of different methods share randomness (see :func:`run_seed_sequence`).
PAIRINGS = ("paired", "unpaired")
_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


class ResultsFileWarning(UserWarning):
    """A results file was corrupt or truncated and its run is computed again."""


def _settings(settings: Settings | None) -> Settings:
    return check_settings(Settings() if settings is None else settings)


def _progress(iterable: Iterable[Any] | None, progress: bool, **options: Any) -> tqdm:
    """A tqdm.auto bar; ``disable`` is only passed when off, so TQDM_DISABLE=1 still applies."""
    return tqdm(iterable, **options) if progress else tqdm(iterable, disable=True, **options)


def run_seed_sequence(seed: int, domain: str, method: str, run: int,
                      pairing: str = "paired") -> np.random.SeedSequence:
    """The SeedSequence of one run.

    "paired": entropy from (seed, domain, run index), the same for every method, so run
    ``i`` of Q-learning, EST and factored-EST starts from the same environment seed and draws
    from the same agent stream (a paired comparison: the spread of a per-run difference is
    not inflated by unrelated luck). "unpaired": (seed, domain, method, run index), an
    independent stream per method.

    Names become stable integers by CRC-32 of their UTF-8 bytes (never ``hash()``, which
    changes between Python processes).

    Raises
    ------
    InvalidSettingsError
        If ``pairing`` is not one of :data:`PAIRINGS`.

    Examples
    --------
    >>> a = run_seed_sequence(0, "taxi", "est", 1)
    >>> a.entropy == run_seed_sequence(0, "taxi", "fest", 1).entropy
    True
    >>> a.entropy == run_seed_sequence(0, "taxi", "fest", 1, pairing="unpaired").entropy
    False
    """
    check_pairing(pairing)
    names = [zlib.crc32(domain.encode())]
    if pairing == "unpaired":
        names.append(zlib.crc32(method.encode()))
    return np.random.SeedSequence([seed, *names, run])


def check_pairing(pairing: str) -> str:
    """Return ``pairing`` if it is one of :data:`PAIRINGS`, else raise InvalidSettingsError."""
    if pairing not in PAIRINGS:
        raise InvalidSettingsError(
            f"pairing must be one of {list(PAIRINGS)}, got {pairing!r}")
    return pairing


def _domain_name(env: Any) -> str:
    name = getattr(env, "name", None)
    if not isinstance(name, str) or not name:
        raise InvalidSettingsError(
            f"the environment {env!r} has no name (a non-empty str env.name); runs are seeded "
            "by the domain's name")
    return name


def run_one(domain: EnvSpec, method: str, run: int, episodes: int, seed: int,
            settings: Settings | None = None,
            domain_options: Mapping[str, Any] | None = None, *,
            on_episode: Callable[[], object] | None = None, pairing: str = "paired",
            measure_bytes: bool = False) -> tuple[pd.DataFrame, Learner]:
    """Run ``run`` of :func:`run`, alone, and return its rows and its final learner.

    The learner keeps what was learned (``learner.q.Q``, ``learner.structure``) for
    analysis. ``run(...)`` equals the concatenation of ``run_one(..., run=i, ...)`` tables.

    Parameters
    ----------
    domain : str or callable
        A name of ``fest.DOMAINS``, or a factory returning a fresh env (called with
        ``domain_options``); the seed then uses the env's ``name``.
    method : str
    run : int
        The run index (>= 0), which selects the random streams.
    episodes, seed, settings, domain_options
        As in :func:`run`.
    on_episode : callable, optional
        Called with no argument after each episode (e.g. to advance a progress bar).
    pairing, measure_bytes
        As in :func:`run`.

    Returns
    -------
    (pandas.DataFrame, fest.learning.episode.Learner)
        The run's rows (columns :data:`COLUMNS`) and its learner after the last episode.

    Raises
    ------
    UnknownNameError, InvalidSettingsError
        As :func:`run`.

    Examples
    --------
    >>> rows, learner = run_one("room", "est", run=0, episodes=2, seed=0)
    >>> len(rows), bool(learner.structure.size() == rows.tree_size.iloc[-1])
    (2, True)
    """
    check_method(method)
    run = check_int("run", run, minimum=0)
    episodes = check_int("episodes", episodes, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    settings = _settings(settings)
    env = make_env(domain, domain_options)
    env_seq, agent_seq = run_seed_sequence(seed, _domain_name(env), method, run,
                                           pairing).spawn(2)
    learner = make_learner(method, env, settings, np.random.default_rng(agent_seq))
    env_seed = int(env_seq.generate_state(1)[0])
    structure = getattr(learner, "structure", None)
    measure = measure_bytes and structure is not None
    rows = []
    for e in range(episodes):
        result = learner.run_episode(seed=env_seed if e == 0 else None)
        nbytes, packed = (structure.memory_bytes(), structure.pack().nbytes) if measure \
            else (0, 0)
        rows.append({"run": run, "episode": e + 1, **dataclasses.asdict(result),
                     "tree_bytes": nbytes, "tree_packed_bytes": packed})
        if on_episode is not None:
            on_episode()
    return pd.DataFrame(rows, columns=list(COLUMNS)), learner


def run(domain: EnvSpec, method: str, runs: int, episodes: int, seed: int,
        settings: Settings | None = None, domain_options: Mapping[str, Any] | None = None,
        progress: bool = True, keep: bool = False, pairing: str = "paired",
        measure_bytes: bool = False) -> pd.DataFrame | tuple[pd.DataFrame, list[Learner]]:
    """Run ``runs`` independent learners of ``method`` on ``domain`` for ``episodes`` each.

    Each run makes a fresh environment and a fresh learner. Its SeedSequence
    (:func:`run_seed_sequence` of the seed, the domain's name and the run index, and the
    method when unpaired) spawns two streams: one seeds the environment at the first reset,
    one is the agent's Generator. Same arguments, same numbers (all columns but
    :data:`TIMING_COLUMNS`).

    Parameters
    ----------
    domain : str or callable
        A name of ``fest.DOMAINS`` (the env is ``fest.make(domain, **domain_options)``), or
        a factory returning a fresh env, called as ``domain(**domain_options)`` once per
        run; runs are then seeded by ``env.name`` (a domain of your own needs one).
    method : str
        A key of :data:`fest.learning.methods.METHODS`: "q", "est", "fest", "fest-exact".
    runs, episodes : int
        At least 1 each.
    seed : int
        Non-negative master seed.
    settings : Settings, optional
        Default ``Settings()`` (Table 4.1); see also ``fest.settings.READINGS``.
    domain_options : mapping, optional
        Keyword options for ``fest.make`` or the factory.
    progress : bool
        Show a tqdm progress bar over the episodes of all runs (the run in its postfix).
    keep : bool
        Also return the final learner of every run (its Q table and structure).
    pairing : {"paired", "unpaired"}
        "paired" (default): run i of every method gets the same streams; "unpaired": each
        method its own (:func:`run_seed_sequence`).
    measure_bytes : bool
        Fill ``tree_bytes`` with the deep bytes of the structure after each episode
        (``structure.memory_bytes()``, the ``"bytes"`` of ``size(detail=True,
        memory=True)`` without the parts; a walk of every object: slower) and
        ``tree_packed_bytes`` with the bytes of its packed copy (``structure.pack().nbytes``,
        :mod:`fest.structures.packed`); off, both columns hold 0.

    Returns
    -------
    pandas.DataFrame, or (DataFrame, list of Learner) with ``keep=True``
        One row per (run, episode): ``run`` (0-based), ``episode`` (1-based, as the thesis
        figures count), steps, reward, reward_per_step, tree_size, update_seconds,
        active_steps, active_seconds, truncated (see :class:`fest.learning.episode.EpisodeResult`;
        structure columns hold 0 for "q"), tree_bytes, tree_packed_bytes.

    Raises
    ------
    UnknownNameError
        If ``domain`` or ``method`` is unknown (the message names it and lists the known).
    InvalidSettingsError
        If ``runs``, ``episodes`` or ``seed`` is not a valid count, ``settings`` is not a
        Settings, or a factory's env has no ``name``.

    Examples
    --------
    >>> import fest
    >>> a = run("room", "q", runs=2, episodes=3, seed=0, progress=False)
    >>> b = run(lambda: fest.make("room"), "q", runs=2, episodes=3, seed=0, progress=False)
    >>> a.drop(columns=list(TIMING_COLUMNS)).equals(b.drop(columns=list(TIMING_COLUMNS)))
    True
    """
    check_method(method)
    # a named domain is built here, to fail fast on an unknown name or option, and that env
    # serves the first run: one model build per run
    first = make_env(domain, domain_options) if isinstance(domain, str) else None
    runs = check_int("runs", runs, minimum=1)
    tables, learners = [], []
    episodes = check_int("episodes", episodes, minimum=1)
    name = getattr(domain, "__name__", domain)
    with _progress(None, progress, total=runs * episodes, unit="episode",
                   desc=f"{method} on {name}") as bar:
        for r in range(runs):
            bar.set_postfix_str(f"run {r + 1}/{runs}", refresh=False)
            spec, options = (first, None) if r == 0 and first is not None \
                else (domain, domain_options)
            table, learner = run_one(spec, method, r, episodes, seed, settings, options,
                                     on_episode=bar.update, pairing=pairing,
                                     measure_bytes=measure_bytes)
            tables.append(table)
            if keep:
                learners.append(learner)
    df = pd.concat(tables, ignore_index=True)
    return (df, learners) if keep else df


@dataclass(frozen=True)
class Job:
    """One cell of a sweep grid: ``runs`` runs of ``method`` on ``domain`` under ``settings``.

    Parameters
    ----------
    domain : str or callable
        A domain name, or a factory returning a fresh env (see :func:`run`). For a process
        pool the factory must be picklable (a module-level function or class, or a
        ``functools.partial`` of one); dask also ships lambdas.
    method : str
    runs, episodes : int
        At least 1 each. ``runs`` is not part of a run's identity: raising it later reuses
        the runs already written.
    seed : int
    settings : Settings
        Default ``Settings()`` (Table 4.1).
    domain_options : mapping
        JSON-serialisable options of the domain (they are recorded).
    reading : str, optional
        The label of the settings, the first folder of the results. Default: the name of
        ``settings`` in ``fest.settings.READINGS`` ("literal", "working"), else
        ``"custom-"`` and a hash of the settings.
    pairing : {"paired", "unpaired"}
        How runs share randomness across methods (:func:`run_seed_sequence`).
    measure_bytes : bool
        Record ``tree_bytes`` and ``tree_packed_bytes`` after each episode (see :func:`run`).

    Raises
    ------
    UnknownNameError, InvalidSettingsError
        For an unknown method, a bad count, settings that are not a Settings, options that
        are not JSON-serialisable, or a label that is not a plain file name.

    Examples
    --------
    >>> Job("taxi", "est", runs=2, episodes=5, settings=READINGS["working"]).reading
    'working'
    """

    domain: EnvSpec
    method: str
    runs: int
    episodes: int
    seed: int = 0
    settings: Settings = field(default_factory=Settings)
    domain_options: Mapping[str, Any] = field(default_factory=dict)
    reading: str | None = None
    pairing: str = "paired"
    measure_bytes: bool = False

    def __post_init__(self) -> None:
        check_method(self.method)
        check_pairing(self.pairing)
        if not isinstance(self.measure_bytes, bool):
            raise InvalidSettingsError(
                f"measure_bytes must be True or False, got {self.measure_bytes!r}")
        check_int("runs", self.runs, minimum=1)
        check_int("episodes", self.episodes, minimum=1)
        check_int("seed", self.seed, minimum=0)
        _settings(self.settings)
        if not (isinstance(self.domain, str) or callable(self.domain)):
            raise InvalidSettingsError(
                f"a Job's domain must be a domain name or a factory, got {self.domain!r}")
        options = dict(self.domain_options)
        try:
            json.dumps(options, sort_keys=True)
        except TypeError as error:
            raise InvalidSettingsError(
                f"domain_options {options!r} must be JSON-serialisable to be recorded: "
                f"{error}") from error
        object.__setattr__(self, "domain_options", options)
        reading = self.reading if self.reading is not None else _reading_of(self.settings)
        if not isinstance(reading, str) or not _LABEL.fullmatch(reading):
            raise InvalidSettingsError(
                f"reading label {reading!r} must be a plain file name (letters, digits, "
                "'_.+-')")
        object.__setattr__(self, "reading", reading)

    def record(self, domain_name: str) -> dict[str, Any]:
        """What identifies a run of this job in a results file (all but the run index)."""
        return {"reading": self.reading, "domain": domain_name,
                "options": options_slug(self.domain_options), "method": self.method,
                "seed": self.seed, "episodes": self.episodes, "pairing": self.pairing,
                "measure_bytes": self.measure_bytes, "settings": self.settings.to_dict(),
                "domain_options": json.loads(json.dumps(self.domain_options, sort_keys=True))}


def _reading_of(settings: Settings) -> str:
    for label, known in READINGS.items():
        if settings == known:
            return label
    text = ",".join(f"{k}={v!r}" for k, v in sorted(settings.to_dict().items()))
    return f"custom-{zlib.crc32(text.encode()):08x}"


def grid(domains: Iterable[EnvSpec], methods: Iterable[str], runs: int, episodes: int,
         seed: int = 0, readings: Mapping[str, Settings] | None = None,
         domain_options: Mapping[str, Any] | None = None, pairing: str = "paired",
         measure_bytes: bool = False) -> list[Job]:
    """Every (reading, domain, method) combination as a :class:`Job`, in that nesting order.

    Parameters
    ----------
    domains : iterable of str or callable
    methods : iterable of str
    runs, episodes, seed : int
    readings : mapping label -> Settings, optional
        Default ``{"literal": Settings()}``; ``fest.settings.READINGS`` gives both readings.
    domain_options : mapping, optional
        The same options for every domain.
    pairing, measure_bytes
        As in :class:`Job`, for every job.

    Examples
    --------
    >>> jobs = grid(["taxi", "room"], ["q", "est"], runs=3, episodes=10, readings=READINGS)
    >>> len(jobs), (jobs[0].reading, jobs[0].domain, jobs[0].method)
    (8, ('literal', 'taxi', 'q'))
    """
    readings = {"literal": Settings()} if readings is None else readings
    domains, methods = list(domains), list(methods)
    return [Job(d, m, runs, episodes, seed, s, dict(domain_options or {}), label, pairing,
                measure_bytes)
            for label, s in readings.items() for d in domains for m in methods]


def _compute(job: Job, run_index: int) -> pd.DataFrame:
    """One run of ``job`` (executed by a worker; module-level so that it pickles)."""
    table, _ = run_one(job.domain, job.method, run_index, job.episodes, job.seed,
                       job.settings, job.domain_options, pairing=job.pairing,
                       measure_bytes=job.measure_bytes)
    return table


def _existing(path: os.PathLike, record: dict[str, Any], on_code_change: str) -> bool:
    """True if ``path`` holds this run already; False if it must be (re)computed."""
    if not os.path.exists(path):
        return False
    try:
        stored = read_run(path)
    except ResultsError as error:
        warnings.warn(f"{error}; computing this run again", ResultsFileWarning, stacklevel=3)
        return False
    diff = first_difference(stored.job, record)
    if diff is not None:
        raise ResultsError(
            f"{path} was written with a different {diff} (stored "
            f"{_field(stored.job, diff)!r}, requested {_field(record, diff)!r}); results under "
            "other settings are never mixed: use another out folder or reading label")
    if stored.code != code_version():
        if on_code_change == "error":
            raise ResultsError(
                f"{path} was written by other code (code.sources {stored.code['sources'][:12]}"
                f", now {code_version()['sources'][:12]}); pass on_code_change='redo' or "
                "'keep', or use another out folder")
        return on_code_change == "keep"
    return True


def _field(record: Mapping[str, Any], dotted: str) -> Any:
    value: Any = record
    for part in dotted.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def sweep(jobs: Iterable[Job | Mapping[str, Any]], executor: Executor | None = None,
          out: str | os.PathLike = "data/results/sweep", workers: int | None = None,
          progress: bool = True, on_code_change: str = "error") -> pd.DataFrame:
    """Run a grid of jobs in parallel; write each finished run to ``out``; resume if killed.

    For every job and run index not yet in ``out``, one task (:func:`run_one`) is submitted
    to ``executor``; as each finishes, the parent writes its file atomically
    (:func:`fest.experiments.results.write_run`). A run whose file exists is skipped, so a sweep
    started
    again after a kill computes only what is missing and returns the same table (timing
    columns aside) as one that was never interrupted, for any executor and worker count.

    Parameters
    ----------
    jobs : iterable of Job or of dicts of Job's fields
        E.g. :func:`grid`. Two jobs may not write the same run files with different
        contents.
    executor : concurrent.futures.Executor, optional
        Any executor, e.g. ``dask.distributed.Client(...).get_executor(pure=False)``
        (``pip install fest[cluster]``). Default: a ProcessPoolExecutor with ``workers``
        processes, shut down at the end.
    out : path
        Results folder (:mod:`fest.experiments.results` layout).
    workers : int, optional
        Processes of the default pool (default ``os.cpu_count()``); ignored with an
        executor.
    progress : bool
        A tqdm bar over the runs to compute, with an ETA (off under ``TQDM_DISABLE=1``).
    on_code_change : {"error", "redo", "keep"}
        What to do with a stored run written by other fest sources (see
        :func:`fest.experiments.results.code_version`): refuse, compute it again, or keep it.

    Returns
    -------
    pandas.DataFrame
        The jobs' runs in grid order, run and episode ascending: columns ``reading, domain,
        options, method`` and then :data:`COLUMNS` (as
        :func:`fest.experiments.results.load_run_files`).

    Raises
    ------
    ResultsError
        If a stored run was written under another setting, option, seed or episode count
        (the message names the field), or by other code with ``on_code_change="error"``.
    InvalidSettingsError
        For a bad job, two jobs that claim the same files with different contents, or a
        bad ``workers`` / ``on_code_change``.

    Warns
    -----
    ResultsFileWarning
        For a corrupt or truncated run file; that run is computed again.
    """
    if on_code_change not in ("error", "redo", "keep"):
        raise InvalidSettingsError(
            f"on_code_change must be 'error', 'redo' or 'keep', got {on_code_change!r}")
    if workers is not None:
        check_int("workers", workers, minimum=1)
    jobs = [j if isinstance(j, Job) else Job(**j) for j in jobs]
    records = [job.record(_domain_name(make_env(job.domain, job.domain_options)))
               for job in jobs]
    claimed: dict[Path, dict[str, Any]] = {}
    todo = []
    for k, (job, record) in enumerate(zip(jobs, records, strict=True)):
        for i in range(job.runs):
            path = run_path(out, record["reading"], record["domain"], record["options"],
                            record["method"], i)
            if path in claimed:  # a job listed twice is computed once
                diff = first_difference(claimed[path], record)
                if diff is not None:
                    raise InvalidSettingsError(
                        f"two jobs write {path} with a different {diff}; give them "
                        "different reading labels")
                continue
            claimed[path] = record
            if not _existing(path, record, on_code_change):
                todo.append((k, i, path))
    if todo:
        _compute_all(jobs, records, todo, executor, workers, progress)
    tables = []
    for job, record in zip(jobs, records, strict=True):
        for i in range(job.runs):
            path = run_path(out, record["reading"], record["domain"], record["options"],
                            record["method"], i)
            tables.append(table_of(read_run(path)))
    return pd.concat(tables, ignore_index=True)


def _compute_all(jobs: list[Job], records: list[dict[str, Any]],
                 todo: list[tuple[int, int, Path]], executor: Executor | None,
                 workers: int | None, progress: bool) -> None:
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=min(workers or os.cpu_count() or 1,
                                                       len(todo)))
    futures: dict[Any, tuple[int, int, Path]] = {}
    try:
        futures = {executor.submit(_compute, jobs[k], i): (k, i, path)  # type: ignore[union-attr]
                   for k, i, path in todo}
        with _progress(None, progress, total=len(futures), desc="sweep", unit="run") as bar:
            for future in as_completed(futures):
                k, i, path = futures[future]
                write_run(path, records[k], i, future.result())
                bar.update()
    finally:
        for future in futures:
            future.cancel()
        if own:
            executor.shutdown(wait=True, cancel_futures=True)  # type: ignore[union-attr]

