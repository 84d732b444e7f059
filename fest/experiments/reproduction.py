"""A reproduction of Chapter 4: its plan, its sweep jobs, and where its results live.

The experiments of Sec. 4.1 ("100 experiments are run with 50 episodes") are run for every
reading of Table 4.1 in :data:`fest.settings.READINGS`: coffee, taxi and room with
Q-learning, EST and factored-EST, and taxi-loc with HEXQ as well for Fig. 4.21.

Sizes (:data:`PLANS`): "full" is the thesis' 100 runs x 50 episodes; "quick" (``make run``)
is 10 runs x 50 episodes with the literal reading's ``max_steps`` capped (its lambda 0.9 makes
taxi episodes run to the 10,000-step limit); any other size is "custom". Each size has its
own folders, ``data/results/<size>/`` and ``data/figures/<size>/``; the claims of the full
size go to ``docs/claims.md``, the others' to their results folder. Output of one size never
goes into another's folder (:func:`check_separate`). Full and custom runs are resumable (one
file per run, :func:`fest.experiments.runs.sweep`); quick runs are computed afresh each time.

Runs are paired by default (run ``i`` of every method on a domain shares its random streams,
:func:`fest.experiments.runs.run_seed_sequence`), and the structures' deep bytes are recorded
after every episode (``tree_bytes``) next to their units. Under the working reading, taxi and
room also run EST and factored-EST with the pruning thresholds scaled
(:data:`THRESHOLD_FACTORS`), reading labels such as ``working-thresholds-x0.1``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from fest.checks import check_int
from fest.domains import ENUMERABLE
from fest.errors import InvalidSettingsError, ResultsError
from fest.experiments.runs import Job, check_pairing, sweep
from fest.learning.methods import METHODS
from fest.settings import READINGS, Settings

__all__ = [
    "BASE_METHODS",
    "CHAPTER4_DOMAINS",
    "META_FILE",
    "NOTEBOOK_RESULTS",
    "PLANS",
    "QUICK_REFERENCE",
    "REPRODUCE_DOMAINS",
    "RESULTS_FILE",
    "STRUCTURE_DOMAINS",
    "STRUCTURE_METHODS",
    "STRUCTURE_READING",
    "THRESHOLD_DOMAINS",
    "THRESHOLD_FACTORS",
    "THRESHOLD_METHODS",
    "THRESHOLD_READING",
    "Plan",
    "check_separate",
    "expected_seconds",
    "export_notebook_results",
    "folders",
    "job_labels",
    "load_reproduction",
    "plan_jobs",
    "read_meta",
    "run_jobs",
    "save_reproduction",
    "structure_reading",
    "threshold_label",
]

#: Domains that ``fest reproduce`` solves by value iteration: every enumerable one.
REPRODUCE_DOMAINS = ENUMERABLE
#: The domains of Chapter 4; taxi-loc is only for Fig. 4.21 (HEXQ).
CHAPTER4_DOMAINS = ("coffee", "taxi", "room", "taxi-loc")


#: Methods run on every Chapter 4 domain.
BASE_METHODS = ("q", "est", "fest")
#: The structure learners of Sec. 2.4.2 (no claim in the thesis: a "measured" section).
STRUCTURE_METHODS = ("spiti", "texdyna")
#: Where they run: the domains of Fig. 4.21's comparison and two of Chapter 4.
STRUCTURE_DOMAINS = ("coffee", "taxi", "taxi-loc")
#: The reading they run under when it is chosen (else the first chosen one): they read only
#: epsilon, gamma and max_steps, which the readings of Table 4.1 share, so a second reading
#: would repeat the same runs.
STRUCTURE_READING = "working"

#: The pruning-threshold sweep: psi_threshold and xi_threshold (Table 4.1) both scaled by
#: each factor, for these methods on these domains, under this reading (x1 is the reading's
#: own runs).
THRESHOLD_FACTORS = (0.1, 1.0, 10.0)
#: The domains of the pruning-threshold sweep.
THRESHOLD_DOMAINS = ("taxi", "room")
#: The methods of the pruning-threshold sweep.
THRESHOLD_METHODS = ("est", "fest")
#: The reading the pruning-threshold sweep scales (the literal one decays once per episode).
THRESHOLD_READING = "working"


def structure_reading(readings: Sequence[str]) -> str | None:
    """The reading SPITI and TeXDYNA run under among ``readings``: :data:`STRUCTURE_READING`
    if chosen, else the first (None if there is none).

    Examples
    --------
    >>> structure_reading(["literal", "working"]), structure_reading(["literal"])
    ('working', 'literal')
    """
    return STRUCTURE_READING if STRUCTURE_READING in readings else next(iter(readings), None)


def threshold_label(reading: str, factor: float) -> str:
    """The reading label of ``reading`` with both pruning thresholds scaled by ``factor``.

    Examples
    --------
    >>> threshold_label("working", 0.1), threshold_label("working", 1.0)
    ('working-thresholds-x0.1', 'working')
    """
    return reading if factor == 1 else f"{reading}-thresholds-x{factor:g}"


#: Where the notebook's committed quick-size results live.
NOTEBOOK_RESULTS = Path("data", "results", "notebook", "results.csv")
#: The combined results table of a reproduction (gzip CSV).
RESULTS_FILE = "results.csv.gz"
#: What a reproduction ran: size, runs, episodes, seed, settings per reading.
META_FILE = "meta.json"


@dataclass(frozen=True)
class Plan:
    """How big a reproduction is.

    Attributes
    ----------
    runs, episodes : int
    seed : int
    max_steps : mapping reading -> int
        Caps of ``Settings.max_steps`` per reading (a reading not listed keeps its own).
    pairing : {"paired", "unpaired"}
        How the runs of different methods share randomness (default "paired").
    structure_runs : int, optional
        Runs of SPITI and TeXDYNA (:data:`STRUCTURE_METHODS`; default ``runs``). Their runs
        are paired with the first runs of the other methods.

    Examples
    --------
    >>> PLANS["quick"].size, PLANS["full"].size, Plan(runs=3, episodes=5).size
    ('quick', 'full', 'custom')
    >>> PLANS["quick"].settings("literal").max_steps
    300
    """

    runs: int
    episodes: int
    seed: int = 0
    max_steps: Mapping[str, int] = field(default_factory=dict)
    pairing: str = "paired"
    structure_runs: int | None = None

    def __post_init__(self) -> None:
        for name in ("runs", "episodes"):
            check_int(name, getattr(self, name), minimum=1)
        if self.structure_runs is not None:
            check_int("structure_runs", self.structure_runs, minimum=1)
        check_int("seed", self.seed, minimum=0)
        check_pairing(self.pairing)
        object.__setattr__(self, "max_steps", dict(self.max_steps))

    @property
    def size(self) -> str:
        """'quick' or 'full' if this is that plan (seed aside), else 'custom'."""
        for name in ("quick", "full"):
            known = PLANS[name]
            if (self.runs, self.episodes, self.max_steps, self.structure_runs) == \
                    (known.runs, known.episodes, known.max_steps, known.structure_runs):
                return name
        return "custom"

    def settings(self, reading: str) -> Settings:
        """The settings of ``reading`` with this plan's cap applied."""
        if reading not in READINGS:
            raise InvalidSettingsError(
                f"unknown reading {reading!r}; expected one of {sorted(READINGS)}")
        settings = READINGS[reading]
        cap = self.max_steps.get(reading)
        return settings if cap is None else settings.replace(max_steps=min(cap,
                                                                           settings.max_steps))


