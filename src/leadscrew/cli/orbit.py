"""Command ``orbit``: the stick-slip limit cycle as a periodic orbit, its Floquet multipliers."""

from __future__ import annotations

import argparse

from ._common import (
    FIGURE_SUFFIXES,
    add_drive_options,
    add_orbit_start_options,
    initial_condition,
    model_from_args,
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
    add_orbit_start_options(p)
    p.add_argument("--plot", metavar="FIG.png", help="write the orbit and its multipliers to this figure")
    register_file_option(p, "plot", "--plot", FIGURE_SUFFIXES)
    p.set_defaults(func=cmd_orbit)


def cmd_orbit(args: argparse.Namespace) -> int:
    from ..orbits import periodic_orbit

    model = model_from_args(args)
    orbit = periodic_orbit(model, t_end=args.t_end, ic=initial_condition(args, model), period_k=args.period_k,
                           friction=args.friction)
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
