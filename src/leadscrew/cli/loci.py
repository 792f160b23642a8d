"""Commands ``intervals``, ``sweep``, ``locus``, ``nyquist`` and ``poles``: stability in one parameter."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .._grid import axis_values, check_points, verdicts
from ..errors import ParameterError
from ..models import LeadScrewModel
from ._common import add_drive_options, add_figure_options, model_from_args, print_json

__all__ = ["register"]


def _add_param(p: argparse.ArgumentParser, *, required: bool = True, range_required: bool = True,
               n: int = 400) -> None:
    p.add_argument("--param", required=required, metavar="NAME",
                   help="the varied parameter (SI units, lam_deg in degrees)")
    p.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"), required=range_required,
                   help="range of the parameter")
    p.add_argument("--log", action="store_true", help="log-spaced values (needs LO > 0)")
    p.add_argument("-n", "--n", type=int, default=n, help=f"number of values (default {n})")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the commands of this module.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subparsers.
    """
    p = sub.add_parser("intervals", help="unstable ranges of one parameter, edges refined to 1e-6")
    add_drive_options(p)
    _add_param(p, n=401)
    add_figure_options(p)
    p.set_defaults(func=cmd_intervals)

    p = sub.add_parser("sweep", help="eigenvalues along one parameter: real parts and frequencies")
    add_drive_options(p)
    _add_param(p)
    add_figure_options(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("locus", help="exact root locus in a rank-one affine parameter (kc, cc, mu, ...)")
    add_drive_options(p)
    _add_param(p, range_required=False)
    add_figure_options(p)
    p.set_defaults(func=cmd_locus)

    p = sub.add_parser("nyquist", help="Nyquist plot of the parameter loop; crossings = boundaries")
    add_drive_options(p)
    p.add_argument("--param", required=True, metavar="NAME", help="the gain parameter")
    add_figure_options(p)
    p.set_defaults(func=cmd_nyquist)

    p = sub.add_parser("poles", help="pole-zero map of the exported system, or a pole cloud over a sweep")
    add_drive_options(p)
    _add_param(p, required=False, range_required=False)
    p.add_argument("--channel", default="theta_i:x", metavar="INPUT:OUTPUT",
                   help="channel of the pole-zero map (default theta_i:x)")
    add_figure_options(p)
    p.set_defaults(func=cmd_poles)


def _values(args: argparse.Namespace) -> np.ndarray:
    check_points(args.n, "--n")
    return axis_values(args.param, *args.range, args.n, log=args.log, label="--range")


def _check_npz(path: str) -> None:
    if Path(path).suffix.lower() != ".npz":
        raise ParameterError("--data", f"this command writes .npz files, got {path!r}")


def _save_npz(path: str, units: dict[str, str], **arrays) -> None:
    _check_npz(path)
    np.savez(path, units=json.dumps(units), **arrays)


def _written(args: argparse.Namespace) -> None:
    if not args.json:
        for f in (args.output, args.data):
            if f:
                print(f"wrote {f}")


def cmd_intervals(args: argparse.Namespace) -> int:
    from ..loci import eigenvalue_loci, unstable_intervals

    model = model_from_args(args)
    values = _values(args)
    intervals = unstable_intervals(model, args.param, values[0], values[-1], log=args.log, n=args.n)
    if args.output:
        title = f"{model.title}: unstable {args.param}"
        eigenvalue_loci(model, args.param, values).plot(title=title).savefig(args.output)
    if args.data:
        from ..params import UNITS

        _save_npz(args.data, {"values": UNITS[args.param], "unstable": UNITS[args.param]},
                  values=values, verdict=verdicts(model, args.param, values),
                  unstable=np.asarray(intervals, dtype=float).reshape(-1, 2), param=args.param)
    if args.json:
        print_json({"param": args.param, "unstable": [list(iv) for iv in intervals]})
    else:
        from ..params import UNITS

        if not intervals:
            print(f"{model.title}: stable (or marginal) for {args.param} in {values[0]:g} .. {values[-1]:g}")
        for lo, hi in intervals:
            print(f"unstable for {lo:.7g} < {args.param} < {hi:.7g} [{UNITS[args.param]}]")
    _written(args)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..loci import eigenvalue_loci

    model = model_from_args(args)
    sw = eigenvalue_loci(model, args.param, _values(args))
    if args.output:
        sw.plot(title=f"{model.title}: eigenvalues against {args.param}").savefig(args.output)
    if args.data:
        _check_npz(args.data)
        sw.save(args.data)
    return _emit(args, sw.summary(), _print_sweep)


def _print_sweep(s: dict) -> None:
    print(f"{s['model']} model, {s['param']} from {s['range'][0]:g} to {s['range'][1]:g} [{s['unit']}]")
    if not s["unstable"]:
        print("  no unstable range")
    for lo, hi in s["unstable"]:
        print(f"  unstable for {lo:.7g} < {s['param']} < {hi:.7g}")
    for b in s["boundaries"]:
        print(f"  boundary {s['param']} = {b['value']:.7g}: eigenvalue crosses at {b['frequency_hz']:.5g} Hz")
    for c in s["coalescence"]:
        print(f"  coalescence ({c['kind']}) at {s['param']} = {c['value']:.7g}, {c['frequency_hz']:.5g} Hz")


def _loop(model: LeadScrewModel, param: str):
    from ..locus import parameter_loop

    return parameter_loop(model, param)


def _emit(args: argparse.Namespace, summary: dict, print_text) -> int:
    """Print a summary (JSON, or text by ``print_text``) and the files written."""
    if args.json:
        print_json(summary)
    else:
        print_text(summary)
    _written(args)
    return 0


def _print_loop(s: dict) -> None:
    print(f"{s['model']} model, loop L(s) = a1/a0 in {s['param']} (nominal {s['nominal']:.6g} {s['unit']})")
    if s["conservative"]:
        print("  undamped: L(i w) is real; the boundaries are frequency coalescences")
    for c in s["crossings"]:
        tag = "boundary" if c["boundary"] else "crossing (verdict unchanged)"
        print(f"  {tag}: {s['param']}* = {c['p_star']:.7g} {s['unit']} at {c['frequency_hz']:.5g} Hz")
    mg = s["margins"]
    state = "stable" if mg["stable"] else "not stable"
    print(f"  nominal design is {state}")
    for side, word in (("lower", "below"), ("upper", "above")):
        v, factor = mg[side], mg[side + "_factor"]
        where = "none within a factor 1e4" if v is None else f"{v:.7g} {s['unit']} (x{factor:.4g})"
        print(f"  nearest boundary {word}: {where}")


def cmd_locus(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    loop = _loop(model, args.param)
    gains = _values(args) if args.range else loop.default_gains(args.n)
    if args.output:
        loop.plot_locus(gains=gains).savefig(args.output)
    if args.data:
        rl = loop.root_locus(gains)
        _save_npz(args.data, {"gains": loop.unit, "loci": "1/s", "a0": "characteristic polynomial part",
                              "a1": f"per {loop.unit}"},
                  gains=rl.gains, loci=rl.loci, a0=loop.a0, a1=loop.a1, param=loop.param)
    return _emit(args, loop.summary(), _print_loop)


def cmd_nyquist(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    loop = _loop(model, args.param)
    if args.output:
        loop.plot_nyquist().savefig(args.output)
    if args.data:
        resp = loop.nyquist()
        c = loop.crossings()
        _save_npz(args.data, {"omega": "rad/s", "L": f"1/({loop.unit})", "p_star": loop.unit,
                              "crossing_omega": "rad/s"},
                  omega=np.abs(resp.contour.imag), L=np.asarray(loop.loop(resp.contour)).ravel(),
                  p_star=c.p_star, crossing_omega=c.omega, param=loop.param)
    return _emit(args, loop.summary(), _print_loop)


def cmd_poles(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    if args.param:
        from ..loci import eigenvalue_loci

        if not args.range:
            raise ParameterError("--range", "a pole cloud over --param needs --range LO HI")
        sw = eigenvalue_loci(model, args.param, _values(args))
        if args.output:
            sw.plot_poles().savefig(args.output)
        if args.data:
            _check_npz(args.data)
            sw.save(args.data)
        summary = sw.summary()
        if args.json:
            print_json(summary)
        else:
            _print_sweep(summary)
        _written(args)
        return 0
    lin = model.linearize()
    inp, sep, out = args.channel.partition(":")
    if not sep:
        raise ParameterError("--channel", f"expects INPUT:OUTPUT, got {args.channel!r}")
    from ..locus import siso_channel

    sys = siso_channel(lin, inp, out)
    poles, zeros = lin.eigenvalues, np.asarray(sys.zeros())
    if args.output:
        from ..plotting.locus import plot_pole_zero

        plot_pole_zero(lin, input=inp, output=out).savefig(args.output)
    if args.data:
        _save_npz(args.data, {"poles": "1/s", "zeros": "1/s"}, poles=poles, zeros=zeros, channel=args.channel)
    summary = {"model": model.name, "channel": args.channel, "poles": poles, "zeros": zeros,
               "verdict": lin.analyze().verdict}
    if args.json:
        print_json(summary)
    else:
        print(f"{model.title}, channel {inp} -> {out}: steady sliding is {summary['verdict']}")
        print("  poles [1/s]: " + ", ".join(f"{z:.5g}" for z in poles))
        print("  zeros [1/s]: " + ", ".join(f"{z:.5g}" for z in zeros))
    _written(args)
    return 0
