"""The ``fest`` command line (also ``python -m fest``).

Every subcommand is one function decorated with :func:`subcommand`, which names it, gives its
help line and declares its arguments; :func:`build_parser` builds the parser from that registry.
Bad usage (an unknown subcommand, a bad option or value) prints the usage and exits with 2;
an error of fest (``fest.errors.FestError``) prints its message and exits with 1.

Subcommands
-----------
reproduce
    The experiments of Chapter 4, their figures and claims (:mod:`fest.commands.reproduce`), after a
    summary of every enumerable domain solved by value iteration (Alg. 2).
run DOMAIN METHOD
    One experiment (:func:`fest.experiments.runs.run`): the mean of each episode over the runs is
    printed, the whole table written with ``--out``.
bench
    Speed and size ratios measured side by side (:mod:`fest.commands.bench`).
draw KIND DOMAIN [ARG ...] OUT
    Draw a structure or the values of a domain into a PNG or SVG file, e.g.
    ``fest draw dbn coffee DeliverCoffee dbn.svg``. The kinds are the entries of
    :data:`DRAWINGS`; a new kind is one entry there.
exercises export SOURCE OUT
    Write the student copies of the notebooks (:func:`fest.teaching.classroom.export`).
exercises check PATH ...
    Run student notebooks and print a score per exercise
    (:func:`fest.teaching.classroom.check_notebook`);
    exit 0 when every exercise is correct, 1 otherwise.

Usage errors found after parsing (a kind that cannot draw a domain, an unknown action) raise
:class:`UsageError`, which also prints the usage and exits with 2. A subcommand of its own module
(``bench``, ``reproduce``) is registered with :func:`module_subcommand`: the module gives
``add_arguments(parser)`` and ``main(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import fest
from fest.domains import DOMAINS
from fest.errors import FestError
from fest.learning.agents import METHODS
from fest.models.dp import value_iteration
from fest.settings import READINGS

__all__ = ["DRAWINGS", "FIGURE_FORMATS", "REPRODUCE_DOMAINS", "Drawing", "UsageError", "argument",
           "build_parser", "count", "draw", "main", "markdown_table", "module_subcommand",
           "solve_domain", "start_state_value", "subcommand", "write_summary"]

#: Domains whose state space is too large to enumerate with default options.
NOT_ENUMERABLE = ("distractors",)
#: Domains that ``fest reproduce`` solves by default, in ``fest.DOMAINS`` order.
REPRODUCE_DOMAINS = tuple(name for name in DOMAINS if name not in NOT_ENUMERABLE)
#: Stopping threshold of value iteration in ``fest reproduce``.
THETA = 1e-8
#: Column order of the summary table.
SUMMARY_COLUMNS = ("domain", "states", "actions", "gamma", "start_value", "iterations",
                   "converged", "build_seconds", "solve_seconds")


@dataclass(frozen=True)
class _Argument:
    flags: tuple[str, ...]
    options: dict[str, Any]


@dataclass(frozen=True)
class _Command:
    name: str
    help: str
    run: Callable[[argparse.Namespace], int]
    arguments: tuple[_Argument, ...] = field(default=())
    configure: Callable[[argparse.ArgumentParser], None] | None = None


_COMMANDS: dict[str, _Command] = {}
#: Groups of subcommands (``fest exercises ...``) and their help lines.
_GROUPS = {"exercises": "student copies of the notebooks and their scores"}


class UsageError(FestError, ValueError):
    """Bad usage found once the arguments are parsed; the command prints the usage, exits 2."""


def argument(*flags: str, **options: Any) -> _Argument:
    """Declare one argument of a subcommand: the arguments of ``add_argument``."""
    return _Argument(flags, options)


def subcommand(name: str, help: str, *arguments: _Argument
               ) -> Callable[[Callable[[argparse.Namespace], int]],
                             Callable[[argparse.Namespace], int]]:
    """Register the decorated function as the subcommand ``name``.

    The function receives the parsed arguments and returns the exit code.

    Parameters
    ----------
    name : str
        What the user types after ``fest``.
    help : str
        One line for ``fest --help``.
    *arguments
        Made with :func:`argument`.
    """
    def register(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        _COMMANDS[name] = _Command(name, help, run, arguments)
        return run
    return register


def module_subcommand(name: str, help: str, module: str) -> None:
    """Register the subcommand ``name`` of module ``module`` (e.g. ``"fest.commands.bench"``).

    The module is imported when the parser is built; its ``add_arguments(parser)`` declares
    the options and its ``main(args)`` runs the command and returns the exit code.
    """
    def configure(parser: argparse.ArgumentParser) -> None:
        importlib.import_module(module).add_arguments(parser)

    def run(args: argparse.Namespace) -> int:
        return importlib.import_module(module).main(args)

    _COMMANDS[name] = _Command(name, help, run, configure=configure)


def count(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum``; anything else is a usage error (exit 2).

    Examples
    --------
    >>> count(1)("3")
    3
    >>> count(1)("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be an integer >= 1, got '0'
    """
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}")
        return value
    return parse


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``fest`` command, with every registered subcommand.

    A registered name of two words (``"exercises export"``) is a subcommand of a group
    (``fest exercises``), made on first use.

    Examples
    --------
    >>> args = build_parser().parse_args(["reproduce", "--quick", "--domains", "taxi", "room"])
    >>> args.command, args.quick, args.domains
    ('reproduce', True, ['taxi', 'room'])
    >>> build_parser().parse_args(["exercises", "check", "nb"]).command
    'exercises check'
    """
    parser = argparse.ArgumentParser(
        prog="fest", description="Factored reinforcement learning with Extended Sequence Trees.")
    parser.add_argument("--version", action="version", version=f"fest {fest.__version__}")
    top = parser.add_subparsers(dest="_top", metavar="COMMAND", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for command in _COMMANDS.values():
        *group, name = command.name.split()
        commands = top
        if group:
            if group[0] not in groups:
                holder = top.add_parser(group[0], help=_GROUPS[group[0]],
                                        description=_GROUPS[group[0]])
                groups[group[0]] = holder.add_subparsers(dest=f"_{group[0]}", metavar="COMMAND",
                                                         required=True)
            commands = groups[group[0]]
        sub = commands.add_parser(name, help=command.help, description=command.help)
        for arg in command.arguments:
            sub.add_argument(*arg.flags, **arg.options)
        if command.configure is not None:
            command.configure(sub)
        sub.set_defaults(run=command.run, command=command.name, _parser=sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``fest`` command with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Raises
    ------
    SystemExit
        With code 2 (after printing the usage) on bad usage, 0 after ``--help``.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except UsageError as error:
        args._parser.error(str(error))  # exits with 2
    except FestError as error:
        print(f"fest {args.command}: error: {error}", file=sys.stderr)
        return 1


def start_state_value(env: Any, values: np.ndarray) -> float:
    """Expected value of the start state: ``sum_s p(s) V(s)`` over ``env.initial_distribution()``.

    Parameters
    ----------
    env : fest.domains.base.FactoredEnv
    values : ndarray, shape (S,)
        State values in the order of ``env.to_mdp()``.
    """
    return float(sum(p * values[env.state_index(obs)] for obs, p in env.initial_distribution()))


def solve_domain(name: str, theta: float = THETA) -> dict[str, Any]:
    """Solve domain ``name`` exactly with value iteration (Alg. 2).

    Returns
    -------
    dict
        One row of the summary table: the keys of ``SUMMARY_COLUMNS``. ``build_seconds`` is the
        wall time of ``env.to_mdp()``, ``solve_seconds`` that of value iteration.

    Raises
    ------
    fest.errors.UnknownNameError
        If ``name`` is not a domain.
    fest.errors.StateSpaceTooLargeError
        If the domain cannot be enumerated.
    """
    env = fest.make(name)
    started = time.perf_counter()
    mdp = env.to_mdp()
    built = time.perf_counter()
    solution = value_iteration(mdp, theta=theta)
    solved = time.perf_counter()
    return {"domain": name, "states": mdp.n_states, "actions": mdp.n_actions,
            "gamma": mdp.gamma, "start_value": start_state_value(env, solution.values),
            "iterations": solution.iterations, "converged": solution.converged,
            "build_seconds": built - started, "solve_seconds": solved - built}


def markdown_table(table: pd.DataFrame) -> str:
    """``table`` as a GitHub markdown table (floats with 6 significant digits).

    Examples
    --------
    >>> print(markdown_table(pd.DataFrame({"domain": ["taxi"], "start_value": [1 / 3]})))
    | domain | start_value |
    | --- | --- |
    | taxi | 0.333333 |
    """
    def cell(value: Any) -> str:
        return f"{value:.6g}" if isinstance(value, float) else str(value)

    lines = ["| " + " | ".join(map(str, table.columns)) + " |",
             "| " + " | ".join("---" for _ in table.columns) + " |"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |"
              for row in table.itertuples(index=False)]
    return "\n".join(lines)


def write_summary(table: pd.DataFrame, out: Path) -> list[Path]:
    """Write ``summary.csv``, ``summary.md`` and ``start_values.png`` into ``out`` (created).

    Returns
    -------
    list of Path
        The files written.
    """
    # Figure without pyplot: no backend, no global state, works headless.
    from matplotlib.figure import Figure

    out.mkdir(parents=True, exist_ok=True)
    csv, md, png = out / "summary.csv", out / "summary.md", out / "start_values.png"
    table.to_csv(csv, index=False)
    md.write_text("# Optimal value of the start state (value iteration, Alg. 2)\n\n"
                  + markdown_table(table.round({"build_seconds": 3, "solve_seconds": 3}))
                  + "\n", encoding="utf-8")
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.subplots()
    bars = ax.bar(table["domain"], table["start_value"], color="tab:blue")
    ax.bar_label(bars, fmt="%.3g")
    ax.margins(y=0.12)  # room for the labels above the bars
    ax.set_ylabel("optimal value of the start state")
    ax.set_title(f"Value iteration (theta = {THETA:g})")
    fig.savefig(png, dpi=120, metadata={"Software": None})
    return [csv, md, png]


module_subcommand("reproduce", "the Chapter 4 experiments, their figures and claims, after "
                  "each domain solved exactly", "fest.commands.reproduce")
module_subcommand("bench", "speed and size ratios measured side by side", "fest.commands.bench")


#: Columns of the per-episode means printed by ``fest run``.
RUN_SUMMARY = ("steps", "reward", "reward_per_step", "tree_size")


@subcommand(
    "run", "one experiment: runs x episodes of a method on a domain (fest.experiments.runs.run)",
    argument("domain", choices=list(DOMAINS), metavar="DOMAIN",
             help=f"one of {', '.join(DOMAINS)}"),
    argument("method", choices=list(METHODS), metavar="METHOD",
             help=f"one of {', '.join(list(METHODS))}"),
    argument("--runs", type=count(1), default=10, metavar="N", help="runs (default: 10)"),
    argument("--episodes", type=count(1), default=50, metavar="N",
             help="episodes per run (default: 50)"),
    argument("--seed", type=count(0), default=0, metavar="S", help="master seed (default: 0)"),
    argument("--reading", choices=list(READINGS), default="literal",
             help="settings: a reading of Table 4.1 (fest.settings.READINGS; default: literal)"),
    argument("--max-steps", type=count(1), metavar="N",
             help="cap on the steps of an episode (default: the reading's)"),
    argument("--out", type=Path, metavar="CSV", help="write the whole table (one row per run "
             "and episode) to this CSV file"),
)
def _run(args: argparse.Namespace) -> int:
    from fest.experiments.runs import run

    settings = READINGS[args.reading]
    if args.max_steps is not None:
        settings = settings.replace(max_steps=args.max_steps)
    if args.out is not None and not args.out.parent.is_dir():
        raise UsageError(f"the folder of --out {str(args.out)!r} does not exist")
    table = run(args.domain, args.method, runs=args.runs, episodes=args.episodes,
                seed=args.seed, settings=settings, progress=False)
    means = table.groupby("episode")[list(RUN_SUMMARY)].mean()
    print(f"{args.method} on {args.domain}: {args.runs} runs x {args.episodes} episodes, seed "
          f"{args.seed}, reading {args.reading} (max_steps {settings.max_steps}); mean over runs")
    print(means.to_string(float_format=lambda v: f"{v:.4g}"))
    if args.out is not None:
        table.to_csv(args.out, index=False)
        print(f"wrote {args.out}")
    return 0


@subcommand(
    "exercises export", "write the student copies of notebooks: answers replaced by stubs",
    argument("source", type=Path, help="a notebook or a folder of notebooks (the teacher's)"),
    argument("out", type=Path, help="folder for the student copies (created)"),
)
def _exercises_export(args: argparse.Namespace) -> int:
    from fest.teaching import classroom

    for path in classroom.export(args.source, args.out):
        print(f"wrote {path}")
    return 0


@subcommand(
    "exercises check", "run notebooks and score each exercise (exit 0 when all are correct)",
    argument("notebooks", type=Path, nargs="+", metavar="PATH",
             help="notebooks, or folders of notebooks"),
    argument("--timeout", type=count(1), default=120, metavar="S",
             help="seconds a cell may run (default: 120)"),
)
def _exercises_check(args: argparse.Namespace) -> int:
    from fest.teaching import classroom

    results = []
    for source in args.notebooks:
        for path in classroom.notebook_paths(source):
            results += classroom.check_notebook(path, timeout=args.timeout)
    print(classroom.format_report(results))
    return 0 if all(r.passed for r in results) else 1


@dataclass(frozen=True)
class Drawing:
    """One kind of ``fest draw``: what it shows and how.

    Attributes
    ----------
    help : str
        One line for ``fest draw --help``.
    draw : callable (env, ax, *params) -> object
        Draws into the matplotlib Axes; may raise :class:`UsageError`.
    params : tuple of (name, choices)
        The arguments after the domain: a name for messages and a function of the
        environment giving the allowed values.
    domains : tuple of str
        The domains it can draw.
    figsize : tuple of float
    """

    help: str
    draw: Callable[..., Any]
    params: tuple[tuple[str, Callable[[Any], Sequence[str]]], ...] = ()
    domains: tuple[str, ...] = REPRODUCE_DOMAINS
    figsize: tuple[float, float] = (6.4, 4.8)


def _actions(env: Any) -> Sequence[str]:
    return env.actions


def _draw_values(env: Any, ax: Any) -> None:
    solution = value_iteration(env.to_mdp(), theta=THETA)
    fest.teaching.plotting.plot_grid_values(env, solution.values, solution.policy, ax=ax)
    ax.set_title(f"{env.name}: V* and greedy policy (value iteration)")


def _draw_cpt(env: Any, ax: Any, action: str, variable: str) -> None:
    cpts = env.fmdp.dbns[env.actions.index(action)].cpts
    if variable not in cpts:
        raise UsageError(f"variable {variable!r} has no CPT under {action!r} (it keeps its "
                         f"value); variables with one: {', '.join(cpts)}")
    fest.teaching.plotting.draw_tree(cpts[variable], ax=ax,
                                     title=f"CPT of {variable}' under {action}")


def _variables(env: Any) -> Sequence[str]:
    return [v.name for v in env.variables]


#: The kinds of ``fest draw``; a new kind is one entry.
DRAWINGS: dict[str, Drawing] = {
    "mdp": Drawing("the enumerated MDP as a graph (Fig. 2.1)",
                   lambda env, ax: fest.teaching.plotting.draw_mdp(env.to_mdp(), ax=ax),
                   domains=("example",), figsize=(7, 6)),
    "dbn": Drawing("the DBN of one action (Sec. 2.4.1)",
                   lambda env, ax, action: fest.teaching.plotting.draw_dbn(env.fmdp, action, ax=ax),
                   params=(("action", _actions),), figsize=(5, 5)),
    "cpt": Drawing("the CPT tree of a variable under an action (Fig. 4.1)", _draw_cpt,
                   params=(("action", _actions), ("variable", _variables))),
    "reward": Drawing("the reward tree of an action",
                      lambda env, ax, action: fest.teaching.plotting.draw_tree(
                          env.fmdp.rewards[env.actions.index(action)], ax=ax,
                          title=f"reward tree of {action}"),
                      params=(("action", _actions),)),
    "values": Drawing("optimal values and greedy policy of a grid domain (value iteration)",
                      _draw_values, domains=("room",), figsize=(6, 5.5)),
}
#: Formats of ``fest draw``, by file extension.
FIGURE_FORMATS = (".png", ".svg")


def draw(kind: str, domain: str, params: Sequence[str], out: Path) -> Path:
    """Draw figure ``kind`` of ``domain`` into the file ``out`` (PNG or SVG, by extension).

    Parameters
    ----------
    kind : str
        A key of :data:`DRAWINGS`.
    domain : str
        One of the kind's domains.
    params : sequence of str
        The kind's parameters (e.g. the action of ``dbn``).
    out : Path
        The file; its folder must exist.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    UsageError
        If the kind, domain, number of parameters or a parameter's value is not allowed; the
        message names the bad value and the allowed ones.
    """
    import matplotlib.pyplot as plt

    if kind not in DRAWINGS:
        raise UsageError(f"unknown kind {kind!r}; expected one of {', '.join(DRAWINGS)}")
    drawing = DRAWINGS[kind]
    if domain not in drawing.domains:
        raise UsageError(f"{kind!r} cannot draw domain {domain!r}; it draws "
                         f"{', '.join(drawing.domains)}")
    names = [name for name, _ in drawing.params]
    if len(params) != len(names):
        wanted = " ".join(n.upper() for n in names) or "no arguments"
        raise UsageError(f"{kind!r} takes {wanted} after the domain, got {list(params)}")
    env = fest.make(domain)
    for (name, choices), value in zip(drawing.params, params, strict=True):
        allowed = list(choices(env))
        if value not in allowed:
            raise UsageError(f"{name} {value!r} is not one of {domain}'s: {', '.join(allowed)}")
    if out.suffix.lower() not in FIGURE_FORMATS:
        raise UsageError(f"{str(out)!r} does not end in {' or '.join(FIGURE_FORMATS)}")
    # SVG text stays text (searchable, smaller); no date or version in the file
    metadata = {"Software": None} if out.suffix.lower() == ".png" else {"Date": None}
    with plt.rc_context({"svg.fonttype": "none"}):
        fig, ax = plt.subplots(figsize=drawing.figsize)
        try:
            drawing.draw(env, ax, *params)
            fig.tight_layout()
            fig.savefig(out, dpi=120, metadata=metadata)
        finally:
            plt.close(fig)
    return out


@subcommand(
    "draw", "draw a domain's structure or values into a PNG or SVG file",
    argument("kind", choices=list(DRAWINGS), metavar="KIND",
             help="; ".join(f"{k}: {d.help}" for k, d in DRAWINGS.items())),
    argument("domain", choices=list(DOMAINS), metavar="DOMAIN", help="the domain"),
    argument("params", nargs="*", metavar="ARG",
             help="what the kind needs: dbn, reward: ACTION; cpt: ACTION VARIABLE"),
    argument("out", type=Path, metavar="OUT", help="the file: .png or .svg"),
)
def _draw(args: argparse.Namespace) -> int:
    print(f"wrote {draw(args.kind, args.domain, args.params, args.out)}")
    return 0
