"""Sphinx extension of the leadscrew documentation.

* Writes ``api/index.rst`` before autosummary runs: one table of every module found
  by :func:`leadscrew_api.api_inventory`, so new modules join the API reference
  without editing the docs.
* Escapes ``|`` in docstrings outside inline code, so ASCII math such as ``|x|`` is
  shown as written instead of failing as a substitution reference.
* Resolves references to re-exported names (``leadscrew.Drive``,
  ``leadscrew.design.optimize_damping``) to the page of the defining module.
* Skips class members inherited from outside the package (argparse, Exception), so
  ``:inherited-members:`` shows only leadscrew's own API.
* ``.. leadscrew-example:: examples/NAME.py`` shows a script's code, its printed output
  and the PNGs it wrote. All scripts of ``docs/examples`` start together when the
  build starts (each in ``_generated/examples/NAME``) and their pages are read on
  every build; a failing script fails the build, so every how-to example is checked.
* ``.. leadscrew-cli::`` shows the ``--help`` of every command, discovered as the CLI
  discovers them.
* ``.. leadscrew-studies::`` lists the scripts in ``studies/`` from their docstrings
  (read with :mod:`ast`, never imported or run) with the PNGs and printed numbers
  that ``docs/studies_snapshot.py`` stored in ``docs/_static/studies/NAME`` (or in
  ``out/studies/NAME``).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import os
import re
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
from sphinx.util.nodes import nested_parse_with_titles

logger = logging.getLogger(__name__)

DOCS = Path(__file__).resolve().parent.parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
PACKAGE = "leadscrew"
#: Where the output of ``docs/studies_snapshot.py`` is looked for, one folder per study
#: (first match wins): the stored snapshot, then a local run with ``--out out/studies``.
STUDY_DIRS = (DOCS / "_static" / "studies", ROOT / "out" / "studies")
EXAMPLE_TIMEOUT_S = 120


def inventory_context() -> dict:
    """Template context for autosummary: the inventory and each module's children."""
    inventory = api_inventory(PACKAGE)
    children = {m: submodules(inventory, m) for m in inventory}
    return {"leadscrew_api": inventory, "leadscrew_children": children}


def _documented(name: str, modules) -> bool:
    """Whether ``name`` is a listed module or one of the names documented for it.

    A submodule is an attribute of its package once imported, so an attribute alone does
    not make a page current: it must be among the module's documented names.
    """
    if name in modules:
        return True
    parent, _, attr = name.rpartition(".")
    return parent in modules and attr in modules[parent]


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
    # pages of modules that no longer exist (renamed, made private) would break -W builds
    for page in out.glob("leadscrew*.rst"):
        if not _documented(page.stem, inventory):
            page.unlink()
    text = "\n".join(lines) + "\n"
    path = out / "index.rst"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


_CODE = re.compile(r"(`+[^`]*`+)")


def escape_bars(line: str) -> str:
    """Escape ``|`` outside inline code and roles: docstrings write ``|x|`` for abs(x).

    reStructuredText would read ``|x|`` as a substitution reference and fail the build;
    grid-table and line-block lines (starting with ``|`` or ``+``) are left alone.
    """
    if line.lstrip().startswith(("|", "+")):
        return line
    parts = _CODE.split(line)
    return "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def escape_docstring_bars(app, what, name, obj, options, lines):
    """``autodoc-process-docstring`` hook applying :func:`escape_bars` to every line."""
    lines[:] = [escape_bars(line) for line in lines]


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


def _canonical_name(target: str) -> str | None:
    """``module.qualname`` where ``target`` (a dotted name in the package) is defined."""
    parts = target.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return None
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        return f"{module}.{qualname}" if module and qualname else None
    return None


def resolve_reexports(app, env, node, contnode):
    """Resolve references to re-exported names (``leadscrew.Drive``) to their page."""
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith(PACKAGE + "."):
        return None
    canonical = _canonical_name(target)
    if canonical is None or canonical == target:
        return None
    return env.get_domain("py").resolve_xref(env, node["refdoc"], app.builder, node["reftype"],
                                             canonical, node, contnode)


