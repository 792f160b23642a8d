"""On-demand benchmarks: ``python -m benchmarks [NAME ...]`` (or ``make bench``).

Each ``bench_<name>.py`` module defines ``run() -> dict`` returning its measurements;
speeds are reported as ratios against a baseline measured in the same run, never as
timed assertions in the test suite.
"""
