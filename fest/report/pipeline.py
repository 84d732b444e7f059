"""The whole reproduction of Chapter 4 as one library call: :func:`reproduce`.

First each enumerable domain is solved exactly (value iteration, Alg. 2) and its optimal
start-state value written (``summary.csv``, ``summary.md``, ``start_values.png``,
:func:`solve_domains`); then the learning experiments of the plan
(:mod:`fest.experiments.reproduction`) run, or are reloaded with ``from_results``; the figures
of Chapter 4 are drawn (:mod:`fest.report.figures`) and every claim decided
(:mod:`fest.report.claims`), and the claims page written. What it does is told line by line
to ``log`` (``fest reproduce`` passes :func:`print`); it prints nothing itself.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

import fest.domains
from fest.experiments.reproduction import (
    CHAPTER4_DOMAINS,
    STRUCTURE_DOMAINS,
    Plan,
    check_separate,
    expected_seconds,
    folders,
    job_labels,
    load_reproduction,
    plan_jobs,
    read_meta,
    run_jobs,
    save_reproduction,
)
from fest.models.dp import solve_domain
from fest.report.claims.catalogue import evaluate_claims
from fest.report.claims.page import (
    claims_header,
    claims_markdown,
    measured_markdown,
    measured_table,
)
from fest.report.claims.picture import write_claims_picture
from fest.report.figures import write_figures
from fest.report.structure_figures import COMPARISON_METHODS, write_structure_figures
from fest.report.summary import write_summary
from fest.report.threshold_figures import write_thresholds_figure
from fest.settings import READINGS

__all__ = ["THETA", "reproduce", "solve_domains"]

#: Stopping threshold of the value-iteration summary (also shown on its figure).
THETA = 1e-8

#: Where the pipeline tells what it does: one line per call (default: nowhere).
Log = Callable[[str], None]


def _silent(_: str) -> None:
    """The default :data:`Log`: say nothing."""


def solve_domains(domains: Sequence[str], out: Path, theta: float = THETA,
                  log: Log = _silent) -> pd.DataFrame:
    """Each domain's optimal start-state value by value iteration; the summary files in ``out``.

    Parameters
    ----------
    domains : sequence of str
        Enumerable domains (``fest.domains.ENUMERABLE``).
    out : Path
        Folder of ``summary.csv``, ``summary.md`` and ``start_values.png`` (created).
    theta : float
        Stopping threshold of value iteration.
    log : callable, optional
        Told one line per domain as it is solved, then one per file written.

    Returns
    -------
    pandas.DataFrame
        One row per domain (:func:`fest.models.dp.solve_domain`).
    """
    rows = []
    for name in domains:
        row = solve_domain(fest.domains.make(name), theta)
        rows.append(row)
        log(f"{name:>10}: V*(start) = {row['start_value']:.6g}  states = {row['states']}"
            f"  VI iterations = {row['iterations']}"
            f"  wall time = {row['build_seconds'] + row['solve_seconds']:.2f} s")
    table = pd.DataFrame(rows)
    for path in write_summary(table, out, theta):
        log(f"wrote {path}")
    return table


def reproduce(plan: Plan, domains: Sequence[str] = CHAPTER4_DOMAINS,
              readings: Sequence[str] = tuple(READINGS), *, workers: int = 1,
              root: Path = Path("."), results_dir: Path | None = None,
              figures_dir: Path | None = None, from_results: bool = False,
              smooth: int | None = None, omit_first: bool = False,
              progress: bool = False, methods: Sequence[str] | None = None,
              solve: Sequence[str] = (), log: Log = _silent) -> pd.DataFrame:
    """Run (or reload) the Chapter 4 experiments; write results, figures and claims.

    Parameters
    ----------
    plan : Plan
    domains, readings : sequence of str
        Domains to learn on (those of :data:`CHAPTER4_DOMAINS`; others are ignored) and
        readings of Table 4.1.
    workers : int
        Processes of the sweep.
    root : Path
        Base of the default folders (:func:`fest.experiments.reproduction.folders`).
    results_dir, figures_dir : Path, optional
        Override the default folders (checked by
        :func:`fest.experiments.reproduction.check_separate`).
    from_results : bool
        Do not run: reload the saved results of this size and redraw.
    smooth : int, optional
        Moving-average window of the figures (default: none).
    omit_first : bool
        Leave episode 1 out of the figures, as the thesis does.
    progress : bool
        Progress bar of the sweep.
    methods : sequence of str, optional
        Run only these methods (:func:`fest.experiments.reproduction.plan_jobs`; default: all).
    solve : sequence of str
        Domains solved exactly first (:func:`solve_domains`, into the results folder);
        default none.
    log : callable, optional
        Told, one line at a time, what is solved, run and written.

    Returns
    -------
    pandas.DataFrame
        The claims table (:func:`fest.report.claims.evaluate_claims`).

    Raises
    ------
    InvalidSettingsError
        If an output folder belongs to another size.
    ResultsError
        With ``from_results``, if the saved results are missing or of another size.

    See Also
    --------
    fest.experiments.reproduction.plan_jobs : the jobs a plan runs.
    """
    size = plan.size
    paths = folders(size, root, results_dir)
    results_dir = paths["results"]
    figures_dir = figures_dir or paths["figures"]
    check_separate(size, [results_dir, figures_dir, paths["claims"]])
    if solve:
        solve_domains(solve, results_dir, THETA, log)
    if from_results:
        results = load_reproduction(results_dir, size)
        recorded = read_meta(results_dir).get("pairing", "unpaired")  # older results: unpaired
        plan = dataclasses.replace(plan, pairing=recorded)
    else:
        jobs = plan_jobs(plan, domains, readings, methods)
        if not jobs:
            log("no Chapter 4 domain selected: no learning experiments")
            return evaluate_claims(pd.DataFrame(columns=["reading"]), readings=[])
        guess = expected_seconds(plan, jobs, workers, results_dir)
        if guess is not None:
            log(f"{len(jobs)} jobs; expected experiments wall time about "
                f"{_duration(guess[0])} ({guess[1]})")
        started = time.perf_counter()
        if size == "quick":  # regenerated every time: the run files are not kept
            with tempfile.TemporaryDirectory(prefix="fest-quick-") as scratch:
                results = run_jobs(jobs, Path(scratch), workers, progress)
        else:  # resumable: one file per run under results/runs
            results = run_jobs(jobs, results_dir / "runs", workers, progress)
        seconds = time.perf_counter() - started
        meta = {"size": size, "runs": plan.runs, "structure_runs": plan.structure_runs,
                "episodes": plan.episodes, "seed": plan.seed,
                "pairing": plan.pairing,
                "readings": {r: plan.settings(r).to_dict() for r in readings},
                "domains": sorted({j.domain for j in jobs}),
                "methods": sorted({j.method for j in jobs}),
                "experiments_seconds": round(seconds, 1), "workers": workers,
                "jobs": job_labels(jobs)}
        log(f"wrote {save_reproduction(results, results_dir, meta)} ({len(jobs)} jobs, "
            f"experiments wall time {seconds:.1f} s)")
    everything, results = results, results[results["reading"].isin(readings)]
    figures = write_figures(results, figures_dir, smooth=smooth, omit_first=omit_first,
                            seed=plan.seed)
    thresholds = write_thresholds_figure(everything, figures_dir)
    figures += [thresholds] if thresholds is not None else []
    figures += write_structure_figures(results, figures_dir, seed=plan.seed)
    log(f"wrote {len(figures)} figures into {figures_dir}")
    claims = evaluate_claims(everything, readings=[r for r in readings
                                                   if r in set(results["reading"])],
                             seed=plan.seed)
    names = list(dict.fromkeys(claims["reading"]))
    measured = measured_table(results, COMPARISON_METHODS, domains=STRUCTURE_DOMAINS)
    paths["claims"].parent.mkdir(parents=True, exist_ok=True)
    pictures = [write_claims_picture(claims, reading, figures_dir) for reading in names]
    seconds = read_meta(results_dir).get("experiments_seconds")
    header = "\n\n".join([claims_header(plan, size, names, seconds), *(
        f"![the claims by domain, {reading} reading]"
        f"({Path(os.path.relpath(p, paths['claims'].parent)).as_posix()})"
        for reading, p in zip(names, pictures, strict=True))])
    link = Path(os.path.relpath(figures_dir, paths["claims"].parent)).as_posix()
    paths["claims"].write_text(claims_markdown(claims, header, link)
                               + measured_markdown(measured), encoding="utf-8")
    claims.to_csv(results_dir / "claims.csv", index=False)
    log(f"wrote {paths['claims']}")
    return claims


def _duration(seconds: float) -> str:
    """A duration as people say it: "40 s", "3 min", "1.5 h"."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"

