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


def path_sha256(path: str | Path) -> str:
    """:func:`file_sha256` of a file; of a folder (a rosbag2 bag), the SHA-256 of its sorted
    ``relative/name<TAB>file sha256<NEWLINE>`` lines."""
    path = Path(path)
    if not path.is_dir():
        return file_sha256(path)
    h = hashlib.sha256()
    for p in sorted(q for q in path.rglob("*") if q.is_file()):
        h.update(f"{p.relative_to(path).as_posix()}\t{file_sha256(p)}\n".encode())
    return h.hexdigest()
