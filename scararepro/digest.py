"""The SHA-256 of a file, read in 1 MiB chunks: the one digest of logs, series and reports.

>>> import tempfile, os
>>> with tempfile.NamedTemporaryFile(delete=False) as fh:
...     _ = fh.write(b"abc")
>>> file_sha256(fh.name)[:16]
'ba7816bf8f01cfea'
>>> os.unlink(fh.name)
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
