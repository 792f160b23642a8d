"""Command ``orbit``: the stick-slip limit cycle as a periodic orbit, its Floquet multipliers."""

from __future__ import annotations

import argparse

from ._common import (
    FIGURE_SUFFIXES,
    add_drive_options,
    model_from_args,
    parse_assignment,
    print_json,
    register_file_option,
)

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``orbit`` command to the CLI.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``leadscrew`` parser.
    """
    p = sub.add_parser("orbit", help="periodic stick-slip orbit by shooting: period, sequence, multipliers")
    add_drive_options(p)
    p.add_argument("--ic", metavar="NAME=VALUE", action="append", default=[],
                   help="initial deviation of the simulated start (y1, y2, y1dot, y2dot) [rad, rad/s; m, "
                        "m/s], repeatable; default the chapter's y1dot = -Omega/2")
    p.add_argument("--t-end", type=float, default=1.0, metavar="T",
                   help="duration of the simulated start [s] (default 1)")
    p.add_argument("--period-k", type=int, default=None, metavar="K",
                   help="returns to the section y1' = 0 per period, 1..8 (default: detected)")
    p.add_argument("--friction", choices=["book", "exact"], default="book",
                   help="sliding direction of friction: the book's sgn(theta') or the exact sliding velocity")
    p.add_argument("--mu-s", type=float, default=None, help="static friction coefficient (default mu)")
    p.add_argument("--plot", metavar="FIG.png", help="write the orbit and its multipliers to this figure")
    register_file_option(p, "plot", "--plot", FIGURE_SUFFIXES)
    p.set_defaults(func=cmd_orbit)


def cmd_orbit(args: argparse.Namespace) -> int:
    from .._grid import check_parameter
    from ..orbits import periodic_orbit
    from ..simulation import default_ic

    model = model_from_args(args)
    for text in args.set:
        check_parameter(model, parse_assignment(text)[0])
    ic = dict(default_ic(model))
    for text in args.ic:
        name, value = parse_assignment(text, "--ic")
        ic[name] = value
    orbit = periodic_orbit(model, t_end=args.t_end, ic=ic, period_k=args.period_k, friction=args.friction,
                           mu_s=args.mu_s)
    if args.plot:
        orbit.plot().savefig(args.plot)
    s = orbit.summary()
    if args.json:
        print_json(s)
    else:
        print(f"{model.title}: {s['message']}")
        if orbit.success:
            mult = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in orbit.multipliers)
            print(f"  period {s['period_s'] * 1e3:.6g} ms ({s['frequency_hz']:.6g} Hz), sequence "
                  f"{' -> '.join(s['sequence'])}, max |y1| {s['amplitude_rad']:.6g} rad")
            print(f"  multipliers {mult}: {'stable' if orbit.stable else 'unstable'}; residual "
                  f"{s['residual']:.2g}")
        if args.plot:
            print(f"wrote {args.plot}")
    return 0
