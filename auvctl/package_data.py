"""Where the package data (built-in specs, report templates) of the running auvctl lives.

pyproject.toml ships the top-level ``specs/`` and ``templates/`` folders inside the
package as ``auvctl.specs`` and ``auvctl.templates``. Three layouts must work:

- installed from a wheel: ``auvctl/<name>`` inside the package;
- a clone of the repository (``auvctl/`` imported from the source tree: cwd = clone,
  ``PYTHONPATH``, or an editable install of that tree): the top-level ``<name>/`` next
  to the package (recognised by the ``pyproject.toml`` beside it). The mapped package
  does not exist there unless an editable install provides it, and an editable install
  of *another* tree would provide that tree's data (issue 14);
- anything else: what :func:`importlib.resources.files` finds for ``auvctl.<name>``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["data_folder"]

_PACKAGE = Path(__file__).resolve().parent


def data_folder(name: str, marker: str = "__init__.py") -> Path | None:
    """The folder of the package data ``name`` ("specs" or "templates"), or None if none is shipped.

    ``marker`` is a file the folder must hold (``__init__.py``: both folders are packages).
    """
    inside = _PACKAGE / name
    if (inside / marker).is_file():
        return inside
    root = _PACKAGE.parent
    if (root / name / marker).is_file() and (root / "pyproject.toml").is_file():
        return root / name
    try:
        return Path(str(resources.files(f"auvctl.{name}")))
    except ModuleNotFoundError:
        return None