class _Nested(SphinxDirective):
    """A directive that emits generated reStructuredText."""

    def parse_rst(self, text: str) -> list[nodes.Node]:
        """Parse reStructuredText, section titles included, into nodes."""
        container = nodes.section()  # holds the parsed sections; only its children are returned
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(text.splitlines(), source=self.get_source_info()[0]),
                                 container)
        return container.children


_RUNNING: dict[Path, subprocess.Popen] = {}


def _start_example(script: Path) -> subprocess.Popen:
    """Start one example script in a fresh ``_generated/examples/NAME`` folder."""
    workdir = GENERATED / "examples" / script.stem
    shutil.rmtree(workdir, ignore_errors=True)
    workdir.mkdir(parents=True)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": "0"}
    with open(workdir / "stdout.txt", "w") as out, open(workdir / "stderr.txt", "w") as err:
        return subprocess.Popen([sys.executable, str(script)], cwd=workdir, env=env, stdout=out, stderr=err)


def start_examples(app) -> None:
    """Start every script in ``docs/examples`` at once; the directives collect them."""
    for script in sorted((DOCS / "examples").glob("*.py")):
        _RUNNING[script.resolve()] = _start_example(script.resolve())


def stop_examples(app, exc) -> None:
    """End example runs that no page collected (a failed or partial build)."""
    while _RUNNING:
        _, proc = _RUNNING.popitem()
        proc.kill()
        proc.wait()


