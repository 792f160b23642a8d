"""Start-up of the command line: ``leadscrew --help``, ``info`` and ``eig`` against bare imports.

Issue 17, item 9: ``leadscrew --help`` may cost at most twice ``python -c "import numpy"``,
and ``leadscrew info`` and ``eig`` at most twice ``python -c "import numpy, scipy.linalg,
control"``. Each command is a fresh interpreter, timed from start to exit (wall clock,
standard output thrown away), in turns with its baseline (A B A B ...) so that a slow
spell of the shared machine slows both of a pair. The ratio is given from the best time
of each side (``ratio``) and as the median of the ratios pair by pair
(``ratio_median_of_pairs``); the budget is checked on the median.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

#: Runs of each command (after one unmeasured warm-up of each: file caches, Numba's cache).
REPEATS = 9
#: The issue's bound on each ratio.
RATIO_BUDGET = 2.0

_LEADSCREW = [sys.executable, "-m", "leadscrew"]
#: case -> (command, baseline)
CASES = {
    "help": ([*_LEADSCREW, "--help"], [sys.executable, "-c", "import numpy"]),
    "info": ([*_LEADSCREW, "info"], [sys.executable, "-c", "import numpy, scipy.linalg, control"]),
    "eig": ([*_LEADSCREW, "eig"], [sys.executable, "-c", "import numpy, scipy.linalg, control"]),
}


def _seconds(argv: list[str]) -> float:
    """Wall time of one run of ``argv`` [s]; the command must succeed."""
    start = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def run() -> dict:
    out = {}
    for name, (command, baseline) in CASES.items():
        _seconds(command), _seconds(baseline)  # warm-up
        a, b = [], []
        for _ in range(REPEATS):
            a.append(_seconds(command))
            b.append(_seconds(baseline))
        pairs = [x / y for x, y in zip(a, b, strict=True)]
        median = statistics.median(pairs)
        out[name] = {"command": " ".join(["leadscrew", *command[3:]]),
                     "baseline": f'python -c "{baseline[2]}"',
                     "wall_s": min(a), "wall_s_runs": a, "baseline_s": min(b), "baseline_s_runs": b,
                     "ratio": min(a) / min(b), "ratio_per_pair": pairs, "ratio_median_of_pairs": median,
                     "budget": RATIO_BUDGET, "within_budget": median <= RATIO_BUDGET}
    return out
