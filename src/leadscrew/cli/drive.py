"""Commands ``info``, ``eig`` and ``export``: the linear model of one drive."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..mechanisms import mechanism_names
from ._common import add_drive_options, add_friction_option, model_from_args, print_json, register_file_option

if TYPE_CHECKING:  # pragma: no cover
    from ..linear import LinearModel, ModalAnalysis
    from ..models import LeadScrewModel

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the commands ``info``, ``eig`` and ``export``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the top-level ``leadscrew`` parser.
    """
    p = sub.add_parser("info", help="parameters, derived quantities and the stability verdict")
    add_drive_options(p)
    add_friction_option(p)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("eig", help="eigenvalues, frequencies, damping ratios and verdict")
    add_drive_options(p)
    add_friction_option(p)
    p.set_defaults(func=cmd_eig)

    p = sub.add_parser("export", help="write the linear model (A, B, C, D, names) to .mat or JSON")
    add_drive_options(p)
    add_friction_option(p)
    p.add_argument("--format", choices=["mat", "json"], help="file format (default: from the suffix)")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="output file (.mat or .json)")
    register_file_option(p, "output", "-o", (".mat", ".json"))
    p.set_defaults(func=cmd_export)


def eig_summary(model: LeadScrewModel, lin: LinearModel, an: ModalAnalysis) -> dict:
    """The stable JSON of ``leadscrew eig``.

    ``mechanism`` names what makes steady sliding unstable (empty when it is not), by
    the rules of :func:`leadscrew.maps.stability_map` at the design point.
    """
    from ..maps import mechanism

    return {
        "model": model.name,
        "friction": model.friction,
        "parameters": {k: float(v) for k, v in model.drive.as_dict().items()},
        "eigenvalues": [[float(z.real), float(z.imag)] for z in an.eigenvalues],
        "spectral_abscissa": an.spectral_abscissa,
        "verdict": an.verdict,
        "mechanism": mechanism_names(mechanism(model)),
        "frequencies_hz": an.frequencies_hz.tolist(),
        "damping_ratios": an.damping_ratios.tolist(),
    }


def _eig_table(an: ModalAnalysis) -> str:
    lines = [f"  {'Re [1/s]':>12} {'Im [1/s]':>12} {'f_d [Hz]':>10} {'f_n [Hz]':>10} {'zeta [-]':>9}"]
    for z, fd, fn, zeta in zip(an.eigenvalues, an.frequencies_hz, an.natural_frequencies_hz,
                               an.damping_ratios, strict=True):
        lines.append(f"  {z.real:12.5g} {z.imag:12.5g} {fd:10.4g} {fn:10.4g} {zeta:9.4f}")
    return "\n".join(lines)


def _verdict_line(model: LeadScrewModel, an: ModalAnalysis) -> str:
    from ..maps import mechanism

    names = mechanism_names(mechanism(model))
    why = f", by {' and '.join(names)}" if names else ""
    return (f"{model.title}: steady sliding is {an.verdict.upper()}{why} "
            f"(spectral abscissa {an.spectral_abscissa:.4g} 1/s)")


def cmd_eig(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    lin = model.linearize()
    an = lin.analyze()
    if args.json:
        print_json(eig_summary(model, lin, an))
    else:
        print(_verdict_line(model, an))
        print(_eig_table(an))
    return 0


def info_summary(model: LeadScrewModel) -> dict:
    """Parameters, derived quantities, analysis and the chapter's criteria."""
    from ..params import DERIVED, UNITS

    d = model.drive
    lin = model.linearize()
    an = lin.analyze()
    out = eig_summary(model, lin, an)
    out["units"] = {k: UNITS[k] for k in model.parameters}
    out["parameters"] = {k: float(getattr(d, k)) for k in model.parameters}
    out["derived"] = {k: (bool(v) if k == "self_locking" else float(v)) for k, v in d.derived().items()}
    out["derived_units"] = {k: unit for k, (unit, _) in DERIVED.items()}
    out["natural_frequencies_hz"] = an.natural_frequencies_hz.tolist()
    crit = model.closed_form_criteria()
    if crit:
        out["criteria"] = crit
    return out


def cmd_info(args: argparse.Namespace) -> int:
    from ..params import DERIVED, DESCRIPTIONS, UNITS

    model = model_from_args(args)
    info = info_summary(model)
    if args.json:
        print_json(info)
        return 0
    d = model.drive
    print(f"Model: {model.title}")
    print("Parameters:")
    for k in model.parameters:
        print(f"  {k:8s} = {getattr(d, k):<12.6g} [{UNITS[k]}]  {DESCRIPTIONS[k]}")
    der = info["derived"]
    print("Derived:")
    lock = "yes" if der["self_locking"] else "no"
    print(f"  self-locking (mu > tan lam = {d.tan_lam:.4g}): {lock}")
    direction = ("load acts along the nut's motion (R Omega > 0)"
                 if d.s > 0 else "load opposes it (R Omega < 0)")
    print(f"  s = sgn(R Omega) = {der['s']:+.0f} [-]: {direction}")
    for k, (unit, meaning) in DERIVED.items():
        if k != "s":
            law = f" (friction law: {model.friction})" if k == "dmu_ss" else ""
            print(f"  {k:8s} = {der[k]:<12.6g} [{unit}]  {meaning}{law}")
    an = model.linearize().analyze()
    print(_verdict_line(model, an))
    print(_eig_table(an))
    if "criteria" in info:
        print("Routh-Hurwitz and undamped criteria:")
        for k, v in info["criteria"].items():
            print(f"  {k:22s} = {np.asarray(v)}")
    elif d.has_slope:
        print("The chapter's closed-form criteria assume mu'_ss = 0; the characteristic polynomial decides.")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    path = model.linearize().save(Path(args.output), format=args.format)
    if args.json:
        print_json({"model": model.name, "file": str(path)})
    else:
        print(f"wrote {path}")
    return 0
