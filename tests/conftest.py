"""Fixtures shared by the tests."""

from __future__ import annotations

import pytest

from leadscrew.cli import main


@pytest.fixture
def cli(capsys):
    """Run the ``leadscrew`` command in-process: ``cli(*argv) -> (status, stdout, stderr)``."""

    def run(*argv: str) -> tuple[int, str, str]:
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse usage errors
            code = exc.code
        out, err = capsys.readouterr()
        return code, out, err

    return run
