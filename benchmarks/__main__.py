"""Run the benchmarks named on the command line (all when none) and print strict JSON."""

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
    unknown = sorted(set(chosen) - set(names))
    if unknown:
        print(f"benchmarks: unknown {', '.join(unknown)}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    for name in chosen:
        result = importlib.import_module(f"benchmarks.bench_{name}").run()
        # strict JSON: an error that cannot be compared (inf, NaN) is null, not Infinity
        print(json.dumps(to_jsonable({"benchmark": name, **result}), indent=2, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
