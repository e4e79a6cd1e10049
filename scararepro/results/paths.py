"""Checks of the folders a command writes into, before it writes anything.

>>> import tempfile
>>> with tempfile.TemporaryDirectory() as d:
...     ensure_writable_dir(Path(d) / "new" / "runs")
>>> ensure_writable_dir(Path("/proc/x"))
Traceback (most recent call last):
    ...
scararepro.results.paths.OutDirError: /proc/x: cannot create the folder (No such file or directory)
"""

from __future__ import annotations

import tempfile
from pathlib import Path


class OutDirError(Exception):
    """A folder that cannot be created or written. ``str()`` is one line naming the path."""


def ensure_writable_dir(path: Path) -> None:
    """Create ``path`` (and its parents) if needed and check that a file can be written in it.

    Raises :class:`OutDirError` naming the path and the operating system's reason.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutDirError(f"{path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutDirError(f"{path}: cannot create the folder ({exc.strerror or exc})") from None
    try:
        with tempfile.TemporaryFile(dir=path, prefix=".scararepro-probe-"):
            pass
    except OSError as exc:
        raise OutDirError(f"{path}: cannot write in the folder ({exc.strerror or exc})") from None
