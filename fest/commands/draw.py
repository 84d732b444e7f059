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
                        help="what the kind needs: dbn, reward: ACTION; cpt: ACTION VARIABLE "
                             "(the others: nothing)")
    parser.add_argument("out", type=Path, metavar="OUT", help="the file: .png or .svg")
    parser.add_argument("--episodes", type=int, default=3, metavar="N",
                        help="est, fest, tree, graph: episodes of the seeded learner whose "
                             "structure is drawn (default: 3)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="est, fest, tree, graph: seed of that learner (default: 0)")


def main(args: argparse.Namespace) -> int:
    """Draw, print the file written, return 0 (a bad request raises UsageError: exit 2)."""
    out = draw(args.kind, args.domain, args.params, args.out, episodes=args.episodes,
               seed=args.seed)
    print(f"wrote {out}")
    return 0
