"""Options and output shared by the commands."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from .._json import to_jsonable
from ..errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from ..models import LeadScrewModel
    from ..params import Drive

__all__ = [
    "ArgumentParser",
    "fail",
    "add_drive_options",
    "add_friction_option",
    "drive_from_args",
    "model_from_args",
    "parse_assignment",
    "print_json",
    "GridSpec",
    "parse_grid",
    "add_figure_options",
    "parse_ranges",
    "add_simulation_options",
    "add_backend_option",
    "add_param_options",
    "param_values",
    "save_npz",
    "check_npz",
    "emit",
    "FIGURE_SUFFIXES",
    "DATA_SUFFIXES",
    "register_file_option",
    "check_output",
    "check_output_dir",
    "check_file_options",
    "initial_condition",
    "add_orbit_start_options",
]

#: leadscrew.models.MODELS and FRICTION_LAWS, repeated so that the parser is built without importing
#: the models (CasADi, Numba); tests/test_cli_drive.py checks that they agree.
MODEL_NAMES = ("threads", "supports", "3dof")
FRICTION_LAWS = ("book", "exact")

#: Suffixes of the figure formats Matplotlib writes.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff",
                   ".webp", ".pgf", ".raw", ".rgba")
#: Suffixes of the data files (NumPy archive, netCDF).
DATA_SUFFIXES = (".npz", ".nc")

#: Numbers an option may take even when they start with a minus sign, e.g. ``-1e5``
#: and ``-inf`` (argparse alone takes ``-1e5`` for an option and refuses it).
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


def fail(message: str) -> int:
    """Print one line for invalid input and return exit status 2.

    Parameters
    ----------
    message : str
        What is wrong; printed after ``leadscrew: error:`` on stderr.

    Returns
    -------
    int
        The exit status 2.
    """
    print(f"leadscrew: error: {message}", file=sys.stderr)
    return 2


class ArgumentParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, exit status 2.

    Negative numbers in any notation (``-1e5``, ``-.5``, ``-inf``) are values, not
    options: ``--range -1e5 1e6`` works.

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`argparse.ArgumentParser`.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line with a pointer to ``--help`` and exit with status 2.

        Parameters
        ----------
        message : str
            argparse's description of the usage error.
        """
        sys.exit(fail(f"{_not_applicable(message) or message} (see '{self.prog} --help')"))


#: Commands that take ``--friction`` (filled in by :func:`add_friction_option`).
_FRICTION_COMMANDS: list[str] = []


def _not_applicable(message: str) -> str | None:
    """A clearer message when ``--friction`` is given to a command that has no friction law."""
    if message.startswith("unrecognized arguments") and "--friction" in message.split():
        commands = ", ".join(sorted(p.split()[-1] for p in _FRICTION_COMMANDS))
        return f"--friction does not apply to this command; the friction law is an option of {commands}"
    return None


def parse_assignment(text: str, option: str = "--set") -> tuple[str, float]:
    """Split ``NAME=VALUE`` into a name and a float.

    Parameters
    ----------
    text : str
        The assignment as typed, e.g. ``kc=2e5``.
    option : str, optional
        The option it came from, named in the error message.

    Returns
    -------
    name : str
    value : float

    Raises
    ------
    ParameterError
        If there is no ``=`` or the value is not a number.
    """
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise ParameterError(option, f"expects NAME=VALUE, got {text!r}")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise ParameterError(name.strip(), f"value must be a number, got {value!r}") from None


def add_drive_options(parser: argparse.ArgumentParser, *, model: bool = True) -> None:
    """Add ``--model``, ``--design``, ``--set`` and ``--json``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    model : bool, optional
        Whether to add ``--model`` (commands that always use one model omit it).
    """
    if model:
        parser.add_argument("--model", default="threads", choices=list(MODEL_NAMES),
                            help="which of the chapter's models (default: threads)")
    parser.add_argument("--design", metavar="FILE.toml",
                        help="design file; parameters not in it take the defaults (Table 7.1)")
    parser.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                        help="override one parameter, SI units, lam_deg in degrees (repeatable)")
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")


