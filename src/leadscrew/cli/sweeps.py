"""Commands ``bifurcation`` and ``amplitude-map``: resumable sweeps of stick-slip simulations."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from ._common import (
    FIGURE_SUFFIXES,
    add_drive_options,
    add_figure_options,
    add_simulation_options,
    model_from_args,
    parse_assignment,
    parse_grid,
    print_json,
    register_file_option,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..sweeps import AmplitudeMap, BifurcationResult

__all__ = ["register"]



def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: every finished point is stored there; run again to resume")
    register_file_option(p, "out", "--out", None)
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler (tcp://host:8786) to run the points on")
    p.add_argument("--retry-failed", action="store_true",
                   help="simulate again the points stored as failed (e.g. after a simulator fix)")
    p.add_argument("--point-timeout", type=float, metavar="S",
                   help="record a point that runs longer than S seconds as failed and go on (local workers)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_figure_options(p, data=False)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bifurcation`` and ``amplitude-map`` commands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``leadscrew`` command.
    """
    p = sub.add_parser("bifurcation",
                       help="Poincare bifurcation diagram in one parameter (Figs. 7.9, 7.11, 7.13)")
    add_drive_options(p)
    p.add_argument("--param", required=True, metavar="NAME:LO:HI:N[:log]", help="swept parameter and grid")
    add_simulation_options(p, discard=2.0)
    _add_run_options(p)
    p.set_defaults(func=cmd_bifurcation)

    p = sub.add_parser("amplitude-map", help="averaged vibration amplitude over two parameters (Fig. 7.15)")
    add_drive_options(p)
    for axis in ("x", "y"):
        p.add_argument(f"--{axis}", required=True, metavar="NAME:LO:HI:N[:log]",
                       help=f"parameter and grid of the {axis} axis")
    p.add_argument("--row", type=float, metavar="Y", help="mark the grid row nearest to this y value")
    p.add_argument("--column", type=float, metavar="X", help="mark the grid column nearest to this x value")
    p.add_argument("--lines", metavar="FIG.png",
                   help="write the Poincare diagrams along --row and --column (Fig. 7.16) to this file")
    register_file_option(p, "lines", "--lines", FIGURE_SUFFIXES)
    add_simulation_options(p, discard=1.0)
    _add_run_options(p)
    p.set_defaults(func=cmd_amplitude_map)


def _run_kwargs(args: argparse.Namespace) -> dict:
    ic = dict(parse_assignment(s, "--ic") for s in args.ic) or None
    return {"t_end": args.t_end, "discard": args.discard, "ic": ic, "friction": args.friction,
            "rtol": args.rtol, "atol": args.atol, "out_dir": args.out, "workers": args.workers,
            "scheduler": args.scheduler, "retry_failed": args.retry_failed,
            "timeout_s": args.point_timeout, "progress": not args.no_progress,
            # the default is left out of the stored settings, so that sweeps stored before resume
            "options": {"backend": args.backend} if args.backend != "auto" else None}


def _finish(res: BifurcationResult | AmplitudeMap, n: int) -> int:
    """Say on stderr how many points were reused and how many failed; exit 1 if any failed."""
    import sys

    if res.reused:
        print(f"leadscrew: reused {res.reused} of {n} points stored in {res.out_dir}", file=sys.stderr)
    failed = res.failed
    if failed:
        timeouts = sum(str(f.get("error", "")).startswith("timeout") for f in failed)
        extra = f" ({timeouts} timed out)" if timeouts else ""
        print(f"leadscrew: {len(failed)} of {n} points failed{extra}; their errors are listed in the output; "
              "run again with --retry-failed after a fix", file=sys.stderr)
        return 1
    return 0


def _finite_option(value: float | None, option: str) -> None:
    if value is not None and not np.isfinite(value):
        raise ParameterError(option, f"must be a finite number, got {value!r}")


def _fmt(x: float) -> str:
    return f"{x:10.4g}" if np.isfinite(x) else f"{'-':>10}"


def cmd_bifurcation(args: argparse.Namespace) -> int:
    from ..sweeps import bifurcation

    model = model_from_args(args)
    grid = parse_grid(args.param, "--param")
    res = bifurcation(model, grid.name, grid.values(), **_run_kwargs(args))
    if args.output:
        res.plot().savefig(args.output)
    if args.json:
        print_json(res.to_dict())
    else:
        _print_bifurcation(res)
        if args.output:
            print(f"wrote {args.output}")
    return _finish(res, res.values.size)


def _print_bifurcation(res: BifurcationResult) -> None:
    print(f"{res.model}: {res.param} [{res.unit}] swept over {res.values.size} values; "
          f"points in {res.out_dir}")
    for lo, hi in res.linear.unstable:
        print(f"  steady sliding unstable for {lo:.4g} < {res.param} < {hi:.4g}")
    print(f"  {res.param:>10} {'n_poinc':>8} {'f_dom [Hz]':>10} {'max|y1|':>10} {'stick':>10}")
    for i, v in enumerate(res.values):
        line = (f"  {v:10.4g} {res.poincare[i].size:8d} {_fmt(res.dominant_frequency_hz[i])} "
                f"{_fmt(res.amplitude_rad[i])} {_fmt(res.stick_fraction[i])}")
        print(line + (f"  FAILED: {res.errors[i]}" if res.errors[i] else ""))


def cmd_amplitude_map(args: argparse.Namespace) -> int:
    from ..sweeps import amplitude_map

    model = model_from_args(args)
    _finite_option(args.row, "--row")
    _finite_option(args.column, "--column")
    gx, gy = parse_grid(args.x, "--x"), parse_grid(args.y, "--y")
    amap = amplitude_map(model, (gx.name, gx.values()), (gy.name, gy.values()), **_run_kwargs(args))
    row = None if args.row is None else _nearest(amap.y_values, args.row)
    column = None if args.column is None else _nearest(amap.x_values, args.column)
    if args.output:
        amap.plot(row=row, column=column).savefig(args.output)
    if args.lines:
        amap.plot_lines(row if row is not None else amap.y_values.size // 2,
                        column if column is not None else amap.x_values.size // 2).savefig(args.lines)
    if args.json:
        print_json(amap.to_dict())
    else:
        _print_map(amap)
        for path in (args.output, args.lines):
            if path:
                print(f"wrote {path}")
    return _finish(amap, amap.x_values.size * amap.y_values.size)


def _nearest(values: np.ndarray, x: float) -> int:
    """Index of the grid value nearest to x (in log distance on a positive grid)."""
    if values.min() > 0 and x > 0:
        return int(np.argmin(np.abs(np.log(values) - np.log(x))))
    return int(np.argmin(np.abs(values - x)))


def _print_map(amap: AmplitudeMap) -> None:
    print(f"{amap.model}: averaged amplitude of y1 [rad] over {amap.y_param} (rows) x {amap.x_param} "
          f"(columns); points in {amap.out_dir}")
    print(f"  {amap.y_param + ' / ' + amap.x_param:>12} " + " ".join(f"{x:10.3g}" for x in amap.x_values))
    for y, row in zip(amap.y_values, amap.mean_amplitude_rad, strict=True):
        print(f"  {y:12.4g} " + " ".join(_fmt(a) for a in row))
    for f in amap.failed:
        print(f"  FAILED at {amap.x_param}={f['x']:.4g}, {amap.y_param}={f['y']:.4g}: {f['error']}")
