"""Command ``study``: run one of the chapter's figure reproductions, or list them."""

from __future__ import annotations

import argparse

from ..errors import ParameterError
from ..studies import get_study, list_studies
from ._common import print_json, register_file_option

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``study`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the top-level parser.
    """
    p = sub.add_parser("study", help="reproduce a figure of the chapter (studies/), or --list them")
    p.add_argument("name", nargs="?", metavar="NAME", help="study name, e.g. fig7_01")
    p.add_argument("--list", action="store_true", help="list the studies with their titles")
    p.add_argument("--out", default="out", metavar="DIR", help="folder for the figures (default: out)")
    register_file_option(p, "out", "--out", None)
    p.add_argument("--full", action="store_true", help="the chapter's resolution (slower)")
    p.add_argument("--json", action="store_true", help="print the study's numbers as JSON")
    p.set_defaults(func=cmd_study)


def cmd_study(args: argparse.Namespace) -> int:
    if args.list:
        studies = list_studies()
        if args.json:
            print_json([{"name": s.name, "title": s.title, "path": str(s.path)} for s in studies])
        else:
            width = max((len(s.name) for s in studies), default=0)
            for s in studies:
                print(f"{s.name:{width}s}  {s.title}")
        return 0
    if not args.name:
        raise ParameterError("study", "give a study NAME (see 'leadscrew study --list')")
    result = get_study(args.name).run(args.out, full=args.full)
    if args.json:
        print_json(result)
    return 0