#: The thesis' size and the quick one (a 300-step cap keeps the literal taxi runs in budget;
#: 2 runs of SPITI and TeXDYNA, whose taxi runs take seconds each, keep ``make run`` short).
PLANS = {"full": Plan(runs=100, episodes=50),
         "quick": Plan(runs=10, episodes=50, max_steps={"literal": 300}, structure_runs=2)}


def plan_jobs(plan: Plan, domains: Iterable[str] = CHAPTER4_DOMAINS,
              readings: Iterable[str] = tuple(READINGS),
              methods: Iterable[str] | None = None) -> list[Job]:
    """The sweep jobs of a reproduction: (reading, domain, method) in that nesting order.

    coffee, taxi and room get Q, EST and factored-EST; taxi-loc (Fig. 4.21) gets them and
    HEXQ. After the Chapter 4 jobs of a reading come SPITI and TeXDYNA
    (:data:`STRUCTURE_METHODS`, ``plan.structure_runs`` runs) on coffee, taxi and taxi-loc,
    under :data:`STRUCTURE_READING` only (or the first reading if it is not chosen), and, under
    :data:`THRESHOLD_READING`, the pruning-threshold jobs (:data:`THRESHOLD_FACTORS` other
    than 1, :func:`threshold_label`). Other domains are ignored. Every job uses the plan's
    pairing and records the structures' bytes.

    Parameters
    ----------
    methods : iterable of str, optional
        Keep only these methods (default: all of the above).

    Returns
    -------
    list of fest.experiments.runs.Job

    Raises
    ------
    InvalidSettingsError
        For a method that is not in ``fest.learning.methods.METHODS``.

    Examples
    --------
    >>> jobs = plan_jobs(Plan(runs=2, episodes=3), ["taxi", "example"], ["working"])
    >>> [(j.reading, j.domain, j.method) for j in jobs]  # doctest: +NORMALIZE_WHITESPACE
    [('working', 'taxi', 'q'), ('working', 'taxi', 'est'), ('working', 'taxi', 'fest'),
     ('working', 'taxi', 'spiti'), ('working', 'taxi', 'texdyna'),
     ('working-thresholds-x0.1', 'taxi', 'est'), ('working-thresholds-x0.1', 'taxi', 'fest'),
     ('working-thresholds-x10', 'taxi', 'est'), ('working-thresholds-x10', 'taxi', 'fest')]
    """
    keep = None if methods is None else set(methods)
    unknown = sorted((keep or set()) - set(METHODS))
    if unknown:
        raise InvalidSettingsError(
            f"unknown method(s) {unknown}; expected some of {sorted(METHODS)}")
    jobs = []
    chosen = [d for d in CHAPTER4_DOMAINS if d in set(domains)]
    readings = list(readings)
    chosen_structure_reading = structure_reading(readings)
    for reading in readings:
        settings = plan.settings(reading)
        runs = [(reading, settings, d, m) for d in chosen
                for m in ((*BASE_METHODS, "hexq") if d == "taxi-loc" else BASE_METHODS)]
        if reading == chosen_structure_reading:
            runs += [(reading, settings, d, m) for d in chosen if d in STRUCTURE_DOMAINS
                     for m in STRUCTURE_METHODS]
        if reading == THRESHOLD_READING:
            for factor in THRESHOLD_FACTORS:
                if factor == 1:
                    continue
                scaled = settings.replace(psi_threshold=settings.psi_threshold * factor,
                                          xi_threshold=settings.xi_threshold * factor)
                runs += [(threshold_label(reading, factor), scaled, d, m) for d in chosen
                         if d in THRESHOLD_DOMAINS for m in THRESHOLD_METHODS]
        jobs += [Job(d, m, plan.structure_runs or plan.runs if m in STRUCTURE_METHODS
                     else plan.runs, plan.episodes, plan.seed, s, reading=label,
                     pairing=plan.pairing, measure_bytes=True)
                 for label, s, d, m in runs if keep is None or m in keep]
    return jobs


