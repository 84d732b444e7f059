"""``fest draw KIND DOMAIN [ARG ...] OUT``: one of the drawings of :mod:`fest.teaching.drawings`."""

from __future__ import annotations

import argparse
from pathlib import Path

from fest.domains import DOMAINS
from fest.teaching.drawings import DRAWINGS, draw

__all__ = ["add_arguments", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``fest draw`` on ``parser``."""
    parser.add_argument("kind", choices=list(DRAWINGS), metavar="KIND",
                        help="; ".join(f"{k}: {d.help}" for k, d in DRAWINGS.items()))
    parser.add_argument("domain", choices=list(DOMAINS), metavar="DOMAIN", help="the domain")
    parser.add_argument("params", nargs="*", metavar="ARG",
                        help="what the kind needs: dbn, reward: ACTION; cpt: ACTION VARIABLE")
    parser.add_argument("out", type=Path, metavar="OUT", help="the file: .png or .svg")


def main(args: argparse.Namespace) -> int:
    """Draw, print the file written, return 0 (a bad request raises UsageError: exit 2)."""
    print(f"wrote {draw(args.kind, args.domain, args.params, args.out)}")
    return 0
