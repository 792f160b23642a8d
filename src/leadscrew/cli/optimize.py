"""Command ``optimize``: robust damper sizing over an uncertainty box.

Stable interface (other tooling calls it)::

    leadscrew optimize --model M --tune NAME:LO:HI ... --uncertain NAME:LO:HI[:log] ...
                       --set ... --objective max-margin --json

prints ``{"damping": {NAME: value}, "margin": alpha (verified, 1/s), "worst_case":
{NAME: value}, "iterations": n, "wall_s": t, ...}``. ``--objective min-damping
--min-margin ALPHA`` minimizes the damping cost instead. Exit status 0 on success,
1 when the requirement cannot be met (status "infeasible", reported with the best
margin reachable and the mechanism; for max-margin: no damping within the bounds gives
a positive margin), when the NLP ended worse than the start or nominal design (status
"fallback": that design is printed) or the scenario exchange did not converge, 2 for
invalid input. An unbounded growth rate (the kinematic constraint) prints "margin": null.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import ParameterError
from ._common import (
    add_drive_options,
    add_figure_options,
    add_friction_option,
    model_from_args,
    parse_assignment,
    parse_ranges,
    print_json,
)

__all__ = ["register"]

#: leadscrew.design.OBJECTIVES, repeated so that the CLI starts without importing the design package
#: (tests/test_cli_drive.py checks that they agree).
OBJECTIVES = ("max-margin", "min-damping")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``optimize`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of the top-level parser.
    """
    p = sub.add_parser("optimize", help="damping that keeps steady sliding stable with a margin over a box")
    add_drive_options(p)
    add_friction_option(p)
    p.add_argument("--tune", metavar="NAME:LO:HI", action="append", required=True,
                   help="damping coefficient to choose (c, cc, c1) and its bounds, SI units (repeatable)")
    p.add_argument("--uncertain", metavar="NAME:LO:HI[:log]", action="append", required=True,
                   help="uncertain parameter and its range, SI units; ':log' scans it logarithmically "
                        "(repeatable)")
    p.add_argument("--objective", choices=list(OBJECTIVES), default="max-margin",
                   help="maximize the worst-case decay margin, or minimize the damping cost "
                        "sum(w * value / hi) subject to --min-margin (default: max-margin)")
    p.add_argument("--min-margin", type=float, metavar="ALPHA",
                   help="required worst-case decay margin [1/s] (min-damping objective)")
    p.add_argument("--weight", metavar="NAME=W", action="append", default=[],
                   help="cost weight of a tuned coefficient (default 1; repeatable)")
    p.add_argument("--min-damping-ratio", type=float, metavar="ZETA",
                   help="required smallest modal damping ratio over the box [-] (2-DOF models)")
    p.add_argument("--scan", type=int, metavar="N",
                   help="scan points per uncertain axis (default: about 2500 in all)")
    p.add_argument("--max-iter", type=int, default=25, help="most scenario NLPs per phase (default 25)")
    p.add_argument("--progress", action="store_true", help="print one line per iteration on stderr")
    add_figure_options(p, data=False)
    p.set_defaults(func=cmd_optimize)



def cmd_optimize(args: argparse.Namespace) -> int:
    from .._grid import check_job_size
    from ..design import optimize_damping

    model = model_from_args(args)
    tune = parse_ranges(args.tune, "--tune", log=False)
    uncertain = parse_ranges(args.uncertain, "--uncertain", log=True)
    weights = dict(parse_assignment(s, "--weight") for s in args.weight)
    if args.scan is not None and args.scan < 2:
        raise ParameterError("--scan", f"needs at least 2 points per axis, got {args.scan}")
    if args.scan is not None:
        check_job_size(float(args.scan) ** len(uncertain), 2048,
                       f"a scan of {args.scan} points on each of {len(uncertain)} uncertain axes",
                       label="--scan",
                       hint="use fewer scan points per axis")
    if args.max_iter < 1:
        raise ParameterError("--max-iter", f"must be at least 1, got {args.max_iter}")
    res = optimize_damping(model, tune, uncertain, objective=args.objective, min_margin=args.min_margin,
                           weights=weights or None, min_damping_ratio=args.min_damping_ratio,
                           scan_points=args.scan, max_iter=args.max_iter, progress=args.progress)
    if args.output:
        res.plot().savefig(args.output)
    if args.json:
        print_json(res.summary())
    else:
        print(f"{model.title}: {res.objective}, {res.status} after {res.iterations} iterations "
              f"({res.wall_s:.2f} s)")
        for name, value in res.damping.items():
            lo, hi = res.tune_bounds[name]
            nominal = res.nominal_damping[name]
            print(f"  {name:4s} = {value:.6g}   (bounds {lo:g} .. {hi:g}, nominal {nominal:g})")
        worst = ", ".join(f"{k} = {v:.6g}" for k, v in res.worst_case.items())
        print(f"  verified worst-case margin alpha = {res.margin:.6g} 1/s at {worst}")
        print(f"  smallest damping ratio over the box = {res.damping_ratio:.4g} [-]")
        cert = res.certificate
        if cert is not None and cert.margin_lower is not None:
            print(f"  certified worst-case margin: {cert.margin_lower:.6g} .. {cert.margin_upper:.6g} 1/s "
                  "(proved for every point of the box)")
        elif cert is not None:
            print(f"  certificate: {cert.verdict}, worst {cert.margin_upper:.6g} 1/s at {cert.worst_point}")
        print(f"  nominal damping: worst-case margin {res.nominal_margin:.6g} 1/s")
        if res.mechanism:
            print(f"  mechanism at the worst case: {res.mechanism}")
        if res.sensitivity:
            print(f"  sensitivity of the {res.sensitivity_of} to each bound, per unit of the bound:")
        for key, value in res.sensitivity.items():
            print(f"    d/d {key:10s} = {value:.4g}")
        if args.output:
            print(f"wrote {args.output}")
    if not res.success:
        print(f"leadscrew: {res.status}: {res.message}", file=sys.stderr)
        return 1
    return 0
