"""The ``leadscrew`` command line.

Each public module of this package adds its commands through a ``register(subparsers)``
function; :func:`main` discovers them, so a new command is a new module. A command module imports the
heavy modules (CasADi, Numba, SciPy, python-control, Matplotlib) inside its command
functions only, so that building the parser, ``--help`` and ``--version`` stay quick. Invalid
input ends with exit status 2 and one line on stderr naming the parameter and the
rule, never a traceback.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys

from .. import __version__
from ..errors import LeadscrewError, ParameterError
from ._common import ArgumentParser, check_file_options, fail

__all__ = ["main", "build_parser"]


def build_parser() -> ArgumentParser:
    """The top-level parser with every command module's subcommands."""
    parser = ArgumentParser(
        prog="leadscrew",
        description="Will a lead screw drive chatter or squeal, why, and what damping fixes it.",
    )
    parser.add_argument("--version", action="version", version=f"leadscrew {__version__}")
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
        check_file_options(args)
        return int(args.func(args) or 0)
    except ParameterError as exc:
        return fail(str(exc))
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        return fail(_os_error(exc))
    except MemoryError:
        return fail("out of memory: the job's arrays do not fit; use fewer points or split the job into "
                    "chunks")
    except RecursionError:
        return fail("input nested too deeply")
    except KeyboardInterrupt:
        print("leadscrew: interrupted", file=sys.stderr)
        return 130
    except LeadscrewError as exc:
        print(f"leadscrew: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, never a traceback
        if os.environ.get("LEADSCREW_DEBUG"):
            raise
        print(f"leadscrew: internal error: {type(exc).__name__}: {' '.join(str(exc).split())[:300]} "
              "(set LEADSCREW_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1


def _broken_pipe() -> int:
    # the reader (e.g. `| head`) closed the pipe: stop quietly, as Unix tools do
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError:
        pass
    return 141


def _os_error(exc: OSError) -> str:
    """One line for a failed read or write: the file and the cause (disk full, read-only, ...)."""
    names = [n for n in (exc.filename, exc.filename2) if n]
    where = f"{names[0]!s}" if names else "a file"
    cause = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
    return f"cannot write or read {where}: {cause}"
