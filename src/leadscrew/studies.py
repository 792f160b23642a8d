"""The chapter's figures as studies: discover and run the scripts of ``studies/``.

A study is a script ``studies/fig7_NN_<topic>.py`` (conventions in
``studies/README.md``) whose docstring's first line is its title and whose
``main(out_dir, *, full=False) -> dict`` writes its figures and returns its numbers.
Studies are named by the part before the topic (``fig7_01``) or by the full stem.

The folder is the one of the source checkout (``Path(leadscrew.__file__).parents[2] /
"studies"``, for an editable install) unless the environment variable
``LEADSCREW_STUDIES`` points elsewhere.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ParameterError

__all__ = ["Study", "studies_dir", "list_studies", "get_study", "run_study"]

_NAME = re.compile(r"^(fig\d+_\d+[a-z]?)_\w+$|^(fig_\w+)$")


@dataclass(frozen=True)
class Study:
    """One study script.

    Attributes
    ----------
    name : str
        Short name, e.g. ``fig7_01`` (the stem for scripts without a figure number).
    path : Path
        The script.
    title : str
        First line of its docstring.
    """

    name: str
    path: Path
    title: str

    def run(self, out_dir: str | Path, *, full: bool = False) -> dict[str, Any]:
        """Import the script and call its ``main``.

        Parameters
        ----------
        out_dir : str or Path
            Folder for the figures (created).
        full : bool, optional
            Use the chapter's resolution where the default is coarser.

        Returns
        -------
        dict
            What the script's ``main`` returns (its numbers and figure paths).
        """
        spec = importlib.util.spec_from_file_location(f"leadscrew_study_{self.path.stem}", self.path)
        module = importlib.util.module_from_spec(spec)
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        # as when the script runs directly, its folder is importable (studies share helpers)
        folder = str(self.path.parent)
        sys.path.insert(0, folder)
        try:
            spec.loader.exec_module(module)
            return module.main(out, full=full)
        finally:
            sys.path.remove(folder)


def studies_dir() -> Path:
    """The folder of the study scripts.

    The scripts live in the ``studies/`` folder of the source repository; they are not
    installed with the package. Looked for, in order: ``LEADSCREW_STUDIES``, the
    checkout the package runs from (an editable install), ``./studies`` in the current
    directory (a plain install run from a checkout).

    Raises
    ------
    ParameterError
        If ``LEADSCREW_STUDIES`` names a missing folder, or no studies folder is found.
    """
    env = os.environ.get("LEADSCREW_STUDIES")
    if env:
        path = Path(env)
        if not path.is_dir():
            raise ParameterError("LEADSCREW_STUDIES", f"{env!r} is not a folder")
        return path
    import leadscrew

    checkout = Path(leadscrew.__file__).resolve().parents[2]
    for path in (checkout / "studies", Path.cwd() / "studies"):
        if path.is_dir() and any(path.glob("fig*.py")):
            return path
    raise ParameterError(
        "studies", "the study scripts are not installed with the package: run this command in a "
        "checkout of the repository (its studies/ folder) or set LEADSCREW_STUDIES to that folder"
    )


def _title(path: Path) -> str:
    try:
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    except SyntaxError:
        doc = ""
    return doc.strip().splitlines()[0] if doc.strip() else path.stem


def list_studies() -> list[Study]:
    """Every study script of :func:`studies_dir`, sorted by name."""
    found = []
    for path in sorted(studies_dir().glob("fig*.py")):
        match = _NAME.match(path.stem)
        if match:
            found.append(Study(match.group(1) or match.group(2), path, _title(path)))
    return found


def get_study(name: str) -> Study:
    """The study called ``name`` (short name like ``fig7_01`` or the script's stem).

    Parameters
    ----------
    name : str
        Study name.

    Raises
    ------
    ParameterError
        For an unknown name (the closest one is suggested).
    """
    from .params import unknown_name_error

    studies = list_studies()
    for study in studies:
        if name in (study.name, study.path.stem):
            return study
    raise unknown_name_error(name, tuple(s.name for s in studies), what="study")


def run_study(name: str, out_dir: str | Path = "out", *, full: bool = False) -> dict[str, Any]:
    """Run one study by name; see :meth:`Study.run`.

    Parameters
    ----------
    name : str
        Study name, e.g. ``fig7_01``.
    out_dir : str or Path, optional
        Folder for the figures.
    full : bool, optional
        The chapter's resolution.

    Returns
    -------
    dict
        The study's numbers.
    """
    return get_study(name).run(out_dir, full=full)
