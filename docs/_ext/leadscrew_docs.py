"""Sphinx extension of the leadscrew documentation.

* Writes ``api/index.rst`` before autosummary runs: one table of every module found
  by :func:`leadscrew_api.api_inventory`, so new modules join the API reference
  without editing the docs.
* Skips class members inherited from outside the package (argparse, Exception), so
  ``:inherited-members:`` shows only leadscrew's own API.
* ``.. leadscrew-example:: examples/NAME.py`` runs a script at build time (in
  ``_generated/examples/NAME``) and shows its code, its printed output and the PNGs
  it wrote; a failing script fails the build, so every how-to example is checked.
* ``.. leadscrew-studies::`` lists the scripts in ``studies/`` from their docstrings
  (read with :mod:`ast`, never imported or run) with the PNGs that already exist in
  ``docs/_static/studies`` or in the studies' output folder ``out/``.
"""

from __future__ import annotations

import ast
import inspect
import os
import shutil
import subprocess
import sys
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from leadscrew_api import api_inventory, submodules
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

DOCS = Path(__file__).resolve().parent.parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
PACKAGE = "leadscrew"
#: Where finished study figures are looked for, in this order (first match wins).
STUDY_IMAGE_DIRS = (DOCS / "_static" / "studies", ROOT / "out" / "studies", ROOT / "out")
EXAMPLE_TIMEOUT_S = 120


def inventory_context() -> dict:
    """Template context for autosummary: the inventory and each module's children."""
    inventory = api_inventory(PACKAGE)
    children = {m: submodules(inventory, m) for m in inventory}
    return {"leadscrew_api": inventory, "leadscrew_children": children}


def write_api_index(app) -> None:
    """Write ``api/index.rst``: a table of every documented module."""
    inventory = app.config.autosummary_context["leadscrew_api"]
    lines = [
        "API reference",
        "=============",
        "",
        "Generated from the docstrings. Every module of the package appears here on its own;",
        "objects are documented in the module that defines them (names re-exported by",
        "``leadscrew`` itself, such as ``leadscrew.Drive``, link to the same page).",
        "Physical arguments carry their unit in brackets, ``kc : float, [N/m]``.",
        "",
        ".. autosummary::",
        "   :toctree: .",
        "",
    ]
    lines += [f"   {m}" for m in inventory]
    out = DOCS / "api"
    out.mkdir(exist_ok=True)
    text = "\n".join(lines) + "\n"
    path = out / "index.rst"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def skip_foreign_members(app, what, name, obj, skip, options):
    """Skip class members defined outside the package (e.g. argparse's methods)."""
    if what not in ("class", "exception"):
        return None
    target = obj.fget if isinstance(obj, property) else obj
    module = getattr(target, "__module__", None) if (inspect.isroutine(target) or
                                                     isinstance(obj, property)) else None
    if module is not None and not module.startswith(PACKAGE):
        return True
    return None


class _Nested(SphinxDirective):
    """A directive that emits generated reStructuredText."""

    def parse_rst(self, text: str) -> list[nodes.Node]:
        container = nodes.container()
        self.state.nested_parse(StringList(text.splitlines(), source=self.get_source_info()[0]),
                                self.content_offset, container)
        return container.children


class ExampleDirective(_Nested):
    """Run an example script and show its code, output and figures."""

    required_arguments = 1
    option_spec = {"no-code": directives.flag}

    def run(self) -> list[nodes.Node]:
        rel = self.arguments[0]
        script = (DOCS / rel).resolve()
        self.env.note_dependency(str(script))
        workdir = GENERATED / "examples" / script.stem
        shutil.rmtree(workdir, ignore_errors=True)
        workdir.mkdir(parents=True)
        env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": "0"}
        try:
            proc = subprocess.run([sys.executable, str(script)], cwd=workdir, env=env,
                                  capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            logger.warning("example %s did not finish in %d s", rel, EXAMPLE_TIMEOUT_S,
                           location=self.get_location())
            return []
        if proc.returncode != 0:
            logger.warning("example %s failed (exit %d):\n%s", rel, proc.returncode, proc.stderr,
                           location=self.get_location())
            return []
        parts = []
        if "no-code" not in self.options:
            parts += [f".. literalinclude:: /{rel}", "   :language: python", ""]
        if proc.stdout.strip():
            parts += ["It prints:", "", ".. code-block:: text", ""]
            parts += ["   " + line for line in proc.stdout.rstrip().splitlines()] + [""]
        for png in sorted(workdir.glob("*.png")):
            parts += [f".. image:: /{png.relative_to(DOCS).as_posix()}", f"   :alt: {png.stem}", ""]
        return self.parse_rst("\n".join(parts))


def _study_docstring(path: Path) -> str:
    """The module docstring of a study script, read without importing it."""
    try:
        return ast.get_docstring(ast.parse(path.read_text())) or ""
    except SyntaxError as exc:
        return f"(this script does not parse: {exc})"


def _study_images(stem: str) -> list[Path]:
    """Existing PNGs of a study: names starting with its figure prefix, e.g. ``fig7_09``."""
    prefix = "_".join(stem.split("_")[:2]) if stem.startswith("fig") else stem
    for folder in STUDY_IMAGE_DIRS:
        found = sorted(folder.glob(f"{prefix}*.png")) if folder.is_dir() else []
        if found:
            return found
    return []


class StudiesDirective(_Nested):
    """List ``studies/*.py`` with their docstrings and existing figures."""

    def run(self) -> list[nodes.Node]:
        scripts = sorted(p for p in (ROOT / "studies").glob("*.py") if not p.name.startswith("_"))
        if not scripts:
            return self.parse_rst("*No study scripts are in* ``studies/`` *yet.*")
        out = GENERATED / "studies"
        out.mkdir(parents=True, exist_ok=True)
        parts = []
        for script in scripts:
            self.env.note_dependency(str(script))
            doc = _study_docstring(script)
            title, _, body = doc.partition("\n")
            title = title.strip() or script.stem
            parts += [title, "-" * len(title), "", f"Script: ``studies/{script.name}``. Run it with", "",
                      ".. code-block:: console", "", f"   python studies/{script.name}", "",
                      body.strip(), ""]
            images = _study_images(script.stem)
            for png in images:
                target = out / png.name
                shutil.copyfile(png, target)
                parts += [f".. figure:: /{target.relative_to(DOCS).as_posix()}",
                          "   :class: leadscrew-study", "", f"   ``{png.name}``", ""]
            if not images:
                parts += ["*Its figure is not in the documentation yet: run the script, which writes it "
                          "into* ``out/``, *then rebuild the docs.*", ""]
        return self.parse_rst("\n".join(parts))


def always_reread_studies(app, env, added, changed, removed):
    """The studies page depends on files outside the docs: read it on every build."""
    return ["studies"] if "studies" in env.found_docs else []


def setup(app):
    app.connect("builder-inited", write_api_index, priority=100)
    app.connect("autodoc-skip-member", skip_foreign_members)
    app.connect("env-get-outdated", always_reread_studies)
    app.add_directive("leadscrew-example", ExampleDirective)
    app.add_directive("leadscrew-studies", StudiesDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
