"""Options and output shared by the commands."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, NoReturn

import numpy as np

from ..errors import ParameterError
from ..models import MODELS, LeadScrewModel, get_model
from ..params import Drive

__all__ = [
    "ArgumentParser",
    "fail",
    "add_drive_options",
    "drive_from_args",
    "model_from_args",
    "parse_assignment",
    "to_jsonable",
    "print_json",
]


def fail(message: str) -> int:
    """Print one line for invalid input and return exit status 2."""
    print(f"leadscrew: error: {message}", file=sys.stderr)
    return 2


class ArgumentParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        sys.exit(fail(f"{message} (see '{self.prog} --help')"))


def parse_assignment(text: str, option: str = "--set") -> tuple[str, float]:
    """Split ``NAME=VALUE`` into a name and a float."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise ParameterError(option, f"expects NAME=VALUE, got {text!r}")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise ParameterError(name.strip(), f"value must be a number, got {value!r}") from None


def add_drive_options(parser: argparse.ArgumentParser, *, model: bool = True) -> None:
    """Add ``--model``, ``--design``, ``--set`` and ``--json``."""
    if model:
        parser.add_argument("--model", default="threads", choices=list(MODELS),
                            help="which of the chapter's models (default: threads)")
    parser.add_argument("--design", metavar="FILE.toml",
                        help="design file; parameters not in it take the defaults (Table 7.1)")
    parser.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                        help="override one parameter, SI units, lam_deg in degrees (repeatable)")
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")


def drive_from_args(args: argparse.Namespace) -> Drive:
    """The drive described by ``--design`` and ``--set``."""
    drive = Drive.load(args.design) if args.design else Drive()
    changes = dict(parse_assignment(s) for s in args.set)
    return drive.replace(**changes) if changes else drive


def model_from_args(args: argparse.Namespace) -> LeadScrewModel:
    """The model chosen by ``--model`` for the drive of :func:`drive_from_args`."""
    return get_model(args.model, drive_from_args(args))


def to_jsonable(obj: Any) -> Any:
    """Convert NumPy scalars and arrays (complex as [re, im]) to plain JSON data."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    return obj


def print_json(data: Any) -> None:
    """Print ``data`` as one JSON document on stdout."""
    print(json.dumps(to_jsonable(data), indent=2))
