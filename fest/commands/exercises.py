"""``fest exercises export|check``: student copies of the notebooks and their scores."""

from __future__ import annotations

import argparse
from pathlib import Path

from fest.checks import check_folder
from fest.commands.base import count
from fest.errors import InvalidNotebookError, UsageError
from fest.teaching import classroom

__all__ = ["add_check_arguments", "add_export_arguments", "check_main", "export_main"]


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``fest exercises export``."""
    parser.add_argument("source", type=Path,
                        help="a notebook or a folder of notebooks (the teacher's)")
    parser.add_argument("out", type=Path, help="folder for the student copies (created)")


def export_main(args: argparse.Namespace) -> int:
    """Write the student copies; print each file written.

    Raises
    ------
    UsageError
        If the source is not a notebook nor a folder holding one, or the output folder
        cannot be made (checked before anything is written).
    """
    try:
        classroom.notebook_paths(args.source)
    except InvalidNotebookError as error:
        raise UsageError(str(error)) from error
    check_folder(args.out, "output folder")
    for path in classroom.export(args.source, args.out):
        print(f"wrote {path}")
    return 0


def add_check_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``fest exercises check``."""
    parser.add_argument("notebooks", type=Path, nargs="+", metavar="PATH",
                        help="notebooks, or folders of notebooks")
    parser.add_argument("--timeout", type=count(1), default=120, metavar="S",
                        help="seconds a cell may run (default: 120)")


def check_main(args: argparse.Namespace) -> int:
    """Run the notebooks and print a score per exercise.

    Returns 0 when every exercise is correct and 1 otherwise (graded, not all correct).

    Raises
    ------
    UsageError
        If a path is not a notebook nor a folder holding one (checked before any notebook
        runs).
    """
    try:
        paths = [path for source in args.notebooks for path in classroom.notebook_paths(source)]
    except InvalidNotebookError as error:
        raise UsageError(str(error)) from error
    results = []
    for path in paths:
        results += classroom.check_notebook(path, timeout=args.timeout)
    print(classroom.format_report(results))
    return 0 if all(r.passed for r in results) else 1
