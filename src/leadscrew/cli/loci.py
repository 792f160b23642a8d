"""Commands ``intervals``, ``loci`` and ``poles``: the eigenvalues along one parameter.

``sweep`` is the 0.1 name of ``loci``; it still works for one release and says so.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import ParameterError
from ._common import (
    add_drive_options,
    add_figure_options,
    add_friction_option,
    add_param_options,
    check_npz,
    emit,
    model_from_args,
    param_values,
    save_npz,
)

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the commands of this module.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subparsers.
    """
    p = sub.add_parser("intervals", help="unstable ranges of one parameter, edges refined to 1e-6")
    add_drive_options(p)
    add_friction_option(p)
    add_param_options(p, n=401)
    add_figure_options(p)
    p.set_defaults(func=cmd_intervals)

    for name, help_text in (("loci", "eigenvalues along one parameter: real parts and frequencies"),
                            ("sweep", "deprecated name of 'loci'")):
        p = sub.add_parser(name, help=help_text)
        add_drive_options(p)
        add_friction_option(p)
        add_param_options(p)
        add_figure_options(p)
        p.set_defaults(func=cmd_loci)

    p = sub.add_parser("poles", help="pole-zero map of the exported system, or a pole cloud over --param")
    add_drive_options(p)
    add_friction_option(p)
    add_param_options(p, required=False, range_required=False)
    p.add_argument("--channel", default="theta_i:x", metavar="INPUT:OUTPUT",
                   help="channel of the pole-zero map (default theta_i:x)")
    add_figure_options(p)
    p.set_defaults(func=cmd_poles)


def cmd_intervals(args: argparse.Namespace) -> int:
    from .._grid import verdicts
    from ..loci import eigenvalue_loci, unstable_intervals
    from ..params import UNITS

    model = model_from_args(args)
    values = param_values(args)
    intervals = unstable_intervals(model, args.param, values[0], values[-1], log=args.log, n=args.n)
    if args.output:
        title = f"{model.title}: unstable {args.param}"
        eigenvalue_loci(model, args.param, values).plot(title=title).savefig(args.output)
    if args.data:
        save_npz(args.data, {"values": UNITS[args.param], "unstable": UNITS[args.param]},
                 values=values, verdict=verdicts(model, args.param, values),
                 unstable=np.asarray(intervals, dtype=float).reshape(-1, 2), param=args.param)

    def print_text(s: dict) -> None:
        if not s["unstable"]:
            print(f"{model.title}: stable (or marginal) for {args.param} in {values[0]:g} .. {values[-1]:g}")
        for lo, hi in s["unstable"]:
            print(f"unstable for {lo:.7g} < {args.param} < {hi:.7g} [{UNITS[args.param]}]")

    return emit(args, {"param": args.param, "unstable": [list(iv) for iv in intervals]}, print_text)


def _loci(args: argparse.Namespace, model):
    from ..loci import eigenvalue_loci

    if args.data:
        check_npz(args.data)
    return eigenvalue_loci(model, args.param, param_values(args))


def cmd_loci(args: argparse.Namespace) -> int:
    if args.command == "sweep":
        print("leadscrew: warning: `sweep` is deprecated and will be removed in 0.3; use `loci`",
              file=sys.stderr)
    model = model_from_args(args)
    loci = _loci(args, model)
    if args.output:
        loci.plot(title=f"{model.title}: eigenvalues against {args.param}").savefig(args.output)
    if args.data:
        loci.save(args.data)
    return emit(args, loci.summary(), _print_loci)


def _print_loci(s: dict) -> None:
    print(f"{s['model']} model, {s['param']} from {s['range'][0]:g} to {s['range'][1]:g} [{s['unit']}]")
    if not s["unstable"]:
        print("  no unstable range")
    for lo, hi in s["unstable"]:
        print(f"  unstable for {lo:.7g} < {s['param']} < {hi:.7g}")
    for b in s["boundaries"]:
        print(f"  boundary {s['param']} = {b['value']:.7g}: eigenvalue crosses at {b['frequency_hz']:.5g} Hz")
    for c in s["coalescence"]:
        print(f"  coalescence ({c['kind']}) at {s['param']} = {c['value']:.7g}, {c['frequency_hz']:.5g} Hz")


def cmd_poles(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    if args.param:
        if not args.range:
            raise ParameterError("--range", "a pole cloud over --param needs --range LO HI")
        loci = _loci(args, model)
        if args.output:
            loci.plot_poles().savefig(args.output)
        if args.data:
            loci.save(args.data)
        return emit(args, loci.summary(), _print_loci)
    lin = model.linearize()
    inp, sep, out = args.channel.partition(":")
    if not sep:
        raise ParameterError("--channel", f"expects INPUT:OUTPUT, got {args.channel!r}")
    poles, zeros = lin.eigenvalues, np.asarray(lin.channel(inp, out).zeros())
    if args.output:
        from ..plotting.locus import plot_pole_zero

        plot_pole_zero(lin, input=inp, output=out).savefig(args.output)
    if args.data:
        save_npz(args.data, {"poles": "1/s", "zeros": "1/s"}, poles=poles, zeros=zeros, channel=args.channel)

    def print_text(s: dict) -> None:
        print(f"{model.title}, channel {inp} -> {out}: steady sliding is {s['verdict']}")
        print("  poles [1/s]: " + ", ".join(f"{z:.5g}" for z in poles))
        print("  zeros [1/s]: " + ", ".join(f"{z:.5g}" for z in zeros))

    return emit(args, {"model": model.name, "channel": args.channel, "poles": poles, "zeros": zeros,
                       "verdict": lin.analyze().verdict}, print_text)
