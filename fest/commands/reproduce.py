"""``fest reproduce``: the experiments of Chapter 4, its figures and its claims table.

The work is :func:`fest.report.reproduce` (value iteration on each enumerable domain, then
the learning experiments of the plan, or their saved results with ``--from-results``, the
figures of Chapter 4 and every claim decided); this command reads the options, says what it
will do, shows the sweep's progress, prints what the pipeline reports, and ends with the count
of claims per verdict and where the table was written.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

from fest.checks import check_folder
from fest.commands.base import count
from fest.errors import InvalidSettingsError, UsageError
from fest.experiments.reproduction import (
    BASE_METHODS,
    CHAPTER4_DOMAINS,
    NOTEBOOK_RESULTS,
    PLANS,
    REPRODUCE_DOMAINS,
    RESULTS_FILE,
    STRUCTURE_DOMAINS,
    Plan,
    check_separate,
    export_notebook_results,
    folders,
    load_reproduction,
    structure_reading,
)
from fest.experiments.runs import PAIRINGS
from fest.learning.methods import METHODS
from fest.report.claims.catalogue import CLAIMS
from fest.report.claims.rules.base import VERDICT_MEANINGS, VERDICTS
from fest.report.pipeline import reproduce
from fest.settings import READINGS

__all__ = ["add_arguments", "main"]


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
                seed=args.seed, max_steps=caps, pairing=args.pairing,
                structure_runs=base.structure_runs if args.runs is None else None)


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
            reading = structure_reading(args.readings)
            methods += (f"; spiti, texdyna on {', '.join(structure)} "
                        f"({plan.structure_runs or plan.runs} runs, {reading} reading)")
        print(f"  then learning on {', '.join(learned)} with {methods}; "
              f"readings {', '.join(args.readings)}; {plan.runs} runs x {plan.episodes} "
              f"episodes, seed {plan.seed}, {args.workers} worker(s)")
    print(f"  results -> {results_dir}, figures -> {figures_dir}, claims -> {claims}",
          flush=True)


def _say(line: str) -> None:
    print(line, flush=True)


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
    paths = folders(size, results=args.out)
    results_dir = paths["results"]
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
    claims = reproduce(plan, args.domains, args.readings, workers=args.workers,
                       results_dir=results_dir, figures_dir=figures_dir,
                       from_results=args.from_results, smooth=args.smooth,
                       omit_first=args.omit_first, progress=True, methods=args.methods,
                       solve=args.domains, log=_say)
    if args.notebook:
        print(f"wrote {export_notebook_results(load_reproduction(results_dir, size))}")
    _summary(claims, paths["claims"])
    print(f"fest reproduce ({size}): wall time {time.perf_counter() - started:.1f} s")
    return 0