class ExampleDirective(_Nested):
    """Show an example script's code, its printed output and the PNGs it wrote."""

    required_arguments = 1
    option_spec = {"no-code": directives.flag}

    def run(self) -> list[nodes.Node]:
        rel = self.arguments[0]
        script = (DOCS / rel).resolve()
        self.env.note_dependency(str(script))
        pages = getattr(self.env, "leadscrew_example_docs", set())
        self.env.leadscrew_example_docs = pages | {self.env.docname}
        proc = _RUNNING.pop(script, None) or _start_example(script)
        workdir = GENERATED / "examples" / script.stem
        try:
            code = proc.wait(timeout=EXAMPLE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            logger.warning("example %s did not finish in %d s", rel, EXAMPLE_TIMEOUT_S,
                           location=self.get_location())
            return []
        stdout = (workdir / "stdout.txt").read_text()
        if code != 0:
            stderr = (workdir / "stderr.txt").read_text()
            logger.warning("example %s failed (exit %d):\n%s", rel, code, stderr,
                           location=self.get_location())
            return []
        parts = []
        if "no-code" not in self.options:  # the code without its docstring (the page says it)
            tree = ast.parse(script.read_text())
            has_doc = ast.get_docstring(tree) is not None
            first = tree.body[1 if has_doc else 0].lineno if len(tree.body) > has_doc else 1
            parts += [f".. literalinclude:: /{rel}", "   :language: python", f"   :lines: {first}-", ""]
        if stdout.strip():
            parts += ["It prints:", "", ".. code-block:: text", ""]
            parts += ["   " + line for line in stdout.rstrip().splitlines()] + [""]
        for png in sorted(workdir.glob("*.png")):
            parts += [f".. image:: /{png.relative_to(DOCS).as_posix()}", f"   :alt: {png.stem}", ""]
        return self.parse_rst("\n".join(parts))


def _study_docstring(path: Path) -> str:
    """The module docstring of a study script, read without importing it."""
    try:
        return ast.get_docstring(ast.parse(path.read_text())) or ""
    except SyntaxError as exc:
        return f"(this script does not parse: {exc})"


def _study_folder(stem: str) -> Path | None:
    """The folder holding a study's stored PNGs and ``output.txt``, if any."""
    for root in STUDY_DIRS:
        folder = root / stem
        if folder.is_dir() and (any(folder.glob("*.png")) or (folder / "output.txt").exists()):
            return folder
    return None


class StudiesDirective(_Nested):
    """List ``studies/*.py`` with their docstrings, stored figures and printed numbers."""

    def run(self) -> list[nodes.Node]:
        scripts = sorted(p for p in (ROOT / "studies").glob("*.py") if not p.name.startswith("_"))
        if not scripts:
            return self.parse_rst("*No study scripts are in* ``studies/`` *yet.*")
        parts = []
        for script in scripts:
            self.env.note_dependency(str(script))
            doc = _study_docstring(script)
            title, _, body = doc.partition("\n")
            title = title.strip() or script.stem
            parts += [title, "-" * len(title), "",
                      f"Script ``studies/{script.name}``; run it with ``leadscrew study {script.stem}``.",
                      "", "\n".join(escape_bars(line) for line in body.strip().splitlines()), ""]
            folder = _study_folder(script.stem)
            if folder is None:
                parts += ["*Its figure is not stored yet: run* "
                          f"``python docs/studies_snapshot.py {script.stem}`` *and rebuild.*", ""]
                continue
            output = folder / "output.txt"
            if output.exists() and output.read_text().strip():
                parts += ["It prints (the chapter's numbers beside ours):", "", ".. code-block:: text", ""]
                parts += ["   " + line for line in output.read_text().rstrip().splitlines()] + [""]
            for png in sorted(folder.glob("*.png")):
                self.env.note_dependency(str(png))
                target = png.relative_to(DOCS).as_posix() if png.is_relative_to(DOCS) else None
                if target is None:  # outside the docs: copy it in so that Sphinx can use it
                    copy = GENERATED / "studies" / script.stem / png.name
                    copy.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(png, copy)
                    target = copy.relative_to(DOCS).as_posix()
                parts += [f".. figure:: /{target}", "   :class: leadscrew-study", "",
                          f"   ``{png.name}``", ""]
        return self.parse_rst("\n".join(parts))


class CliDirective(_Nested):
    """The ``--help`` of the ``leadscrew`` command and of each of its subcommands."""

    def run(self) -> list[nodes.Node]:
        from leadscrew.cli import build_parser

        columns = os.environ.get("COLUMNS")
        os.environ["COLUMNS"] = "90"  # argparse wraps to the terminal width
        try:
            parser = build_parser()
            sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
            helps = [("leadscrew", parser.format_help())]
            helps += [(f"leadscrew {name}", p.format_help()) for name, p in sub.choices.items()]
        finally:
            if columns is None:
                del os.environ["COLUMNS"]
            else:
                os.environ["COLUMNS"] = columns
        parts = []
        for title, text in helps:
            parts += [title, "-" * len(title), "", ".. code-block:: text", ""]
            parts += ["   " + line for line in text.rstrip().splitlines()] + [""]
        return self.parse_rst("\n".join(parts))


def always_reread(app, env, added, changed, removed):
    """Pages built from files outside the docs, or from example runs: read them on every build."""
    docs = {"studies", "cli"} | getattr(env, "leadscrew_example_docs", set())
    return sorted(doc for doc in docs if doc in env.found_docs)


def purge_example_doc(app, env, docname):
    """Forget that a removed or re-read page ran examples (it says so again when read)."""
    getattr(env, "leadscrew_example_docs", set()).discard(docname)


def merge_example_docs(app, env, docnames, other):
    """Combine the example pages recorded by parallel readers."""
    env.leadscrew_example_docs = (getattr(env, "leadscrew_example_docs", set())
                                  | getattr(other, "leadscrew_example_docs", set()))


def setup(app):
    app.connect("builder-inited", write_api_index, priority=100)
    app.connect("autodoc-skip-member", skip_foreign_members)
    app.connect("missing-reference", resolve_reexports)
    app.connect("autodoc-process-docstring", escape_docstring_bars, priority=400)  # before numpydoc
    app.connect("builder-inited", start_examples)
    app.connect("build-finished", stop_examples)
    app.connect("env-get-outdated", always_reread)
    app.connect("env-purge-doc", purge_example_doc)
    app.connect("env-merge-info", merge_example_docs)
    app.add_directive("leadscrew-example", ExampleDirective)
    app.add_directive("leadscrew-studies", StudiesDirective)
    app.add_directive("leadscrew-cli", CliDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
