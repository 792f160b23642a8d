"""Command ``certify``: certified robust stability over an uncertainty box.

Stable interface (other tooling calls it)::

    leadscrew certify --model M [--design F] [--set ...] --uncertain NAME:LO:HI[:log] ...
                      [--alpha A] [--margin] [--tol T] [--max-boxes N] [--out CERT.json]
                      [--json] [--plot FILE]

prints ``{"verdict": "certified" | "violated" | "undecided", "alpha_per_s", "witness":
{NAME: value} or null, "witness_spectral_abscissa_per_s", "undecided_fraction",
"boxes", "wall_s", ...}``, and with ``--margin`` also ``"margin_lower_per_s"``,
``"margin_upper_per_s"`` and ``"worst_point"``. Exit status 0 when certified (for
``--margin``: when the lower bound is proved), 1 when violated or undecided, 2 for
invalid input.
"""

from __future__ import annotations

import argparse

from ..errors import ParameterError
from ._common import add_drive_options, model_from_args, parse_ranges, print_json

__all__ = ["register"]

#: leadscrew.certify.MAX_BOXES, repeated so that the CLI starts without importing the certificates
#: (tests/test_cli_drive.py checks that they agree).
MAX_BOXES = 20_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``certify`` command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of the top-level parser.
    """
    p = sub.add_parser("certify", help="prove (or refute) that every drive in a parameter box is stable")
    add_drive_options(p)
    p.add_argument("--uncertain", metavar="NAME:LO:HI[:log]", action="append", required=True,
                   help="uncertain parameter and its range, SI units; ':log' bisects it geometrically "
                        "(1 to 3 times)")
    p.add_argument("--alpha", type=float, default=0.0, metavar="A",
                   help="required decay rate [1/s]: every eigenvalue with real part below -A (default 0)")
    p.add_argument("--margin", action="store_true",
                   help="bracket the worst-case decay rate instead: a proved lower and an attained upper "
                        "bound")
    p.add_argument("--tol", type=float, metavar="T",
                   help="width of the margin bracket [1/s] (default: 1 %% of the margin, at least 0.1)")
    p.add_argument("--max-boxes", type=int, default=MAX_BOXES, metavar="N",
                   help=f"most boxes the branch and bound examines (default {MAX_BOXES})")
    p.add_argument("--out", metavar="CERT.json", help="write the certificate (re-checkable) to this file")
    p.add_argument("--plot", metavar="FILE", help="draw the box subdivision over the stability map")
    p.set_defaults(func=cmd_certify)


def cmd_certify(args: argparse.Namespace) -> int:
    from ..certify import CERTIFIED, certified_margin, certify

    model = model_from_args(args)
    uncertain = parse_ranges(args.uncertain, "--uncertain", log=True)
    if args.max_boxes < 1:
        raise ParameterError("--max-boxes", f"must be at least 1, got {args.max_boxes}")
    if args.margin:
        if args.alpha != 0.0:
            raise ParameterError("--alpha", "is not used with --margin (the margin bracket finds it)")
        cert = certified_margin(model, uncertain, tol=args.tol, max_boxes=args.max_boxes)
    else:
        if args.tol is not None:
            raise ParameterError("--tol", "is the width of the margin bracket: use it with --margin")
        cert = certify(model, uncertain, alpha=args.alpha, max_boxes=args.max_boxes,
                       exhaustive=args.plot is not None)
    if args.out:
        cert.save(args.out)
    if args.plot:
        cert.plot().savefig(args.plot)
    if args.json:
        print_json(cert.summary())
    else:
        names = ", ".join(f"{n} {lo:g} .. {hi:g}{' (log)' if g else ''}"
                          for n, (lo, hi, g) in cert.box.as_dict().items())
        print(f"{model.title}, box {names}")
        print(f"  {cert.verdict} for alpha = {cert.alpha:.6g} 1/s ({cert.boxes} boxes, {cert.wall_s:.2f} s)")
        if cert.witness is not None:
            at = ", ".join(f"{k} = {v:.9g}" for k, v in cert.witness.items())
            print(f"  witness {at}: max Re(lambda) = {cert.witness_abscissa:.6g} 1/s")
        if cert.undecided_fraction > 0:
            print(f"  undecided: {100 * cert.undecided_fraction:.3g} % of the box")
        if args.margin:
            at = ", ".join(f"{k} = {v:.9g}" for k, v in cert.worst_point.items())
            lower = "not proved" if cert.margin_lower is None else f"{cert.margin_lower:.6g}"
            print(f"  worst-case decay rate in [{lower}, {cert.margin_upper:.6g}] 1/s, upper bound at {at}")
        for path in (args.out, args.plot):
            if path:
                print(f"wrote {path}")
    return 0 if cert.verdict == CERTIFIED else 1
