"""Which public objects of a package the API reference documents, and on which page.

Discovery is automatic, so a new module appears in the reference without editing the
docs. The rules:

* every module of the package is visited (:func:`pkgutil.walk_packages`);
* a module's public names are its ``__all__`` (or, without ``__all__``, the names
  not starting with an underscore that it defines itself);
* each object gets exactly one page, in the *home* module: the public module whose
  ``__all__`` lists it and that defines it or, for an object defined in a private
  module, the listing public module nearest to that definition (``leadscrew.plotting``
  for ``PlotHandle``, defined in ``plotting._base``). Re-exports between public modules
  (``leadscrew.Drive``) are not repeated;
* private modules (``cli._common``, ``plotting._base``) have no page of their own: what
  of them is public API is listed by a public module and documented there;
* the command-line package (:data:`COMMAND_PACKAGES`: ``leadscrew.cli``) is documented
  as a package only (``main``, ``build_parser``: running the command line from Python);
  its command modules, whose only public name is their ``register`` hook, are the
  command line itself, whose reference is ``docs/cli.rst``, not Python API.

:func:`api_inventory` returns the result as ``{module: [names]}``; ``conf.py`` hands
it to the autosummary templates, and ``tests/test_docstrings.py`` checks that every
public function and class has a page.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path
from types import ModuleType

__all__ = ["api_inventory", "submodules", "walk_modules", "public_names", "is_private", "is_documented",
           "COMMAND_PACKAGES"]

#: Packages whose submodules are command-line commands (documented on the CLI page instead).
COMMAND_PACKAGES = ("leadscrew.cli",)


def is_private(modname: str) -> bool:
    """True when any component of the dotted module name starts with an underscore."""
    return any(part.startswith("_") for part in modname.split("."))


def is_documented(modname: str) -> bool:
    """True when a module gets a page in the API reference (public, and not a command module)."""
    if is_private(modname):
        return False
    return not any(modname.startswith(pkg + ".") for pkg in COMMAND_PACKAGES)


def walk_modules(package: str) -> list[ModuleType]:
    """The package and every module below it, imported, in dotted-name order.

    ``__main__`` modules are skipped (importing them runs the program).

    Parameters
    ----------
    package : str
        Dotted name of the package.
    """
    root = importlib.import_module(package)
    names = [package] + [
        info.name for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}.")
        if not info.name.endswith(".__main__")
    ]
    return [importlib.import_module(n) for n in sorted(names)]


def public_names(module: ModuleType) -> list[str]:
    """``__all__`` of a module or, without it, the public names it defines itself.

    Parameters
    ----------
    module : module
        An imported module.
    """
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [n for n, v in vars(module).items()
            if not n.startswith("_") and getattr(v, "__module__", module.__name__) == module.__name__
            and not inspect.ismodule(v)]


def _import_sources(module: ModuleType) -> dict[str, str]:
    """For each name a module imports with ``from X import name``, the absolute X."""
    try:
        tree = ast.parse(Path(inspect.getfile(module)).read_text())
    except (OSError, TypeError, SyntaxError):
        return {}
    package = module.__name__ if hasattr(module, "__path__") else module.__name__.rpartition(".")[0]
    sources = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            for alias in node.names:
                sources[alias.asname or alias.name] = base
    return sources


def _defining_module(module: ModuleType, name: str) -> str:
    """Module that defines ``module.name``: ``__module__`` for classes and functions,
    the ``from X import`` line for data, else ``module`` itself."""
    obj = getattr(module, name)
    if inspect.isclass(obj) or inspect.isroutine(obj):
        return getattr(obj, "__module__", None) or module.__name__
    return _import_sources(module).get(name, module.__name__)


def _common_prefix(a: str, b: str) -> list[str]:
    """Leading components that two dotted names share."""
    out = []
    for x, y in zip(a.split("."), b.split("."), strict=False):
        if x != y:
            break
        out.append(x)
    return out


def api_inventory(package: str) -> dict[str, list[str]]:
    """Documented names of every module that has a page in the API reference.

    Parameters
    ----------
    package : str
        Dotted name of the package.

    Returns
    -------
    dict of str to list of str
        Dotted module name to the names documented on its page, in ``__all__``
        order. Every documented module (:func:`is_documented`) is a key (possibly
        with no names: its page then holds the module docstring and its submodules).
    """
    modules = walk_modules(package)
    public = {m.__name__: m for m in modules if is_documented(m.__name__)}
    listed_publicly: set[int] = set()
    inventory: dict[str, list[str]] = {m: [] for m in public}
    # An object defined in a private (or foreign) module is documented once, in the
    # listing public module nearest to its definition (the longest common prefix).
    indirect: dict[int, tuple[int, str, str]] = {}
    for modname, module in public.items():
        for name in public_names(module):
            obj = getattr(module, name, None)
            if obj is None or inspect.ismodule(obj):
                continue
            listed_publicly.add(id(obj))
            home = _defining_module(module, name)
            if home == modname:
                inventory[modname].append(name)
            elif is_private(home) or home not in public:
                common = len(_common_prefix(home, modname))
                best = indirect.get(id(obj))
                if best is None or common > best[0]:
                    indirect[id(obj)] = (common, modname, name)
    for _, modname, name in indirect.values():
        inventory[modname].append(name)
    for modname, names in inventory.items():  # keep each module's __all__ order
        order = {n: i for i, n in enumerate(public_names(public[modname]))}
        names.sort(key=order.__getitem__)
    return dict(sorted(inventory.items()))


def submodules(inventory: dict[str, list[str]], modname: str) -> list[str]:
    """Direct children of ``modname`` among the inventory's modules.

    Parameters
    ----------
    inventory : dict of str to list of str
        The result of :func:`api_inventory`.
    modname : str
        Dotted name of the parent module.
    """
    depth = modname.count(".") + 1
    return [m for m in inventory if m.startswith(modname + ".") and m.count(".") == depth]
