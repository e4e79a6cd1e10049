"""Files that ship inside the package, under ``scararepro/data/``, read with importlib.resources.

The repository keeps one copy of each: ``configs/`` and ``docs/`` at the top of a checkout are
symbolic links to ``scararepro/data/configs`` and ``scararepro/data/docs``, and a wheel holds
them as regular files. ``scararepro init DIR`` writes ``configs/`` and ``docs/`` into DIR.

Examples
--------
>>> "paper/exp1-controllers.yaml" in packaged_files("configs")
True
>>> doc_text("model.md").startswith("#")
True
"""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable

#: Folders of ``scararepro/data`` that ``scararepro init`` writes, as in the repository.
INIT_FOLDERS = ("configs", "docs")


def data_root() -> Traversable:
    """The packaged data folder, ``scararepro/data``."""
    return resources.files("scararepro").joinpath("data")


def _walk(node: Traversable, prefix: str) -> list[str]:
    out = []
    for child in sorted(node.iterdir(), key=lambda c: c.name):
        if child.name.startswith((".", "__")):
            continue
        rel = f"{prefix}{child.name}"
        out += _walk(child, f"{rel}/") if child.is_dir() else [rel]
    return out


def packaged_files(folder: str) -> list[str]:
    """Paths (``/``-separated, relative to ``data/<folder>``) of every file in ``folder``.

    Parameters
    ----------
    folder : str
        A folder of ``scararepro/data``, e.g. ``"configs"``.

    Returns
    -------
    list of str
        Sorted relative paths; hidden files and ``__pycache__`` are left out.
    """
    return _walk(data_root().joinpath(folder), "")


def packaged(rel: str) -> Traversable:
    """One packaged file, ``rel`` relative to ``scararepro/data`` (``/``-separated)."""
    node = data_root()
    for part in rel.split("/"):
        node = node.joinpath(part)
    return node


def doc_text(name: str) -> str:
    """The text of a packaged document, ``scararepro/data/docs/<name>`` (e.g. ``model.md``)."""
    return packaged(f"docs/{name}").read_text(encoding="utf-8")
