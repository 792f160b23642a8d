"""Command ``simulate``: one nonlinear stick-slip run, as in Section 7.4."""

from __future__ import annotations

import argparse
import sys
import time
from typing import TextIO

from ._common import (
    add_drive_options,
    add_figure_options,
    add_simulation_options,
    initial_condition,
    model_from_args,
    print_json,
    register_file_option,
)

__all__ = ["register"]

#: Wall time between two progress lines [s]: rewritten in place on a terminal, else one line each.
PROGRESS_INTERVAL_S = {"terminal": 0.5, "file": 5.0}


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` command to the CLI.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``leadscrew`` parser.
    """
    p = sub.add_parser("simulate",
                       help="nonlinear stick-slip simulation: frequency, amplitude, Poincare points")
    add_drive_options(p)
    add_simulation_options(p)
    p.add_argument("--mu-s", type=float, default=None,
                   help="deprecated: the drive's breakaway coefficient, use --set mu_s=VALUE")
    p.add_argument("--max-wall", type=float, default=600.0, metavar="S",
                   help="stop the run after this wall time [s] (default 600)")
    p.add_argument("--plot", choices=["phase", "time", "spectrum"], default="phase",
                   help="figure written by -o (default: the phase portrait)")
    p.add_argument("--save", metavar="FILE.npz", help="write the arrays of the run")
    register_file_option(p, "save", "--save", (".npz",))
    p.add_argument("--no-progress", action="store_true",
                   help="no progress line on stderr (also off with --json)")
    add_figure_options(p, data=False)
    p.set_defaults(func=cmd_simulate)


def cmd_simulate(args: argparse.Namespace) -> int:
    from ..simulation import check_options, simulate

    model = model_from_args(args)
    ic = initial_condition(args, model)
    check_options(model, t_end=args.t_end, discard=args.discard, ic=ic, friction=args.friction,
                             rtol=args.rtol, atol=args.atol, mu_s=args.mu_s, backend=args.backend,
                             max_wall_s=args.max_wall)
    if args.mu_s is not None:  # after the checks: a refused value stays one line
        print("leadscrew: warning: --mu-s is deprecated and will be removed in the next release; it sets "
              "the drive's mu_s: use --set mu_s=VALUE", file=sys.stderr)
        model = model.with_drive(model.drive.replace(mu_s=args.mu_s))
    progress = None if args.json or args.no_progress else Progress(args.t_end)
    try:
        res = simulate(model, t_end=args.t_end, ic=ic, friction=args.friction, rtol=args.rtol,
                       atol=args.atol, backend=args.backend, max_wall_s=args.max_wall, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    s = res.summary(args.discard)
    if args.output:
        res.plot(args.plot, discard=args.discard).savefig(args.output)
    if args.save:
        res.save(args.save)
    if args.json:  # NaN (no frequency of a decayed motion, an empty window) is not JSON: null
        keys = ("dominant_frequency_hz", "amplitude_rad", "poincare", "stick_fraction", "n_events", "wall_s",
                "decayed", "success", "message", "contact_force_min_N", "contact_force_max_N",
                "flank_reversal_fraction", "amplitude_about_mean_rad", "nut_amplitude_m", "regularity",
                "period")
        print_json({**{k: s[k] for k in keys}, "backend": res.backend})  # NaN becomes null
    else:
        print(f"{model.title}: {res.message}")
        freq = ("none (decayed to steady sliding)" if s["decayed"]
                else f"{s['dominant_frequency_hz']:.5g} Hz")
        print(f"  dominant frequency {freq}, "
              f"max |y1| {s['amplitude_rad']:.5g} rad, "
              f"stuck {100 * s['stick_fraction']:.3g} % of t >= {args.discard:g} s")
        print(f"  {s['n_events']} mode switches, {len(s['poincare'])} Poincare points, "
              f"wall {s['wall_s']:.3g} s")
    return 0 if res.success else 1


class Progress:
    """How far a run has come, one line on stderr: simulated time of ``t_end`` and wall time.

    The first line comes once :data:`PROGRESS_INTERVAL_S` of wall time has passed (a
    short run prints nothing); on a terminal the line is rewritten in place.

    Parameters
    ----------
    t_end : float, [s]
        Simulated time of the run.
    stream : file, optional
        Where to write; ``sys.stderr`` when omitted.
    """

    def __init__(self, t_end: float, stream: TextIO | None = None) -> None:
        self.t_end = t_end
        self.stream = sys.stderr if stream is None else stream
        self.terminal = self.stream.isatty()
        self.interval = PROGRESS_INTERVAL_S["terminal" if self.terminal else "file"]
        self.start = self.last = time.perf_counter()
        self.shown = False

    def __call__(self, t: float) -> None:
        """Show the simulated time ``t`` [s] reached, if the interval has passed since the last line."""
        now = time.perf_counter()
        if now - self.last < self.interval:
            return
        self.last = now
        line = (f"leadscrew simulate: t = {t:.4g} of {self.t_end:g} s ({100 * t / self.t_end:.0f} %), "
                f"wall {now - self.start:.1f} s")
        self.stream.write(f"\r{line}\033[K" if self.terminal else f"{line}\n")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the line rewritten in place on a terminal."""
        if self.shown and self.terminal:
            self.stream.write("\n")
            self.stream.flush()
