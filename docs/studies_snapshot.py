"""Run the studies and keep their figures and printed numbers for the documentation.

The documentation build never runs the studies (some simulate for minutes); it shows
what this script stored. Run it after a change to a study or to what it computes:

    .venv/bin/python docs/studies_snapshot.py              # every study
    .venv/bin/python docs/studies_snapshot.py fig7_04 fig7_17   # some of them

For each ``studies/NAME.py`` it calls ``main(out_dir)`` with ``out_dir`` =
``out/studies/NAME`` (the study's working folder: sweep stores there make a re-run
resume), writes what the study printed (its numbers beside the chapter's) to
``output.txt`` beside its PNGs, and copies the PNGs and ``output.txt`` into
``docs/_static/studies/NAME`` (or ``--out DIR/NAME``). ``make docs`` then shows them on
the page "Reproducing the chapter".
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import sys
import time
from pathlib import Path

from leadscrew.studies import Study, list_studies

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "_static" / "studies"
WORK = ROOT / "out" / "studies"


class _Tee(io.TextIOBase):
    """Write to several text streams at once (the console and the captured output)."""

    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self):
        for stream in self.streams:
            stream.flush()


def run_study(study: Study, out_root: Path, *, full: bool) -> float:
    """Run one study in its working folder, publish to ``out_root / <script stem>``.

    Returns its wall time [s].
    """
    script = study.path
    work = WORK / script.stem
    work.mkdir(parents=True, exist_ok=True)
    for old in work.glob("*.png"):
        old.unlink()
    captured = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(_Tee(sys.stdout, captured)):
        study.run(work, full=full)
    wall_s = time.perf_counter() - start
    # Paths relative to the repository, so the published text does not name this machine.
    (work / "output.txt").write_text(captured.getvalue().replace(f"{ROOT}/", ""))
    out = out_root / script.stem
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    for path in [*sorted(work.glob("*.png")), work / "output.txt"]:
        shutil.copyfile(path, out / path.name)
    return wall_s


def main(argv: list[str] | None = None) -> int:
    """Command line: the studies to run (all by default), ``--out``, ``--full``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="study names or prefixes, e.g. fig7_04 (default: all)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"default: {DEFAULT_OUT}")
    parser.add_argument("--full", action="store_true", help="the chapter's resolution (slower)")
    args = parser.parse_args(argv)
    studies = list_studies()
    if args.names:
        studies = [s for s in studies if any(s.path.stem.startswith(n) for n in args.names)]
    failed = []
    for study in studies:
        print(f"== {study.path.stem}", flush=True)
        try:
            wall_s = run_study(study, args.out, full=args.full)
        except Exception as exc:  # noqa: BLE001 - report and go on with the other studies
            failed.append(study.path.stem)
            print(f"!! {study.path.stem} failed: {type(exc).__name__}: {exc}", flush=True)
            continue
        print(f"== {study.path.stem}: {wall_s:.1f} s", flush=True)
    if failed:
        print("failed:", ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
