"""``python -m leadscrew``: the same as the ``leadscrew`` command."""

import sys

from .cli import main

sys.exit(main())
