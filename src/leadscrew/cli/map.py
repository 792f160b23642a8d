"""Command ``map``: stability map over two parameters (verdict, abscissa, mechanism)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import ParameterError
from ..mechanisms import MECHANISMS
from ._common import (
    add_drive_options,
    add_figure_options,
    add_friction_option,
    model_from_args,
    parse_grid,
    print_json,
)

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``map`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the top-level parser.
    """
    p = sub.add_parser("map", help="stability map over two parameters (Figs. 7.1, 7.3, 7.5, 7.7, 7.18)")
    add_drive_options(p)
    add_friction_option(p)
    for axis in ("x", "y"):
        p.add_argument(f"--{axis}", required=True, metavar="NAME:LO:HI:N[:log]",
                       help=f"parameter and grid of the {axis} axis")
    p.add_argument("--style", choices=["hatch", "bw", "mechanism"], default="hatch",
                   help="hatched unstable regions by mechanism, black stable / white unstable, or unstable "
                        "regions coloured by mechanism")
    p.add_argument("--contours", nargs="?", const="auto", metavar="LEVELS",
                   help="draw labelled contours of the growth rate (spectral abscissa) [1/s] on the figure: "
                        "alone for 7 levels, N for N levels, or the levels, e.g. --contours=-200,-50,0,50")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="threads (default: 2)")
    add_figure_options(p)
    p.set_defaults(func=cmd_map)


def cmd_map(args: argparse.Namespace) -> int:
    from ..maps import stability_map

    xs, ys = parse_grid(args.x, "--x"), parse_grid(args.y, "--y")
    contours = parse_contours(args.contours)
    model = model_from_args(args)
    result = stability_map(model, (xs.name, xs.values()), (ys.name, ys.values()), workers=args.workers)
    if args.data:
        result.save(Path(args.data))
    if args.output:
        result.plot(style=args.style, title=f"{model.title}: {ys.name} over {xs.name}", contours=contours,
                    design=True).savefig(args.output)
    summary = result.summary()
    if args.json:
        print_json(summary)
        return 0
    ny, nx = result.shape
    print(f"{model.title}: {ny} x {nx} map of {ys.name} over {xs.name} in {result.wall_s:.3g} s")
    print(f"  unstable fraction: {summary['unstable_fraction']:.4f}")
    for flag, text in MECHANISMS.items():
        frac = float(result.has_mechanism(flag).mean())
        if frac:
            print(f"  {text}: {frac:.4f} of the grid")
    for path in (args.data, args.output):
        if path:
            print(f"  wrote {path}")
    return 0


def parse_contours(text: str | None) -> bool | int | list[float]:
    """The ``contours`` of :func:`leadscrew.plotting.maps.plot_map` from ``--contours``.

    Parameters
    ----------
    text : str or None
        None (no option): False; ``"auto"`` (the option alone): True; an integer: that
        many levels; else comma-separated levels [1/s].

    Raises
    ------
    ParameterError
        For a count below 1 or a level that is not a finite number.
    """
    if text is None:
        return False
    if text == "auto":
        return True
    if text.strip().isdigit():
        if int(text) < 1:
            raise ParameterError("--contours", f"needs at least 1 level, got {text}")
        return int(text)
    try:
        levels = [float(v) for v in text.split(",")]
    except ValueError:
        raise ParameterError("--contours", f"expects N or comma-separated levels in 1/s, "
                                           f"got {text!r}") from None
    if not all(math.isfinite(v) for v in levels):
        raise ParameterError("--contours", f"levels must be finite numbers, got {text!r}")
    return levels