def add_friction_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--friction {book,exact}``, the sliding law of the thread friction (default book).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; :func:`model_from_args` gives the model this law.
    """
    _FRICTION_COMMANDS.append(parser.prog)
    parser.add_argument("--friction", choices=list(FRICTION_LAWS), default="book",
                        help="sliding law of the thread friction: the book's rm theta' / cos(lam) "
                             "along sgn(theta') or the exact sliding velocity; it matters for the linear "
                             "model where the coefficient has a slope mu'_ss (default: book)")


def drive_from_args(args: argparse.Namespace) -> Drive:
    """The drive described by ``--design`` and ``--set``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of a parser set up by :func:`add_drive_options`.
    """
    from ..params import Drive

    drive = Drive.load(args.design) if args.design is not None else Drive()
    changes = dict(parse_assignment(s) for s in args.set)
    return drive.replace(**changes) if changes else drive


def model_from_args(args: argparse.Namespace) -> LeadScrewModel:
    """The model chosen by ``--model`` for the drive of :func:`drive_from_args`.

    With the friction law of ``--friction`` (:func:`add_friction_option`) where the
    command has it, else the book's.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of a parser set up by :func:`add_drive_options`.
    """
    from ..models import get_model

    drive = drive_from_args(args)
    model = get_model(args.model, drive, friction=getattr(args, "friction", "book"))
    _check_used(model, args)
    return model


def _check_used(model: LeadScrewModel, args: argparse.Namespace) -> None:
    """Refuse a ``--set`` of a parameter the model does not use; warn of one in ``--design``.

    A design file may describe the drive for every model, so its values of parameters
    this model leaves out (where they differ from the defaults) only earn a warning.

    Raises
    ------
    ParameterError
        Naming the first ``--set`` parameter that does not enter the model.
    """
    from ..params import DEFAULTS, Drive

    for text in args.set:
        name, _ = parse_assignment(text)
        if name not in model.parameters:
            raise ParameterError(name, f"does not enter the {model.name} model, which uses "
                                       f"{', '.join(model.parameters)}")
    if args.design is not None:
        design = Drive.load(args.design).as_dict()
        unused = [k for k, v in design.items() if k not in model.parameters and v != DEFAULTS[k]]
        if unused:
            print(f"leadscrew: warning: the {model.name} model does not use {', '.join(unused)} of "
                  f"{args.design}", file=sys.stderr)


def print_json(data: Any) -> None:
    """Print ``data`` as one JSON document on stdout.

    Parameters
    ----------
    data : object
        Anything :func:`to_jsonable` converts.
    """
    print(json.dumps(to_jsonable(data), indent=2, allow_nan=False))


@dataclass(frozen=True)
class GridSpec:
    """A parameter axis from ``NAME:LO:HI:N[:log]`` (or ``NAME:LO:HI[:log]`` without N).

    Attributes
    ----------
    name : str
        Drive parameter name (see :data:`leadscrew.params.PARAMETER_NAMES`).
    lo, hi : float
        Range of the axis, in the parameter's unit (:data:`leadscrew.params.UNITS`).
    n : int or None
        Number of points; None when the spec has no N.
    log : bool
        Whether the points are log-spaced.
    option : str
        The option the spec came from, named in errors.
    """

    name: str
    lo: float
    hi: float
    n: int | None
    log: bool
    option: str = "n"

    def values(self) -> np.ndarray:
        """The grid values (``n`` points, log-spaced when ``log``)."""
        from .._grid import axis_values

        if self.n is None:
            raise ParameterError(self.name, "this option needs a number of points: NAME:LO:HI:N[:log]")
        return axis_values(self.name, self.lo, self.hi, self.n, log=self.log, label=self.option)


def parse_grid(text: str, option: str, *, with_n: bool = True) -> GridSpec:
    """Parse ``NAME:LO:HI:N[:log]`` (``with_n``) or ``NAME:LO:HI[:log]``.

    Parameters
    ----------
    text : str
        The spec as typed, e.g. ``kc:1e4:1e6:50:log``.
    option : str
        The option it came from, named in error messages.
    with_n : bool, optional
        Whether the spec carries the number of points N.

    Returns
    -------
    GridSpec

    Raises
    ------
    ParameterError
        Naming ``option`` for a malformed spec, an unknown parameter name, an empty
        or inverted range (LO >= HI), N < 2, or a log axis that is not positive.
    """
    from .._grid import check_points, check_range
    from ..params import PARAMETER_NAMES, unknown_name_error

    parts = text.split(":")
    log = bool(parts) and parts[-1].lower() == "log"
    if log:
        parts = parts[:-1]
    form = "NAME:LO:HI:N[:log]" if with_n else "NAME:LO:HI[:log]"
    if len(parts) != (4 if with_n else 3):
        raise ParameterError(option, f"expects {form}, got {text!r}")
    name = parts[0]
    if name not in PARAMETER_NAMES:
        raise unknown_name_error(name, PARAMETER_NAMES)
    try:
        lo, hi = float(parts[1]), float(parts[2])
        n = int(parts[3]) if with_n else None
    except ValueError:
        raise ParameterError(option, f"expects {form} with numbers, got {text!r}") from None
    check_range(name, lo, hi, log=log, label=option)
    if n is not None:
        check_points(n, option)
    return GridSpec(name, lo, hi, n, log, option)


def add_figure_options(parser: argparse.ArgumentParser, *, data: bool = True) -> None:
    """Add ``-o/--output FIG.png`` and, optionally, ``--data FILE``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    data : bool, optional
        Whether to add ``--data`` for the arrays behind the figure.
    """
    parser.add_argument("-o", "--output", metavar="FIG.png", help="write the figure to this file")
    register_file_option(parser, "output", "-o", FIGURE_SUFFIXES)
    if data:
        parser.add_argument("--data", metavar="FILE",
                            help="write the arrays behind the figure (.npz, or .nc for netCDF)")
        register_file_option(parser, "data", "--data", DATA_SUFFIXES)


def parse_ranges(specs: list[str], option: str, *, log: bool) -> dict[str, tuple]:
    """Parse repeated ``NAME:LO:HI[:log]`` options into ``{name: (lo, hi[, log])}``.

    Parameters
    ----------
    specs : list of str
        The option's values.
    option : str
        The option's name, for messages (``--tune``).
    log : bool
        Whether a log form is allowed (then each value is ``(lo, hi, log)``).

    Raises
    ------
    ParameterError
        For a malformed range, a log form where none is allowed, or a name given twice.
    """
    out: dict[str, tuple] = {}
    for text in specs:
        g = parse_grid(text, option, with_n=False)
        if g.log and not log:
            raise ParameterError(option, f"a tuned range has no log form, got {text!r}")
        if g.name in out:
            raise ParameterError(option, f"{g.name} is given twice")
        out[g.name] = (g.lo, g.hi, g.log) if log else (g.lo, g.hi)
    return out


def add_backend_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--backend {auto,exact,idas,regularized}`` (see :func:`leadscrew.simulation.simulate`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    parser.add_argument("--backend", choices=["auto", "exact", "idas", "regularized", "hybrid"],
                        default="auto", metavar="{auto,exact,idas,regularized}",
                        help="stick-slip simulator: exact (closed-form affine modes), idas (the general "
                             "engine), regularized (smooth friction); auto (default) is exact where every "
                             "mode is affine, else idas; 'hybrid' is a deprecated name of idas")


def add_simulation_options(parser: argparse.ArgumentParser, *, discard: float = 2.0) -> None:
    """Add ``--t-end``, ``--discard``, ``--ic``, ``--friction``, ``--rtol``, ``--atol`` and ``--backend``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    discard : float, [s]
        Default of ``--discard``.
    """
    parser.add_argument("--t-end", type=float, default=4.0, metavar="T",
                        help="simulated time [s] (default: 4)")
    parser.add_argument("--discard", type=float, default=discard, metavar="TD",
                        help=f"transient left out of the analysis [s] (default: {discard:g})")
    parser.add_argument("--ic", metavar="NAME=VALUE", action="append", default=[],
                        help="initial deviation from steady sliding of a state (y1, y2, y1dot, y2dot; "
                             "y1..y6 for 3dof) [rad, rad/s; m, m/s], repeatable; default the chapter's "
                             "y1dot = -Omega/2")
    add_friction_option(parser)
    parser.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance (default: 1e-8)")
    parser.add_argument("--atol", type=float, default=1e-10, help="absolute tolerance (default: 1e-10)")
    add_backend_option(parser)


# ------------------------------------------------------------------ one varied parameter
def add_param_options(p: argparse.ArgumentParser, *, required: bool = True, range_required: bool = True,
                      n: int = 400) -> None:
    """Add ``--param NAME``, ``--range LO HI``, ``--log`` and ``-n N``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    required : bool, optional
        Whether ``--param`` is required.
    range_required : bool, optional
        Whether ``--range`` is required.
    n : int, optional
        Default number of values.
    """
    p.add_argument("--param", required=required, metavar="NAME",
                   help="the varied parameter (SI units, lam_deg in degrees)")
    p.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"), required=range_required,
                   help="range of the parameter")
    p.add_argument("--log", action="store_true", help="log-spaced values (needs LO > 0)")
    p.add_argument("-n", "--n", type=int, default=n, help=f"number of values (default {n})")


def param_values(args: argparse.Namespace) -> np.ndarray:
    """The values of ``--param`` from ``--range``, ``--log`` and ``-n`` (checked).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_param_options`.
    """
    from .._grid import axis_values, check_points

    check_points(args.n, "--n")
    return axis_values(args.param, *args.range, args.n, log=args.log, label="--range")


def save_npz(path: str, units: dict[str, str], **arrays: Any) -> None:
    """Write ``arrays`` and their ``units`` (JSON) to a ``.npz`` file given by ``--data``.

    Parameters
    ----------
    path : str
        The file; must end in ``.npz``.
    units : dict of str to str
        Unit of each array.
    **arrays : array_like
        The arrays.
    """
    check_npz(path)
    np.savez(path, units=json.dumps(units), **arrays)


def check_npz(path: str) -> None:
    """Refuse a ``--data`` path that is not a ``.npz`` file.

    Parameters
    ----------
    path : str
        The path given.
    """
    if Path(path).suffix.lower() != ".npz":
        raise ParameterError("--data", f"this command writes .npz files, got {path!r}")


def emit(args: argparse.Namespace, summary: dict, print_text: Callable[[dict], None]) -> int:
    """Print a summary (JSON with ``--json``, else text by ``print_text``) and the files written.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options with ``json``, ``output`` and ``data``.
    summary : dict
        The result's summary.
    print_text : callable
        Prints the summary as text.

    Returns
    -------
    int
        Exit status 0.
    """
    if args.json:
        print_json(summary)
    else:
        print_text(summary)
        for f in (args.output, args.data):
            if f:
                print(f"wrote {f}")
    return 0


# ------------------------------------------------------------------ output paths
def register_file_option(parser: argparse.ArgumentParser, dest: str, option: str,
                         suffixes: tuple[str, ...] | None) -> None:
    """Declare that option ``dest`` names a file (``suffixes``) or, with None, a directory to write.

    :func:`check_file_options` (called by :func:`leadscrew.cli.main` before any work)
    then checks every such path by :func:`check_output` or :func:`check_output_dir`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    dest : str
        The attribute of the parsed options.
    option : str
        The option as the user types it, for messages.
    suffixes : tuple of str or None
        Accepted suffixes (lower case, with the dot); None for a directory.
    """
    files = dict(parser.get_default("_file_options") or {})
    files[dest] = (option, suffixes)
    parser.set_defaults(_file_options=files)


def check_file_options(args: argparse.Namespace) -> None:
    """Check every output path of a parsed command line (see :func:`register_file_option`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    """
    for dest, (option, suffixes) in (getattr(args, "_file_options", None) or {}).items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        if suffixes is None:
            check_output_dir(value, option)
        else:
            check_output(value, option, suffixes)


def _special(path: Path) -> bool:
    """Whether ``path`` lies in a kernel file system (/proc, /sys, /dev)."""
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError):
        return False
    return any(resolved == Path(r) or Path(r) in resolved.parents for r in ("/proc", "/sys", "/dev"))


def _writable_dir(directory: Path, option: str) -> None:
    if not directory.exists():
        raise ParameterError(option, f"directory {str(directory)!r} does not exist; create it first")
    if not directory.is_dir():
        raise ParameterError(option, f"{str(directory)!r} is not a directory")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ParameterError(option, f"cannot write in {str(directory)!r} (read-only file system or no "
                             "permission)")
    try:
        if os.statvfs(directory).f_flag & os.ST_RDONLY:
            raise ParameterError(option, f"{str(directory)!r} is on a read-only file system")
    except (OSError, AttributeError):
        pass


def check_output(path: str | os.PathLike | None, option: str, suffixes: tuple[str, ...]) -> Path | None:
    """The one rule for a file a command writes: checked before any work, so none is lost.

    The path must end in one of ``suffixes`` (a path without one, such as
    ``/dev/full``, is refused rather than given a suffix behind the user's back),
    must not be an existing directory, a dangling symbolic link or a special file,
    must not lie under /proc, /sys or /dev, and its directory must exist and be
    writable. Errors while writing (a full disk) end as one line too, by
    :func:`leadscrew.cli.main`.

    Parameters
    ----------
    path : str or path-like or None
        The path given (None: the option is not used).
    option : str
        The option, for the message (``-o``, ``--data``).
    suffixes : tuple of str
        Accepted suffixes, lower case with the dot.

    Returns
    -------
    Path or None
    """
    if path is None:
        return None
    if not str(path).strip():
        raise ParameterError(option, "needs a file name, got an empty one")
    p = Path(path)
    suffix = p.suffix.lower()
    if not suffix:
        raise ParameterError(option, f"{str(path)!r} has no suffix; name the file with one of "
                             f"{', '.join(suffixes)}")
    if suffix not in suffixes:
        raise ParameterError(option, f"unknown suffix {suffix!r} of {str(path)!r}; use one of "
                             f"{', '.join(suffixes)}")
    if p.is_symlink() and not p.exists():
        raise ParameterError(option, f"{str(path)!r} is a dangling symbolic link")
    if p.is_dir():
        raise ParameterError(option, f"{str(path)!r} is an existing directory, not a file")
    if p.exists() and not p.is_file():
        raise ParameterError(option, f"{str(path)!r} is not a regular file")
    if _special(p):
        raise ParameterError(option, f"{str(path)!r} lies in a kernel file system (/proc, /sys, /dev)")
    _writable_dir(p.parent if str(p.parent) else Path("."), option)
    if p.exists() and not os.access(p, os.W_OK):
        raise ParameterError(option, f"cannot overwrite {str(path)!r} (no permission)")
    return p


def check_output_dir(path: str | os.PathLike, option: str) -> Path:
    """The rule for a directory a command writes into (sweep stores, reports, studies).

    It must not be an existing file or lie under /proc, /sys or /dev; it is created
    if missing, so its nearest existing ancestor must be a writable directory.

    Parameters
    ----------
    path : str or path-like
        The directory given.
    option : str
        The option, for the message (``--out``).
    """
    if not str(path).strip():
        raise ParameterError(option, "needs a directory name, got an empty one")
    p = Path(path)
    if p.is_symlink() and not p.exists():
        raise ParameterError(option, f"{str(path)!r} is a dangling symbolic link")
    if p.exists() and not p.is_dir():
        raise ParameterError(option, f"{str(path)!r} exists and is not a directory")
    if _special(p):
        raise ParameterError(option, f"{str(path)!r} lies in a kernel file system (/proc, /sys, /dev)")
    ancestor = p
    while not ancestor.exists():
        if ancestor.is_symlink():
            raise ParameterError(option, f"{str(ancestor)!r} is a dangling symbolic link")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ParameterError(option, f"{str(ancestor)!r} is not a directory")
    _writable_dir(ancestor, option)
    return p


def initial_condition(args: argparse.Namespace, model: LeadScrewModel) -> dict[str, float]:
    """The chapter's initial condition of ``model`` updated by every ``--ic NAME=VALUE``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options with ``ic`` (a list of ``NAME=VALUE``).
    model : LeadScrewModel
        The model (its :meth:`~leadscrew.LeadScrewModel.default_ic`).

    Returns
    -------
    dict of str to float
        Initial deviations by state name [rad, rad/s; m, m/s].
    """
    ic = dict(model.default_ic())
    for text in args.ic:
        name, value = parse_assignment(text, "--ic")
        ic[name] = value
    return ic


def add_orbit_start_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--ic``, ``--t-end``, ``--period-k`` and ``--friction``: the simulated start of an orbit.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    parser.add_argument("--ic", metavar="NAME=VALUE", action="append", default=[],
                        help="initial deviation of the simulated start (y1, y2, y1dot, y2dot) [rad, rad/s; "
                             "m, m/s], repeatable; default the chapter's y1dot = -Omega/2")
    parser.add_argument("--t-end", type=float, default=1.0, metavar="T",
                        help="duration of the simulated start [s] (default 1)")
    parser.add_argument("--period-k", type=int, default=None, metavar="K",
                        help="returns to the section y1' = 0 per period, 1..8 (default: detected)")
    add_friction_option(parser)
