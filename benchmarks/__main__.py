"""Run the benchmarks named on the command line (all when none) and print strict JSON.

``NAME`` runs ``bench_NAME.run()``; ``NAME:PART`` runs only ``bench_NAME.PART()``, a part of it
(e.g. ``bifurcation:backends``).
"""

from __future__ import annotations

import importlib
import json
import pkgutil
import sys
from pathlib import Path

from leadscrew._json import to_jsonable


def main(argv: list[str]) -> int:
    here = Path(__file__).parent
    names = sorted(m.name[len("bench_"):] for m in pkgutil.iter_modules([str(here)])
                   if m.name.startswith("bench_"))
    chosen = argv or names
    unknown = sorted({c.partition(":")[0] for c in chosen} - set(names))
    if unknown:
        print(f"benchmarks: unknown {', '.join(unknown)}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    for choice in chosen:
        name, _, part = choice.partition(":")
        module = importlib.import_module(f"benchmarks.bench_{name}")
        fn = getattr(module, part or "run", None)
        if part.startswith("_") or not callable(fn):
            print(f"benchmarks: {name} has no part {part!r}", file=sys.stderr)
            return 2
        # strict JSON: an error that cannot be compared (inf, NaN) is null, not Infinity
        print(json.dumps(to_jsonable({"benchmark": choice, **fn()}), indent=2, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
