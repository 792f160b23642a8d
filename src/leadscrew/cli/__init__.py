"""The ``leadscrew`` command line.

Each public module of this package adds its commands through a ``register(subparsers)``
function; :func:`main` discovers them, so a new command is a new module. Invalid
input ends with exit status 2 and one line on stderr naming the parameter and the
rule, never a traceback.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys

from ..errors import LeadscrewError, ParameterError
from ._common import ArgumentParser, fail

__all__ = ["main", "build_parser"]


def build_parser() -> ArgumentParser:
    """The top-level parser with every command module's subcommands."""
    parser = ArgumentParser(
        prog="leadscrew",
        description="Will a lead screw drive chatter or squeal, why, and what damping fixes it.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when omitted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ParameterError as exc:
        return fail(str(exc))
    except KeyboardInterrupt:
        print("leadscrew: interrupted", file=sys.stderr)
        return 130
    except LeadscrewError as exc:
        print(f"leadscrew: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # the reader (e.g. `| head`) closed the pipe: stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
