"""``fest reproduce``: the experiments of Chapter 4, its figures and its claims table.

First each enumerable domain is solved exactly (value iteration, Alg. 2) and its optimal
start-state value printed and written (``summary.csv``, ``summary.md``,
``start_values.png``); then the learning experiments of the plan
(:mod:`fest.experiments.reproduction`) run, or are reloaded with ``--from-results``; the
figures of Chapter 4 are drawn (:mod:`fest.teaching.figures`) and every claim decided
(:mod:`fest.experiments.claims`). The command prints what it will do first and ends with the
count of claims per verdict and where the table was written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

import fest.domains
from fest.checks import check_folder
from fest.commands.base import count
from fest.errors import InvalidSettingsError, UsageError
from fest.experiments.claims import (
    CLAIMS,
    VERDICT_MEANINGS,
    VERDICTS,
    claims_header,
    claims_markdown,
    evaluate_claims,
    measured_markdown,
    measured_table,
)
from fest.experiments.reproduction import (
    BASE_METHODS,
    CHAPTER4_DOMAINS,
    META_FILE,
    NOTEBOOK_RESULTS,
    PLANS,
    REPRODUCE_DOMAINS,
    RESULTS_FILE,
    STRUCTURE_DOMAINS,
    Plan,
    check_separate,
    export_notebook_results,
    folders,
    load_results,
    plan_jobs,
    run_jobs,
    save_results,
)
from fest.experiments.runs import PAIRINGS
from fest.learning.agents import METHODS
from fest.models.dp import solve_domain
from fest.settings import READINGS
from fest.teaching.figures import write_claims_picture, write_figures
from fest.teaching.structure_figures import COMPARISON_METHODS, write_structure_figures
from fest.teaching.summary import write_summary
from fest.teaching.threshold_figures import write_thresholds_figure

__all__ = ["THETA", "add_arguments", "main", "reproduce"]

#: Stopping threshold of the value-iteration summary (also shown on its figure).
THETA = 1e-8


def _value_iteration_summary(domains: Sequence[str], out: Path) -> None:
    """Each domain's optimal start-state value (the first part of ``fest reproduce``)."""
    rows = []
    for name in domains:
        row = solve_domain(fest.domains.make(name), THETA)
        rows.append(row)
        print(f"{name:>10}: V*(start) = {row['start_value']:.6g}  states = {row['states']}"
              f"  VI iterations = {row['iterations']}"
              f"  wall time = {row['build_seconds'] + row['solve_seconds']:.2f} s", flush=True)
    for path in write_summary(pd.DataFrame(rows), out, THETA):
        print(f"wrote {path}")


def reproduce(plan: Plan, domains: Sequence[str] = CHAPTER4_DOMAINS,
              readings: Sequence[str] = tuple(READINGS), *, workers: int = 1,
              root: Path = Path("."), results_dir: Path | None = None,
              figures_dir: Path | None = None, from_results: bool = False,
              smooth: int | None = None, omit_first: bool = False,
              progress: bool = False, methods: Sequence[str] | None = None) -> pd.DataFrame:
    """Run (or reload) the Chapter 4 experiments; write results, figures and claims.

    Parameters
    ----------
    plan : Plan
    domains, readings : sequence of str
    workers : int
        Processes of the sweep.
    root : Path
        Base of the default folders (:func:`folders`).
    results_dir, figures_dir : Path, optional
        Override the default folders (checked by :func:`check_separate`).
    from_results : bool
        Do not run: reload the saved results of this size and redraw.
    smooth : int, optional
        Moving-average window of the figures (default: none).
    omit_first : bool
        Leave episode 1 out of the figures, as the thesis does.
    progress : bool
        Progress bar of the sweep.
    methods : sequence of str, optional
        Run only these methods (:func:`plan_jobs`; default: all).

    Returns
    -------
    pandas.DataFrame
        The claims table (:func:`evaluate_claims`).

    Raises
    ------
    InvalidSettingsError
        If an output folder belongs to another size.
    ResultsError
        With ``from_results``, if the saved results are missing or of another size.
    """
    size = plan.size
    paths = folders(size, root)
    results_dir = results_dir or paths["results"]
    figures_dir = figures_dir or paths["figures"]
    check_separate(size, [results_dir, figures_dir, paths["claims"]])
    if from_results:
        results = load_results(results_dir, size)
        recorded = _meta(results_dir).get("pairing", "unpaired")  # older results: unpaired
        plan = dataclasses.replace(plan, pairing=recorded)
    else:
        jobs = plan_jobs(plan, domains, readings, methods)
        if not jobs:
            print("no Chapter 4 domain selected: no learning experiments")
            return evaluate_claims(pd.DataFrame(columns=["reading"]), readings=[])
        started = time.perf_counter()
        if size == "quick":  # regenerated every time: the run files are not kept
            with tempfile.TemporaryDirectory(prefix="fest-quick-") as scratch:
                results = run_jobs(jobs, Path(scratch), workers, progress)
        else:  # resumable: one file per run under results/runs
            results = run_jobs(jobs, results_dir / "runs", workers, progress)
        seconds = time.perf_counter() - started
        meta = {"size": size, "runs": plan.runs, "episodes": plan.episodes, "seed": plan.seed,
                "pairing": plan.pairing,
                "readings": {r: plan.settings(r).to_dict() for r in readings},
                "domains": sorted({j.domain for j in jobs}),
                "methods": sorted({j.method for j in jobs}),
                "experiments_seconds": round(seconds, 1)}
        print(f"wrote {save_results(results, results_dir, meta)} ({len(jobs)} jobs, "
              f"experiments wall time {seconds:.1f} s)")
    everything, results = results, results[results["reading"].isin(readings)]
    figures = write_figures(results, figures_dir, smooth=smooth, omit_first=omit_first,
                            seed=plan.seed)
    thresholds = write_thresholds_figure(everything, figures_dir)
    figures += [thresholds] if thresholds is not None else []
    figures += write_structure_figures(results, figures_dir, seed=plan.seed)
    print(f"wrote {len(figures)} figures into {figures_dir}")
    claims = evaluate_claims(everything, readings=[r for r in readings
                                                   if r in set(results["reading"])],
                             seed=plan.seed)
    names = list(dict.fromkeys(claims["reading"]))
    measured = measured_table(results, COMPARISON_METHODS, domains=STRUCTURE_DOMAINS)
    paths["claims"].parent.mkdir(parents=True, exist_ok=True)
    pictures = [write_claims_picture(claims, reading, figures_dir) for reading in names]
    seconds = _experiments_seconds(results_dir)
    header = "\n\n".join([claims_header(plan, size, names, seconds), *(
        f"![the claims by domain, {reading} reading]"
        f"({Path(os.path.relpath(p, paths['claims'].parent)).as_posix()})"
        for reading, p in zip(names, pictures, strict=True))])
    link = Path(os.path.relpath(figures_dir, paths["claims"].parent)).as_posix()
    paths["claims"].write_text(claims_markdown(claims, header, link)
                               + measured_markdown(measured), encoding="utf-8")
    claims.to_csv(results_dir / "claims.csv", index=False)
    print(f"wrote {paths['claims']}")
    return claims