#: The quick plan's experiments where its expectation was measured: wall seconds with this many
#: workers on a 2-core machine (``make run``, after install). Printed by ``fest reproduce`` when
#: no earlier run of the same jobs is in the results folder.
QUICK_REFERENCE = {"seconds": 145.0, "workers": 2}


def job_labels(jobs: Iterable[Job]) -> list[str]:
    """The sorted ``reading/domain/method`` names of ``jobs`` (what ``meta.json`` records)."""
    return sorted(f"{j.reading}/{j.domain}/{j.method}" for j in jobs)


def read_meta(results_dir: Path) -> dict:
    """The ``meta.json`` of a results folder ({} if absent or unreadable)."""
    try:
        return json.loads((Path(results_dir) / META_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def expected_seconds(plan: Plan, jobs: Sequence[Job], workers: int,
                     results_dir: Path) -> tuple[float, str] | None:
    """How long the experiments of ``jobs`` should take, and what the guess rests on.

    The last run of the same jobs in ``results_dir`` (its ``meta.json``), else, for the quick
    plan's own jobs, :data:`QUICK_REFERENCE`. Either is scaled by the parallel workers of then
    and now (at most one per job and per core): a rough guide, not a promise.

    Returns
    -------
    (float, str) or None
        Seconds and their source, or None when nothing comparable was measured.

    Examples
    --------
    >>> jobs = plan_jobs(PLANS["quick"])
    >>> seconds, source = expected_seconds(PLANS["quick"], jobs, 1, Path("/nonexistent"))
    >>> seconds >= QUICK_REFERENCE["seconds"], source.startswith("measured")
    (True, True)
    >>> expected_seconds(Plan(runs=1, episodes=2), jobs[:1], 1, Path("/nonexistent")) is None
    True
    """
    labels = job_labels(jobs)
    cores = os.cpu_count() or 1

    def parallel(n: int) -> int:
        return max(1, min(n, len(labels), cores))

    meta = read_meta(Path(results_dir))
    if meta.get("jobs") == labels and meta.get("size") == plan.size and \
            meta.get("runs") == plan.runs and \
            meta.get("structure_runs") == plan.structure_runs and "experiments_seconds" in meta:
        then = parallel(int(meta.get("workers", 1)))
        return (meta["experiments_seconds"] * then / parallel(workers),
                f"the last run of these jobs in {Path(results_dir).as_posix()}")
    quick = PLANS["quick"]
    if plan.size == "quick" and labels == job_labels(plan_jobs(quick)):
        seconds = QUICK_REFERENCE["seconds"] * parallel(int(QUICK_REFERENCE["workers"]))
        return seconds / parallel(workers), "measured on a 2-core machine"
    return None


def run_jobs(jobs: Sequence[Job], out: Path, workers: int = 1,
             progress: bool = False) -> pd.DataFrame:
    """Run ``jobs`` with :func:`fest.experiments.runs.sweep` into ``out``; add ``max_steps``.

    Returns
    -------
    pandas.DataFrame
        The sweep's table (``reading, domain, options, method`` and the run columns) with a
        ``max_steps`` column: the cap each row ran under.
    """
    table = sweep(jobs, out=out, workers=workers, progress=progress)
    caps = {job.reading: job.settings.max_steps for job in jobs}
    return table.assign(max_steps=table["reading"].map(caps))


def folders(size: str, root: Path = Path("."),
            results: Path | None = None) -> dict[str, Path]:
    """Output locations of a size: ``results``, ``figures`` and the ``claims`` file.

    The claims go with the results: into ``docs/claims.md`` for the full size in its default
    folder, else into the results folder (also a full run's, given another folder).

    Parameters
    ----------
    size : str
    root : Path
        Base of the default folders.
    results : Path, optional
        A results folder other than the default.

    Examples
    --------
    >>> {k: v.as_posix() for k, v in folders("quick").items()}
    {'results': 'data/results/quick', 'figures': 'data/figures/quick', 'claims': 'data/results/quick/claims.md'}
    >>> folders("full")["claims"].as_posix()
    'docs/claims.md'
    >>> folders("full", results=Path("/tmp/mine"))["claims"].as_posix()
    '/tmp/mine/claims.md'
    >>> folders("full", results=Path("data/results/full"))["claims"].as_posix()
    'docs/claims.md'
    """  # noqa: E501
    default = root / "data" / "results" / size
    results = default if results is None else Path(results)
    claims = root / "docs" / "claims.md" if size == "full" and results == default \
        else results / "claims.md"
    return {"results": results, "figures": root / "data" / "figures" / size, "claims": claims}


def check_separate(size: str, paths: Iterable[Path]) -> None:
    """Refuse output paths that lie in another size's folder (a folder named after it).

    Raises
    ------
    InvalidSettingsError
        If a path has a component named like another size ("quick", "full", "custom").

    Examples
    --------
    >>> check_separate("quick", [Path("data/results/quick")])
    >>> check_separate("quick", [Path("data/results/full")])
    Traceback (most recent call last):
    ...
    fest.errors.InvalidSettingsError: quick output must not go into data/results/full (a 'full' folder); choose another folder
    """  # noqa: E501
    others = {"quick", "full", "custom"} - {size}
    for path in paths:
        clash = others & set(Path(path).parts)
        if clash:
            raise InvalidSettingsError(
                f"{size} output must not go into {Path(path).as_posix()} (a "
                f"{sorted(clash)[0]!r} folder); choose another folder")


def save_reproduction(results: pd.DataFrame, out: Path, meta: Mapping[str, Any]) -> Path:
    """Write the combined table (gzip CSV, reproducible bytes) and its ``meta.json`` into ``out``.

    Returns
    -------
    Path
        The table's file.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    results.to_csv(path, index=False, compression={"method": "gzip", "mtime": 0})
    (out / META_FILE).write_text(json.dumps(dict(meta), indent=2, sort_keys=True) + "\n",
                                 encoding="utf-8")
    return path


def load_reproduction(out: Path, size: str | None = None) -> pd.DataFrame:
    """Read what :func:`save_reproduction` wrote; with ``size``, check it is that size's output.

    Raises
    ------
    ResultsError
        If the files are missing or ``meta.json`` names another size.
    """
    path, meta_path = Path(out) / RESULTS_FILE, Path(out) / META_FILE
    if not path.exists() or not meta_path.exists():
        raise ResultsError(f"no results in {out}: expected {RESULTS_FILE} and {META_FILE}")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    if size is not None and meta.get("size") != size:
        raise ResultsError(
            f"{out} holds {meta.get('size')!r} results, not {size!r}: sizes are never mixed")
    return pd.read_csv(path, keep_default_na=False)


def export_notebook_results(results: pd.DataFrame, path: Path = NOTEBOOK_RESULTS) -> Path:
    """Write the committed results of notebook 09: the table, floats to 4 significant digits.

    Returns
    -------
    Path
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    results.to_csv(path, index=False, float_format="%.4g")
    return path
