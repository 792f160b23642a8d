"""Command ``report``: will the drive chatter, why, and what fixes it, as one HTML page.

::

    leadscrew report [--design FILE.toml] [--model M] [--set NAME=VALUE ...] --out DIR
                     [--uncertain NAME:LO:HI[:log] ...] [--tune NAME:LO:HI ...]
                     [--margin ALPHA] [--no-simulation] [--t-end T] [--discard TD] [--json]

writes ``DIR/report.html`` (self-contained: figures embedded, opens offline) and
``DIR/summary.json`` (every number of the report). One line per stage goes to stderr;
``--json`` prints the summary on stdout, otherwise the short answer is printed. Exit
status 0, or 2 for invalid input.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING

from ._common import (
    add_backend_option,
    add_drive_options,
    add_friction_option,
    model_from_args,
    parse_ranges,
    print_json,
    register_file_option,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..report import DesignReport

__all__ = ["register"]

#: leadscrew.report.DEFAULT_REQUIRED_MARGIN [1/s], repeated so that the CLI starts without importing
#: the report (tests/test_report.py checks that they agree).
DEFAULT_REQUIRED_MARGIN = 10.0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of the top-level parser.
    """
    p = sub.add_parser("report", help="HTML design report: will it chatter, why, and what damping fixes it",
                       description="Will the drive chatter, why, and what fixes it, as one HTML page.")
    add_drive_options(p)
    add_friction_option(p)
    p.add_argument("--out", required=True, metavar="DIR", help="folder for report.html and summary.json")
    register_file_option(p, "out", "--out", None)
    p.add_argument("--uncertain", metavar="NAME:LO:HI[:log]", action="append", default=[],
                   help="uncertainty box of the damper sizing, SI units (repeatable); default: mu within "
                        "+-30 %% and kc (k1 for the support model) within a factor 3 of the design")
    p.add_argument("--tune", metavar="NAME:LO:HI", action="append", default=[],
                   help="damping coefficient to choose and its bounds, SI units (repeatable); default: the "
                        "model's among c 0..0.05, cc 0..5000, c1 0..5000, each upper bound raised to 10 "
                        "times the drive's value when that is larger")
    p.add_argument("--margin", type=float, default=DEFAULT_REQUIRED_MARGIN, metavar="ALPHA",
                   help="decay margin [1/s] a fix must reach: the least damping over the box and the single "
                        f"changes at the design (default {DEFAULT_REQUIRED_MARGIN:g})")
    p.add_argument("--no-simulation", action="store_true", help="skip the stick-slip simulation")
    p.add_argument("--t-end", type=float, default=4.0, metavar="T", help="simulated time [s] (default 4)")
    p.add_argument("--discard", type=float, default=2.0, metavar="TD",
                   help="transient left out of the simulation's numbers [s] (default 2)")
    add_backend_option(p)
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    from ..report import design_report

    start = time.perf_counter()
    model = model_from_args(args)
    rep = design_report(model, uncertain=parse_ranges(args.uncertain, "--uncertain", log=True) or None,
                        tune=parse_ranges(args.tune, "--tune", log=False) or None,
                        simulation=not args.no_simulation, t_end=args.t_end, discard=args.discard,
                        required_margin=args.margin, progress=True, backend=args.backend)
    print("leadscrew report: figures and HTML", file=sys.stderr, flush=True)
    html, summary = rep.save(args.out, command=_command(rep))
    print(f"leadscrew report: wrote {html} and {summary} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr, flush=True)
    if args.json:
        print_json(rep.summary())
    else:
        a = rep.answer
        print(f"{rep.title}: steady sliding is {rep.verdict.upper()}")
        print(f"Will it chatter? {a.chatter}")
        print(f"Why? {a.why}")
        print(f"What fixes it? {a.fix}")
        print(f"Report: {html}")
    return 0


def _command(report: DesignReport) -> str:
    """The ``leadscrew report`` command line that reproduces a report, quoted on its page.

    Every parameter that differs from the default drive as ``--set``, the uncertainty box
    and the tuned bounds where they are not the defaults, ``--no-simulation`` where an
    unstable drive was not simulated; the output folder as ``DIR``.
    """
    from ..models import get_model
    from ..params import DEFAULTS
    from ..report import default_tuning, default_uncertainty

    d = report.drive
    parts = ["leadscrew report", f"--model {report.model}"]
    if report.friction != "book":
        parts.append(f"--friction {report.friction}")
    parts += [f"--set {k}={float(v)!r}" for k, v in d.given().items() if float(v) != DEFAULTS[k]]
    model = get_model(report.model, d)
    if report.uncertain != default_uncertainty(model):
        parts += [f"--uncertain {k}:{lo!r}:{hi!r}" + (":log" if log else "")
                  for k, (lo, hi, log) in report.uncertain.items()]
    if report.damping is not None and report.damping.tune_bounds != default_tuning(model):
        parts += [f"--tune {k}:{lo!r}:{hi!r}" for k, (lo, hi) in report.damping.tune_bounds.items()]
    if report.required_margin != DEFAULT_REQUIRED_MARGIN:
        parts.append(f"--margin {report.required_margin!r}")
    if report.simulation is None and report.analysis.verdict == "unstable":
        parts.append("--no-simulation")
    return " ".join(parts + ["--out DIR"])
