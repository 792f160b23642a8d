"""Commands ``locus`` and ``nyquist``: the exact root locus and Nyquist plot in one parameter."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from ._common import (
    add_drive_options,
    add_figure_options,
    add_friction_option,
    add_param_options,
    emit,
    model_from_args,
    param_values,
    save_npz,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..models import LeadScrewModel

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the commands of this module.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subparsers.
    """
    p = sub.add_parser("locus", help="exact root locus in a rank-one affine parameter (kc, cc, mu, ...)")
    add_drive_options(p)
    add_friction_option(p)
    add_param_options(p, range_required=False)
    add_figure_options(p)
    p.set_defaults(func=cmd_locus)

    p = sub.add_parser("nyquist", help="Nyquist plot of the parameter loop; crossings = boundaries")
    add_drive_options(p)
    add_friction_option(p)
    p.add_argument("--param", required=True, metavar="NAME", help="the gain parameter")
    add_figure_options(p)
    p.set_defaults(func=cmd_nyquist)


def _loop(model: LeadScrewModel, param: str):
    from ..locus import parameter_loop

    return parameter_loop(model, param)


def _print_loop(s: dict) -> None:
    print(f"{s['model']} model, loop L(s) = a1/a0 in {s['param']} (nominal {s['nominal']:.6g} [{s['unit']}])")
    if s["conservative"]:
        print("  undamped: L(i w) is real; the boundaries are frequency coalescences")
    for c in s["crossings"]:
        tag = "boundary" if c["boundary"] else "crossing (verdict unchanged)"
        print(f"  {tag}: {s['param']}* = {c['p_star']:.7g} [{s['unit']}] at {c['frequency_hz']:.5g} Hz")
    mg = s["margins"]
    state = "stable" if mg["stable"] else "not stable"
    print(f"  nominal design is {state}")
    for side, word in (("lower", "below"), ("upper", "above")):
        v, factor = mg[side], mg[side + "_factor"]
        where = "none within a factor 1e4" if v is None else f"{v:.7g} [{s['unit']}] (x{factor:.4g})"
        print(f"  nearest boundary {word}: {where}")


def cmd_locus(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    loop = _loop(model, args.param)
    gains = param_values(args) if args.range else loop.default_gains(args.n)
    if args.output:
        loop.plot_locus(gains=gains).savefig(args.output)
    if args.data:
        rl = loop.root_locus(gains)
        save_npz(args.data, {"gains": loop.unit, "loci": "1/s", "a0": "characteristic polynomial part",
                              "a1": f"per {loop.unit}"},
                  gains=rl.gains, loci=rl.loci, a0=loop.a0, a1=loop.a1, param=loop.param)
    return emit(args, loop.summary(), _print_loop)


def cmd_nyquist(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    loop = _loop(model, args.param)
    if args.output:
        loop.plot_nyquist().savefig(args.output)
    if args.data:
        resp = loop.nyquist()
        c = loop.crossings()
        save_npz(args.data, {"omega": "rad/s", "L": f"1/({loop.unit})", "p_star": loop.unit,
                              "crossing_omega": "rad/s"},
                  omega=np.abs(resp.contour.imag), L=np.asarray(loop.loop(resp.contour)).ravel(),
                  p_star=c.p_star, crossing_omega=c.omega, param=loop.param)
    return emit(args, loop.summary(), _print_loop)
