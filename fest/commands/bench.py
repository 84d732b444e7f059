"""``fest bench``: speed and size ratios measured side by side in one process.

How each measure is measured: docs/ambiguities.md#bench.

The measures and their goals are :mod:`fest.bench.suite`; this command prints a
header naming the machine and the settings, then one line per measure as it is measured: its
title, its goal and whether it was ``met`` or ``missed`` (``n/a`` where a value is missing,
``no goal`` for a throughput or a footprint), and its numbers. A measure that raises is
reported on its line (``FAILED``, the exception and where it was raised; the traceback goes
to ``failures`` in the JSON file), the other measures still run, and the exit code is 1.

The JSON results go to ``--out`` (default ``bench.json`` in the current folder, which git
ignores), the profiles next to it (``<out stem>_profile.txt``: cProfile listings of measures
1 and 7, the objects and bytes of the structures, and a struct-of-arrays estimate); a missed
goal's line names the sections that show why. The
committed results that notebook 10 reads, ``data/bench.json`` and ``data/bench_profile.txt``
of the repository, are rewritten only with ``--update-committed``.
"""

from __future__ import annotations

import argparse
import io
import json
import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from fest.bench.config import DECAY_MODE_CHOICES, Config
from fest.bench.harness import MIN_REPEATS, machine_info
from fest.bench.suite import MEASURES, PROFILED, TITLES, run_bench
from fest.checks import check_output
from fest.commands.base import count

__all__ = ["COMMITTED_OUT", "DEFAULT_OUT", "add_arguments", "main", "run_and_print"]

#: Where ``fest bench`` writes its JSON results by default (git ignores it).
DEFAULT_OUT = Path("bench.json")
#: The committed results of the repository (``--update-committed``).
COMMITTED_OUT = Path(__file__).resolve().parents[2] / "data" / "bench.json"


