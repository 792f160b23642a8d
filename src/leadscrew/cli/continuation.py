"""Command ``continuation``: a branch of stick-slip orbits over one parameter, with its bifurcations."""

from __future__ import annotations

import argparse
import sys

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
    """Add the ``continuation`` command to the CLI.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``leadscrew`` parser.
    """
    p = sub.add_parser("continuation",
                       help="continue a stick-slip orbit in one parameter (pseudo-arclength, through folds): "
                            "stability, period doubling (switching to the period-2 branch), folds")
    add_drive_options(p)
    p.add_argument("--param", required=True, metavar="NAME", help="the continued parameter (SI units)")
    p.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"),
                   help="range of the parameter")
    p.add_argument("--log", action="store_true", help="step in log of the parameter (needs LO > 0)")
    p.add_argument("--max-points", type=int, default=400, metavar="N", help="branch points at most (400)")
    p.add_argument("--min-points", type=int, default=100, metavar="N",
                   help="the largest step is the range over N (default 100)")
    p.add_argument("--no-switch", action="store_true",
                   help="do not switch to the period-2 branch at a period doubling")
    add_orbit_start_options(p)
    p.add_argument("--brute", type=int, default=0, metavar="N",
                   help="with --plot: draw the brute-force Poincare points of N simulations underneath")
    p.add_argument("--plot", metavar="FIG.png", help="write the bifurcation diagram of the branch")
    register_file_option(p, "plot", "--plot", FIGURE_SUFFIXES)
    p.set_defaults(func=cmd_continuation)


def cmd_continuation(args: argparse.Namespace) -> int:
    import numpy as np

    from ..errors import ParameterError
    from ..orbits import continuation

    model = model_from_args(args)
    ic = initial_condition(args, model)
    if args.brute and args.brute < 2:
        raise ParameterError("--brute", f"needs at least 2 simulations, got {args.brute}")
    lo, hi = args.range
    res = continuation(model, args.param, lo, hi, log=args.log, max_points=args.max_points,
                       min_points=args.min_points, t_end=args.t_end, ic=ic, period_k=args.period_k,
                       friction=args.friction, switch_branches=not args.no_switch)
    if args.plot:
        brute = None
        if args.brute:
            from ..sweeps import bifurcation

            values = np.geomspace(lo, hi, args.brute) if args.log else np.linspace(lo, hi, args.brute)
            brute = bifurcation(model, args.param, values, ic=ic, friction=args.friction, progress=False,
                                workers=1)
        res.plot(brute=brute, title=f"{model.title}: continuation in {args.param}").savefig(args.plot)
    s = res.summary()
    if args.json:
        print_json(s)
        if not res.success:
            print(f"leadscrew: note: {res.message}", file=sys.stderr)
    else:
        print(f"{model.title}: {len(res.values)} orbits over {args.param}; {res.message}")
        for b in s["bifurcations"]:
            z = complex(*b["multiplier"])
            print(f"  {b['type']} at {args.param} = {b['value']:.9g} (multiplier {z.real:.4g}{z.imag:+.4g}j)")
        if len(res.values):
            st = res.values[res.stable]
            print(f"  stable orbits for {args.param} in " + (f"{st.min():.6g} .. {st.max():.6g}" if st.size
                                                              else "none"))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0
