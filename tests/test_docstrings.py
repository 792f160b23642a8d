"""Every public function and class has a numpydoc docstring documenting all its parameters.

Public means: the names in the ``__all__`` of every module of the package (private
modules such as ``cli._common`` included: they are the command authors' API), and the
public methods and properties of those classes. All of them need the docstring; a page
in the API reference is needed only by those a documented module lists (not the command
modules' ``register`` hooks nor private helpers, see ``docs/_ext/leadscrew_api.py``).
Docstrings are read as the API reference shows them (:func:`inspect.getdoc`, so an
override inherits its base's).

The rules, checked with numpydoc's own parser (:mod:`numpydoc.docscrape`):

* the docstring exists, parses without numpydoc warnings and has a summary line;
* every parameter of the signature is in ``Parameters`` (or ``Other Parameters``);
  ``*args`` / ``**kwargs`` too. For a dataclass the parameters are its fields and may
  be documented under ``Attributes``; a class whose constructor comes from outside
  the package (``argparse.ArgumentParser``) has none of its own. A property needs
  its own docstring or an entry in its class's ``Attributes``;
* a parameter that is a physical quantity shows its unit in brackets in the type
  field, ``kc : float, [N/m]`` (``[-]`` when dimensionless). Physical means: its name
  is a :class:`~leadscrew.Drive` parameter name (``kc``, ``mu``, ``Omega``, ...), ends
  in ``_s``, ``_hz``, ``_rad`` or ``_deg``, or is the time ``t``.

Every public function and class must also have a page in the API reference, as the
docs discover it (``docs/_ext/leadscrew_api.py``).
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import sys
import warnings
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

from leadscrew.params import PARAMETER_NAMES

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "docs" / "_ext"))
from leadscrew_api import api_inventory, is_documented, public_names, walk_modules  # noqa: E402

PACKAGE = "leadscrew"
PHYSICAL_SUFFIXES = ("_s", "_hz", "_rad", "_deg")
PHYSICAL_NAMES = frozenset(PARAMETER_NAMES) | {"t"}
UNIT = re.compile(r"\[[^\]]+\]")


def is_physical(name: str) -> bool:
    """True when a parameter of this name is a physical quantity that needs a unit."""
    return name in PHYSICAL_NAMES or name.endswith(PHYSICAL_SUFFIXES)


def _entries(doc: NumpyDocString, *sections: str) -> dict[str, str]:
    """Documented names (``a, b : float`` gives two) and their type fields."""
    out = {}
    for section in sections:
        for entry in doc[section]:
            for name in entry.name.split(","):
                out[name.strip().lstrip("*")] = entry.type
    return out


def _signature_parameters(obj) -> list[str]:
    """Parameter names a caller passes (``self`` / ``cls`` excluded), ``*`` stripped."""
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    if inspect.isclass(obj) and not getattr(obj.__init__, "__module__", "").startswith(PACKAGE):
        return []  # constructor inherited from outside (argparse): documented there
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    names = [p.name for p in sig.parameters.values()]
    if names and names[0] in ("self", "cls") and not inspect.isclass(obj):
        names = names[1:]
    return names


def docstring_problems(obj, *, attributes_of_owner: frozenset[str] = frozenset(),
                       name: str = "") -> list[str]:
    """What is wrong with the docstring of a function, method, class or property.

    Parameters
    ----------
    obj : callable or property
        The object to check.
    attributes_of_owner : frozenset of str, optional
        For a property: the names in its class's ``Attributes`` section, which
        document it too.
    name : str, optional
        The property's name (properties do not know it).

    Returns
    -------
    list of str
        One sentence per problem; empty when the docstring passes.
    """
    text = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)
    if isinstance(obj, property):
        return [] if text or name in attributes_of_owner else ["no docstring (nor an Attributes entry)"]
    if not text:
        return ["no docstring"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        doc = NumpyDocString(text)
    problems = [f"numpydoc: {w.message}" for w in caught]
    if not "".join(doc["Summary"]).strip():
        problems.append("no summary line")
    sections = ["Parameters", "Other Parameters"]
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        sections.append("Attributes")
    documented = _entries(doc, *sections)
    for param in _signature_parameters(obj):
        if param not in documented:
            problems.append(f"parameter {param!r} is not documented")
    for param, type_field in _entries(doc, "Parameters", "Other Parameters").items():
        if is_physical(param) and not UNIT.search(type_field):
            problems.append(f"parameter {param!r} is physical but its type field "
                            f"{type_field!r} shows no [unit]")
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        for field, type_field in _entries(doc, "Attributes").items():
            if field in documented and is_physical(field) and not UNIT.search(type_field):
                problems.append(f"field {field!r} is physical but its type field "
                                f"{type_field!r} shows no [unit]")
    return problems


def _public_objects() -> dict[str, object]:
    """Qualified name -> public function or class of the package (each object once)."""
    found: dict[int, tuple[str, object]] = {}
    for module in walk_modules(PACKAGE):
        for name in public_names(module):
            obj = getattr(module, name, None)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if not getattr(obj, "__module__", "").startswith(PACKAGE):
                continue
            found.setdefault(id(obj), (f"{obj.__module__}.{obj.__qualname__}", obj))
    return dict(sorted(found.values()))


def _members(cls) -> dict[str, tuple[object, frozenset[str]]]:
    """Public methods and properties a class defines itself, with its Attributes names."""
    text = inspect.getdoc(cls) or ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        attributes = frozenset(_entries(NumpyDocString(text), "Attributes"))
    out = {}
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, (classmethod, staticmethod)):
            value = value.__func__
        if inspect.isfunction(value) or isinstance(value, property):
            out[name] = (value, attributes)
    return out


def _checked() -> dict[str, tuple[object, frozenset[str], str]]:
    items = {}
    for qualname, obj in _public_objects().items():
        items[qualname] = (obj, frozenset(), "")
        if inspect.isclass(obj):
            for name, (member, attributes) in _members(obj).items():
                items[f"{qualname}.{name}"] = (member, attributes, name)
    return items


PUBLIC = _public_objects()
CHECKED = _checked()


@pytest.mark.parametrize("qualname", list(CHECKED))
def test_docstring_documents_parameters_and_units(qualname):
    obj, attributes, name = CHECKED[qualname]
    problems = docstring_problems(obj, attributes_of_owner=attributes, name=name)
    assert not problems, f"{qualname}: " + "; ".join(problems)


def _listed_by_documented_modules() -> dict[str, object]:
    """The public objects that a documented module (public, not a command module) lists."""
    ids = {id(getattr(m, n, None)) for m in walk_modules(PACKAGE) if is_documented(m.__name__)
           for n in public_names(m)}
    return {q: o for q, o in PUBLIC.items() if id(o) in ids}


@pytest.mark.parametrize("qualname", list(_listed_by_documented_modules()))
def test_public_object_has_an_api_reference_page(qualname):
    obj = PUBLIC[qualname]
    modules = {m.__name__: m for m in walk_modules(PACKAGE)}
    pages = [f"{mod}.{n}" for mod, names in INVENTORY.items() for n in names
             if getattr(modules[mod], n, None) is obj]
    assert pages, f"{qualname} appears on no page of the API reference"


INVENTORY = api_inventory(PACKAGE)


def test_inventory_puts_reexports_on_the_defining_page():
    # leadscrew.Drive is defined in leadscrew.params and re-exported by leadscrew: one page, in params.
    # PlotHandle is defined in the private plotting._base: its page is in leadscrew.plotting.
    assert "Drive" in INVENTORY["leadscrew.params"]
    assert "Drive" not in INVENTORY["leadscrew"]
    assert "PlotHandle" in INVENTORY["leadscrew.plotting"]
    assert "leadscrew.plotting._base" not in INVENTORY
    # the command line is not Python API: no cli._common page, no command module's register hook
    assert INVENTORY["leadscrew.cli"] == ["main", "build_parser"]
    assert not [m for m in INVENTORY if m.startswith("leadscrew.cli.") or "._" in m]
    assert not [m for m, names in INVENTORY.items() if "register" in names]


def test_checker_flags_missing_parameters_and_units():
    # The rules must be able to fail: a docstring that skips a parameter and a unit.
    def bad(kc, duration_s, label):
        """Do something.

        Parameters
        ----------
        kc : float
            Contact stiffness.
        label : str
            A name.
        """

    def good(kc, *, t, **options):
        """Do something.

        Parameters
        ----------
        kc : float, [N/m]
            Contact stiffness.
        t : float, [s]
            Time.
        **options
            Passed on.
        """

    problems = docstring_problems(bad)
    assert "parameter 'duration_s' is not documented" in problems
    assert any("'kc' is physical" in p for p in problems)
    assert len(problems) == 2
    assert docstring_problems(good) == []
    assert docstring_problems(lambda x: x) == ["no docstring"]