def run_and_print(config: Config, out: Path | None = None, profile_out: Path | None = None,
                  only: Iterable[str] | None = None,
                  echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Measure the measures (:func:`fest.bench.suite.run_bench`), print one line
    each, write the JSON and profile files.

    Parameters
    ----------
    config : Config
    out : Path, optional
        The JSON file (parents created); None writes nothing.
    profile_out : Path, optional
        Where the profiles (:data:`fest.bench.suite.PROFILED`) go; default next
        to ``out`` (``<out stem>_profile.txt``); None with ``out`` None discards them.
    only : iterable of str, optional
        Keys of :data:`fest.bench.suite.MEASURES` to measure; default all.
    echo : callable
        Receives each printed line.

    Returns
    -------
    dict
        The results of :func:`fest.bench.suite.run_bench` (and ``"profile"``, the
        profile file, when written).
    """
    machine = machine_info()
    echo(f"machine: {machine['platform']}; {machine['cpu']}; {machine['cores']} cores "
         f"({machine['usable_cores']} usable); python {machine['python']}; numpy "
         f"{machine['numpy']}; gymnasium {machine['gymnasium']}; pymdptoolbox "
         f"{machine['pymdptoolbox']}")
    echo(f"repeats: {config.repeats} interleaved, median of per-repetition ratios; learners: "
         f"Table 4.1 with lambda_=0 (one-step Q, Alg. 3); --decay-mode {config.decay_mode}")
    if profile_out is None and out is not None:
        profile_out = out.with_name(f"{out.stem}_profile.txt")
    profile = io.StringIO()
    results = run_bench(config, only=only, profile=profile, machine=machine,
                        report=lambda key, so_far: echo(_line(key, so_far, config,
                                                              profile_out)))
    if profile_out is not None:
        profile_out.parent.mkdir(parents=True, exist_ok=True)
        profile_out.write_text(profile.getvalue())
        results["profile"] = str(profile_out)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
        echo(f"wrote {out} and {profile_out} in {results['bench_seconds']:.0f} s")
    failures = results["failures"]
    if failures:
        echo(f"{len(failures)} measure(s) failed: {', '.join(failures)}")
    return results


def _line(key: str, results: Mapping[str, Any], config: Config,
          profile: Path | None = None) -> str:
    """The printed line of measure ``key``: title, goal and verdict, numbers (or the failure);
    a missed goal names the sections of ``profile`` that show where the time or memory
    goes."""
    failure = results["failures"].get(key)
    if failure is not None:
        return (f"{TITLES[key]}: FAILED, {failure['error']} (raised at {failure['where']}); "
                "traceback in the JSON file under failures")
    goal = results["goals"][key]
    if goal["goal"] is None:
        verdict = "no goal"
    else:
        met = {True: "met", False: "missed", None: "n/a"}[goal["met"]]
        verdict = f"goal {goal['goal']}: {met}"
        if goal["met"] is False and profile is not None and key in PROFILED:
            verdict += f"; why: {profile}, sections {PROFILED[key]}"
    return f"{TITLES[key]} ({verdict}): {_LINES[key](results['measures'][key], config)}"


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, spec)


def _line_update(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{case} {_fmt(row['ratio'])}x ({row['seconds_b'] * 1e3:.1f} -> "
             f"{row['seconds_a'] * 1e3:.1f} ms; est {row['decay_mode']['est']}, fest "
             f"{row['decay_mode']['fest']})" for case, row in fig.items()]
    return "each at its fastest decay of those timed: " + "; ".join(parts)


def _line_lazy(fig: Mapping[str, Any], config: Config) -> str:
    parts = []
    for case, row in fig.items():
        ratio = "n/a (--decay-mode eager)" if row["ratio"] is None else f"{row['ratio']:.2g}x"
        lazy = "" if row["lazy_seconds"] is None else f", lazy {row['lazy_seconds'] * 1e3:.3f} ms"
        parts.append(f"{case} (size {row['size']}) {ratio}, eager "
                     f"{row['eager_seconds'] * 1e3:.2f} ms{lazy}")
    return "; ".join(parts)


def _sizes(row: Mapping[str, Any]) -> str:
    return (f"{row['ratio_units']:.2f}x units ({row['est_units']} / {row['fest_units']}), "
            f"{row['ratio_bytes']:.2f}x bytes ({row['est_bytes'] / 2**20:.2f} / "
            f"{row['fest_bytes'] / 2**20:.2f} MiB); delta starts {row['ratio_units_delta']:.2f}x"
            f" units ({row['fest-delta_units']}), {row['ratio_bytes_delta']:.2f}x bytes "
            f"({row['fest-delta_bytes'] / 2**20:.2f} MiB)")


def _line_size(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{case} {_sizes(row)}" for case, row in fig.items()]
    q = [f"{case} Q(0), first {q['episodes']} episodes ({q['steps']} steps): delta starts "
         f"{q['ratio_units_delta']:.2f}x units ({q['est_units']} / {q['fest-delta_units']})"
         for case, row in fig.items() if (q := row.get("q_learner"))]
    return (f"EST/F-EST; optimal taxi policy, epsilon 0.1, max_steps {config.size_max_steps}, "
            f"{config.size_episodes} episodes, decay {config.built_mode}: "
            + "; ".join(parts + q))


def _line_env(row: Mapping[str, Any], config: Config) -> str:
    return (f"{_fmt(row['ratio'])}x ({_fmt(row['fest_steps_per_second'], ',.0f')} vs "
            f"{_fmt(row['gymnasium_steps_per_second'], ',.0f')} steps/s)")


def _line_vi(row: Mapping[str, Any], config: Config) -> str:
    if row["ratio"] is None:
        return "n/a (pymdptoolbox not installed)"
    return (f"on a {row['states']}-state MDP, {row['ratio']:.2f}x ({row['seconds_a'] * 1e3:.1f} "
            f"vs {row['seconds_b'] * 1e3:.1f} ms; both to max |V-V*| <= "
            f"{row['target_error']:g}: fest theta={row['fest_theta']:.3g}, "
            f"{row['fest_iterations']} sweeps, error {row['fest_error']:.2g}; pymdptoolbox "
            f"epsilon={row['pymdptoolbox_epsilon']:.3g}, {row['pymdptoolbox_iterations']} "
            f"sweeps, error {row['pymdptoolbox_error']:.2g})")


def _line_agents(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{m} {row['episodes_per_second']:.1f} episodes/s ({row['steps_per_second']:,.0f} "
             f"steps/s, {row['steps']} steps)" for m, row in fig.items()]
    modes = ", ".join(f"{m}={row['decay_mode']}" for m, row in fig.items() if row["decay_mode"])
    return (f"{config.agent_episodes} episodes, lambda_=0, max_steps {config.agent_max_steps} "
            f"(decay {modes}): " + "; ".join(parts))


def _line_memory(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{m} {row['peak_rss_mib']:.1f} MiB (run peak {row['traced_peak_mib']:.2f}, "
             f"kept {row['traced_kept_mib']:.2f} MiB)" for m, row in fig.items()]
    return (f"peak RSS of a child python running {config.memory_episodes} taxi episodes "
            "(none = imports only; run peak / kept = tracemalloc during / after the run): "
            + "; ".join(parts))


def _line_training(fig: Mapping[str, Any], config: Config) -> str:
    parts = [f"{m} {row['ratio']:.2f}x (goal {row['bound']:g}; {row['steps_per_second']:,.0f} "
             f"steps/s, {row['steps']} steps)" for m, row in fig.items() if isinstance(row, dict)]
    return (f"{config.training_episodes} episodes, reading working, gymnasium "
            f"{fig['gymnasium_steps_per_second']:,.0f} steps/s: " + "; ".join(parts))


def _line_footprint(fig: Mapping[str, Any], config: Config) -> str:
    parts = []
    for domain, row in fig.items():
        cells = [f"{name} {_fmt(row[f'{name}/{d}']['bytes_per_unit'], '.0f')} B/unit"
                 f" ({row[f'{name}/{d}']['units']} units) {d}"
                 for d in ("lazy", "eager") for name in ("est", "fest")]
        packed = [f"{name} {_fmt(row[f'{name}/lazy']['packed_bytes_per_unit'], '.1f')} B/unit "
                  "packed" for name in ("est", "fest")]
        ratio = row["ratio/lazy"]
        parts.append(f"{domain}: F-EST/EST {_fmt(ratio['units'])} units, "
                     f"{ratio['bytes']:.2f} bytes (x{_fmt(ratio['bytes_over_units'])}), "
                     f"{ratio['packed_bytes']:.2f} packed bytes "
                     f"(x{_fmt(ratio['packed_bytes_over_units'])}); "
                     + ", ".join(cells + packed))
    return (f"same {config.footprint_episodes} EST-learner episodes (working reading) in both: "
            + "; ".join(parts))


#: The numbers part of each measure's line.
_LINES: dict[str, Callable[[Any, Config], str]] = {
    "update_time": _line_update, "lazy_decay": _line_lazy, "size_distractors": _line_size,
    "env_steps": _line_env, "value_iteration": _line_vi, "agent_episodes": _line_agents,
    "memory": _line_memory, "training": _line_training, "bytes_per_unit": _line_footprint,
    "bytes_vs_units": _line_footprint}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``fest bench`` to ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--quick", "--out", "b.json", "--only", "env_steps"])
    >>> args.quick, args.out, args.repeats, args.decay_mode, args.only
    (True, PosixPath('b.json'), 5, 'auto', ['env_steps'])
    """
    parser.add_argument("--quick", action="store_true",
                        help="every measure tiny (seconds; for tests, the numbers mean little)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="FILE",
                       help=f"the JSON results file (default: {DEFAULT_OUT}, in the current "
                            "folder)")
    where.add_argument("--update-committed", action="store_true",
                       help="write the committed results data/bench.json (and "
                            "data/bench_profile.txt) of the repository instead")
    parser.add_argument("--profile-out", type=Path, default=None, metavar="FILE",
                        help="the profiles: where time and memory go (default: <out "
                             "stem>_profile.txt)")
    parser.add_argument("--repeats", type=count(MIN_REPEATS), default=MIN_REPEATS, metavar="N",
                        help=f"interleaved repetitions per comparison (>= {MIN_REPEATS})")
    parser.add_argument("--seed", type=count(0), default=0, help="master seed (default: 0)")
    parser.add_argument("--decay-mode", choices=DECAY_MODE_CHOICES, default="auto",
                        help="decay mode of the structures of measures 1-3: auto (default) times "
                             "every decay a structure has (measure 1 compares the faster), eager "
                             "never uses lazy decay, lazy only lazy")
    parser.add_argument("--only", nargs="+", choices=MEASURES, default=None, metavar="MEASURE",
                        help=f"measure only these measures (of {', '.join(MEASURES)})")


def main(args: argparse.Namespace) -> int:
    """Run ``fest bench`` with parsed arguments (:func:`add_arguments`).

    Returns
    -------
    int
        0, or 1 when a measure failed (its line says why; the others were measured).

    Raises
    ------
    fest.errors.UsageError
        If the output file's folder does not exist or is not writable (before any work).
    """
    make = Config.quick if args.quick else Config
    out = COMMITTED_OUT if args.update_committed else args.out
    for path in (out, args.profile_out):  # before any measurement
        if path is not None:
            check_output(path)
    results = run_and_print(make(repeats=args.repeats, seed=args.seed, decay_mode=args.decay_mode),
                            out=out, profile_out=args.profile_out, only=args.only)
    return 1 if results["failures"] else 0
