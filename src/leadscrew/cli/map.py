"""Command ``map``: stability map over two parameters (verdict, abscissa, mechanism)."""

from __future__ import annotations

import argparse
from pathlib import Path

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
    p.add_argument("--workers", type=int, default=2, metavar="N", help="threads (default: 2)")
    add_figure_options(p)
    p.set_defaults(func=cmd_map)


def cmd_map(args: argparse.Namespace) -> int:
    from ..maps import stability_map

    xs, ys = parse_grid(args.x, "--x"), parse_grid(args.y, "--y")
    model = model_from_args(args)
    result = stability_map(model, (xs.name, xs.values()), (ys.name, ys.values()), workers=args.workers)
    if args.data:
        result.save(Path(args.data))
    if args.output:
        result.plot(style=args.style, title=f"{model.title}: {ys.name} over {xs.name}").savefig(args.output)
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
