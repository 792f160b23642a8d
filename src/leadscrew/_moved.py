"""Old module paths of 0.1, importable for one release with a DeprecationWarning.

0.2 gave every concept one module (see ``CHANGELOG.md``). Importing an old path
warns and returns the new module itself, so ``leadscrew.sweep is leadscrew.loci``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__: list[str] = []

#: Old module path -> new module path.
MOVED = {
    "leadscrew.sweep": "leadscrew.loci",
    "leadscrew.bifurcation": "leadscrew.sweeps",
    "leadscrew.executors": "leadscrew.sweeps.executors",
    "leadscrew.store": "leadscrew.sweeps.store",
    "leadscrew.report_html": "leadscrew.report.html",
    "leadscrew.plotting.sweep": "leadscrew.plotting.loci",
}


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds the old paths and loads each as its new module."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} is deprecated and will be removed in 0.3: import {new}",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module):
        """Nothing to run: the new module is loaded already."""


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.append(_Alias())