def _meta(results_dir: Path) -> dict:
    """The ``meta.json`` of a results folder ({} if absent or unreadable)."""
    try:
        return json.loads((results_dir / META_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _experiments_seconds(results_dir: Path) -> float | None:
    """The experiments' wall time recorded in ``meta.json`` (None if absent)."""
    return _meta(results_dir).get("experiments_seconds")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``fest reproduce`` on ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--quick", "--domains", "taxi", "--runs", "3"])
    >>> args.quick, args.domains, args.runs, args.workers
    (True, ['taxi'], 3, 1)
    """
    parser.add_argument("--quick", action="store_true",
                        help="the short reproduction (10 runs, literal max_steps 300), into "
                             "data/results/quick/ and data/figures/quick/")
    parser.add_argument("--domains", nargs="+", metavar="D", choices=REPRODUCE_DOMAINS,
                        default=list(REPRODUCE_DOMAINS),
                        help="domains to solve by value iteration; those of Chapter 4 "
                             f"({', '.join(CHAPTER4_DOMAINS)}) are also learned "
                             f"(default: all of {', '.join(REPRODUCE_DOMAINS)})")
    parser.add_argument("--readings", nargs="+", metavar="R", choices=list(READINGS),
                        default=list(READINGS),
                        help=f"readings of Table 4.1 (default: {' '.join(READINGS)})")
    parser.add_argument("--runs", type=count(1), metavar="N",
                        help="runs per method (100; quick 10)")
    parser.add_argument("--episodes", type=count(1), metavar="N", help="episodes per run (50)")
    parser.add_argument("--max-steps", type=count(1), metavar="N",
                        help="cap max_steps of every reading (default: quick caps literal "
                             "at 300, full caps nothing)")
    parser.add_argument("--seed", type=count(0), default=0, help="master seed (0)")
    parser.add_argument("--methods", nargs="+", metavar="M", choices=sorted(METHODS),
                        help="run only these methods (default: every method of the plan)")
    parser.add_argument("--pairing", choices=PAIRINGS, default="paired",
                        help="paired: run i of every method shares its random streams "
                             "(default); unpaired: each method its own")
    parser.add_argument("--workers", type=count(1), default=1, metavar="N",
                        help="worker processes of the sweep (1)")
    parser.add_argument("--smooth", type=count(1), metavar="W",
                        help="moving average over W episodes in the figures (default: none)")
    parser.add_argument("--omit-first", action="store_true",
                        help="leave episode 1 out of the figures, as the thesis does (default: "
                             "drawn and shaded)")
    parser.add_argument("--from-results", action="store_true",
                        help="do not run: redraw figures and claims from the saved results")
    parser.add_argument("--notebook", action="store_true",
                        help=f"with --quick: also write notebook 09's committed results "
                             f"({NOTEBOOK_RESULTS.as_posix()})")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="results folder (default: data/results/<size>/)")
    parser.add_argument("--figures", type=Path, metavar="DIR",
                        help="figures folder (default: data/figures/<size>/)")


def _plan_of(args: argparse.Namespace) -> Plan:
    base = PLANS["quick" if args.quick else "full"]
    caps = dict(base.max_steps)
    if args.max_steps is not None:
        caps = dict.fromkeys(READINGS, args.max_steps)
    return Plan(runs=base.runs if args.runs is None else args.runs,
                episodes=base.episodes if args.episodes is None else args.episodes,
                seed=args.seed, max_steps=caps, pairing=args.pairing)


def _check_from_results(args: argparse.Namespace, results_dir: Path) -> None:
    """With ``--from-results``, the saved results must exist before any work starts."""
    if not args.from_results:
        return
    if not results_dir.exists():
        raise UsageError(f"--from-results: the results folder {str(results_dir)!r} does not "
                         "exist; run `fest reproduce` without --from-results first, or give "
                         "--out DIR")
    if not (results_dir / RESULTS_FILE).exists():
        raise UsageError(f"--from-results: {str(results_dir)!r} holds no {RESULTS_FILE}")


def _announce(plan: Plan, args: argparse.Namespace, results_dir: Path, figures_dir: Path,
              claims: Path) -> None:
    learned = [d for d in CHAPTER4_DOMAINS if d in args.domains]
    print(f"fest reproduce ({plan.size}): value iteration on {', '.join(args.domains)}")
    if args.from_results:
        print(f"  then figures and claims from the saved results in {results_dir}")
    elif learned:
        methods = ", ".join(BASE_METHODS) + (" (and hexq on taxi-loc)" if "taxi-loc" in learned
                                             else "")
        structure = [d for d in learned if d in STRUCTURE_DOMAINS]
        if structure:
            methods += f"; spiti, texdyna on {', '.join(structure)}"
        print(f"  then learning on {', '.join(learned)} with {methods}; "
              f"readings {', '.join(args.readings)}; {plan.runs} runs x {plan.episodes} "
              f"episodes, seed {plan.seed}, {args.workers} worker(s)")
    print(f"  results -> {results_dir}, figures -> {figures_dir}, claims -> {claims}",
          flush=True)


def _summary(claims: pd.DataFrame, where: Path) -> None:
    if not len(claims):
        return
    wide = claims.pivot(index="claim", columns="reading", values="verdict")
    print(wide.reindex([c.id for c in CLAIMS if c.id in wide.index]).to_string())
    for reading, rows in claims.groupby("reading", sort=False):
        counts = rows["verdict"].value_counts()
        tally = ", ".join(f"{counts[v]} {v}" for v in VERDICTS if v in counts)
        print(f"claims ({reading}): {tally} -> {where}")
    print("verdicts: " + "; ".join(f"{k}: {v}" for k, v in VERDICT_MEANINGS.items()))


def main(args: argparse.Namespace) -> int:
    """Run ``fest reproduce`` with the options of :func:`add_arguments`; return the exit code.

    Prints what it will do, each domain's optimal start-state value (value iteration), then
    runs the Chapter 4 experiments, writes the figures and the claims, and ends with the
    claims' verdicts, their count per verdict and the total wall time.

    Raises
    ------
    UsageError
        If the options contradict each other or ``--from-results`` has nothing to read.
    """
    started = time.perf_counter()
    plan = _plan_of(args)
    size = plan.size
    if args.notebook and size != "quick":
        raise UsageError(
            f"--notebook writes quick-size results for notebook 09; this run is {size!r}: "
            "add --quick and leave --runs, --episodes and --max-steps out")
    paths = folders(size)
    results_dir = args.out or paths["results"]
    figures_dir = args.figures or paths["figures"]
    try:
        check_separate(size, [results_dir, figures_dir])
    except InvalidSettingsError as error:
        raise UsageError(str(error)) from error
    check_folder(results_dir, "results folder")
    check_folder(figures_dir, "figures folder")
    check_folder(paths["claims"].parent, "claims folder")
    _check_from_results(args, results_dir)
    _announce(plan, args, results_dir, figures_dir, paths["claims"])
    _value_iteration_summary(args.domains, results_dir)
    claims = reproduce(plan, args.domains, args.readings, workers=args.workers,
                       results_dir=results_dir, figures_dir=args.figures,
                       from_results=args.from_results, smooth=args.smooth,
                       omit_first=args.omit_first, progress=True, methods=args.methods)
    if args.notebook:
        print(f"wrote {export_notebook_results(load_results(results_dir, size))}")
    _summary(claims, paths["claims"])
    print(f"fest reproduce ({size}): wall time {time.perf_counter() - started:.1f} s")
    return 0
