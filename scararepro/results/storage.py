"""The results layout on disk, and atomic writes. This is the interface later stages read.

Layout (``RESULTS_SCHEMA = 1``)::

    DIR/<experiment>/manifest.json          run provenance, resolved config, trial list
    DIR/<experiment>/<trial>/metrics.json   float metrics + status ("ok" | "diverged")
    DIR/<experiment>/<trial>/series.parquet time series (columns core.scenario.SERIES_COLUMNS)

Every file is written to a temporary sibling and renamed into place, so a reader never
sees a half-written file and an interrupted run never corrupts a finished one. A trial is
one unit: :func:`write_trial` writes its two files into a temporary folder
(``.<trial>.<random>.tmp``) and renames the folder into place; ``metrics.json`` records the
SHA-256 of ``series.parquet`` (``series_sha256``), which :func:`inspect_trial` verifies.

One process writes a results folder at a time: :func:`results_lock` holds an advisory
lock on ``DIR/<experiment>/.lock`` (released by the kernel when the process dies, however
it dies) and :func:`clean_stale` removes what a killed writer left behind.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import json
import math
import os
import shutil
import struct
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from scararepro.digest import file_sha256

RESULTS_SCHEMA = 1
MANIFEST = "manifest.json"
METRICS = "metrics.json"
SERIES = "series.parquet"
LOCK = ".lock"
#: Key of ``metrics.json`` that holds the SHA-256 of the trial's ``series.parquet``.
SERIES_SHA = "series_sha256"


class ResultsError(Exception):
    """A results folder that is missing or damaged. ``str()`` is one line."""


class ResultsBusy(ResultsError):
    """Another process holds the lock of a results folder. ``str()`` is one line."""


class StoredConfigDiffers(ResultsError):
    """A stored trial would be replaced by one of another config. ``str()`` is one line."""


@functools.cache
def _umask() -> int:
    """The process umask, read once (os.umask can only be read by setting it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write) -> None:
    """Write ``path`` as one unit: ``write(fh)`` fills a temporary file beside it (fsynced,
    mode ``0o666`` minus the umask), which then replaces ``path``; on any error the temporary
    file is removed and ``path`` is left as it was. Every stored or report file is written so.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _clean(obj: Any) -> Any:
    """Replace non-finite floats by None so the JSON stays standard."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def write_json(path: Path, data: dict) -> None:
    """Atomically write ``data`` as sorted, indented, standard JSON."""
    blob = (json.dumps(_clean(data), indent=2, sort_keys=True) + "\n").encode()
    atomic_write(Path(path), lambda fh: fh.write(blob))


def write_parquet(path: Path, df: pd.DataFrame) -> None:
    """Atomically write ``df`` as Parquet (no index)."""
    atomic_write(Path(path), lambda fh: df.to_parquet(fh, index=False))


def read_json(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path}: missing")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: damaged JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: expected a JSON object")
    return data


def read_metrics(trial_dir: Path) -> dict:
    """Read and check one trial's ``metrics.json``."""
    m = read_json(Path(trial_dir) / METRICS)
    for key in ("IAE", "ITAE", "status"):
        if key not in m:
            raise ResultsError(f"{Path(trial_dir) / METRICS}: missing key {key!r}")
    if m["status"] not in ("ok", "diverged"):
        raise ResultsError(
            f"{Path(trial_dir) / METRICS}: status {m['status']!r} is not ok|diverged"
        )
    return m


def read_series(trial_dir: Path) -> pd.DataFrame:
    """Read one trial's ``series.parquet``."""
    path = Path(trial_dir) / SERIES
    if not path.is_file():
        raise ResultsError(f"{path}: missing")
    try:
        return pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise ResultsError(f"{path}: damaged Parquet ({type(exc).__name__})") from None


def read_manifest(exp_dir: Path) -> dict:
    """Read and check an experiment's ``manifest.json``."""
    m = read_json(Path(exp_dir) / MANIFEST)
    if m.get("schema_version") != RESULTS_SCHEMA:
        raise ResultsError(
            f"{Path(exp_dir) / MANIFEST}: schema_version {m.get('schema_version')!r}, "
            f"expected {RESULTS_SCHEMA}"
        )
    if not isinstance(m.get("trials"), list):
        raise ResultsError(f"{Path(exp_dir) / MANIFEST}: missing key 'trials'")
    return m


def trial_dirs(exp_dir: Path, man: dict) -> list[tuple[str, Path]]:
    """The ``(name, folder)`` of every trial a manifest lists, each entry checked.

    The one reader of a manifest's ``trials`` list (the report and ``compare`` both use
    it). Raises :class:`ResultsError` naming the manifest and the entry when an entry is
    not a mapping with a ``name``, its ``dir`` is not a plain folder name (no path, so a
    damaged manifest cannot point outside the experiment), or the folder is missing.
    """
    exp_dir = Path(exp_dir)
    out: list[tuple[str, Path]] = []
    for i, entry in enumerate(man["trials"]):
        where = f"{exp_dir / MANIFEST}: trials[{i}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise ResultsError(f"{where}: expected a mapping with a 'name'")
        d = entry.get("dir")
        if not isinstance(d, str) or not d or Path(d).name != d or d in (".", ".."):
            raise ResultsError(f"{where}: 'dir' must be a folder name, got {d!r}")
        tdir = exp_dir / d
        if not tdir.is_dir():
            raise ResultsError(f"{tdir}: trial folder missing (listed in {where})")
        out.append((entry["name"], tdir))
    return out


def experiments(runs_dir: Path) -> list[Path]:
    """Experiment folders (those holding a manifest) under ``runs_dir``, sorted."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise ResultsError(f"{runs_dir}: no such results folder")
    return sorted(p for p in runs_dir.iterdir() if (p / MANIFEST).is_file())


# --------------------------------------------------------------------------- trials
def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _replace_dir(src: Path, dst: Path) -> None:
    """Rename the folder ``src`` to ``dst``; an existing ``dst`` goes to a trash name first.

    Between the two renames ``dst`` is absent and the old folder is ``.<dst>.<random>.trash``;
    :func:`clean_stale` puts such a folder back if ``dst`` is still absent.
    """
    trash = None
    if dst.exists():
        trash = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".trash", dir=dst.parent))
        os.rename(dst, trash)  # onto the empty folder mkdtemp made: rename(2) allows it
    try:
        os.rename(src, dst)
    except BaseException:
        if trash is not None and not dst.exists():
            os.rename(trash, dst)
        raise
    _fsync_dir(dst.parent)
    if trash is not None:
        shutil.rmtree(trash, ignore_errors=True)


def write_trial(trial_dir: Path, series: pd.DataFrame, metrics: dict) -> dict:
    """Store one trial as a unit: ``series.parquet`` and ``metrics.json`` or nothing.

    Both files are written into a temporary folder beside ``trial_dir``, which is then
    renamed into place (replacing an older ``trial_dir``). Returns ``metrics`` with
    ``series_sha256`` added, as stored.
    """
    trial_dir = Path(trial_dir)
    trial_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{trial_dir.name}.", suffix=".tmp", dir=trial_dir.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700; results are ordinary folders
        write_parquet(tmp / SERIES, series)
        stored = {**metrics, SERIES_SHA: file_sha256(tmp / SERIES)}
        write_json(tmp / METRICS, stored)
        _fsync_dir(tmp)
        _replace_dir(tmp, trial_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return stored


@dataclass(frozen=True)
class StoredTrial:
    """What :func:`inspect_trial` found in a trial folder.

    ``metrics`` is None when there is no readable ``metrics.json``; ``problem`` is None
    for an absent folder and for a whole, self-consistent trial.
    """

    exists: bool
    metrics: dict | None = None
    problem: str | None = None

    @property
    def whole(self) -> bool:
        """Both files present and the series is the one ``metrics.json`` was written with."""
        return self.exists and self.problem is None

    @property
    def config_hash(self) -> str | None:
        return None if self.metrics is None else self.metrics.get("config_hash")


#: :attr:`StoredTrial.problem` of a trial written before metrics.json held the series hash.
NO_SERIES_HASH = "no series hash in metrics.json (written by an older scararepro)"


def inspect_trial(trial_dir: Path) -> StoredTrial:
    """Check that a trial folder is whole: metrics readable, series present and matching."""
    trial_dir = Path(trial_dir)
    if not trial_dir.is_dir():
        return StoredTrial(False)
    try:
        m = read_metrics(trial_dir)
    except ResultsError as exc:
        return StoredTrial(True, None, str(exc).removeprefix(f"{trial_dir}/"))
    series = trial_dir / SERIES
    if not series.is_file():
        return StoredTrial(True, m, f"{SERIES} missing")
    want = m.get(SERIES_SHA)
    if not want:
        return StoredTrial(True, m, NO_SERIES_HASH)
    if file_sha256(series) != want:
        return StoredTrial(True, m, f"{SERIES} is not the one {METRICS} was written with")
    return StoredTrial(True, m)


def clean_stale(folder: Path) -> list[str]:
    """Remove what a killed writer left in ``folder`` (call it holding :func:`results_lock`).

    Temporary files (``.<name>.<random>.tmp``) and temporary trial folders go; a trash
    folder (``.<trial>.<random>.trash``) is renamed back to ``<trial>`` if that is absent
    (the kill fell between the two renames of :func:`write_trial`), else removed. Also
    cleans temporary files inside the trial folders. Returns the names removed or restored.
    """
    folder = Path(folder)
    done: list[str] = []
    if not folder.is_dir():
        return done
    for p in sorted(folder.iterdir()):
        name = p.name
        if name.startswith(".") and name.endswith(".trash") and p.is_dir():
            orig = folder / name[1:-6].rsplit(".", 1)[0]
            if orig.name and not orig.exists():
                os.rename(p, orig)
                done.append(f"{name} -> {orig.name}")
                continue
            shutil.rmtree(p, ignore_errors=True)
            done.append(name)
        elif name.startswith(".") and name.endswith(".tmp"):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            done.append(name)
    for d in sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for p in d.glob(".*.tmp"):
            if p.is_file():
                p.unlink(missing_ok=True)
                done.append(f"{d.name}/{p.name}")
    return done


# --------------------------------------------------------------------------- locking
_HELD: dict[Path, bool] = {}  # folders whose lock this process holds -> exclusive?
_FLOCK = "hhqqi4x"  # struct flock on Linux (type, whence, start, len, pid)


def _holder(fd: int) -> tuple[str, int | None]:
    """``("written" | "read", pid)`` of a process holding a lock on ``fd``'s file."""
    try:
        got = fcntl.fcntl(fd, fcntl.F_GETLK, struct.pack(_FLOCK, fcntl.F_WRLCK, 0, 0, 0, 0))
        kind, _, _, _, pid = struct.unpack(_FLOCK, got)
        if kind == fcntl.F_RDLCK:
            return "read", pid
        if kind == fcntl.F_WRLCK:
            return "written", pid
    except (OSError, struct.error):
        pass
    try:  # the pid a writer records in the lock file
        return "written", int(os.pread(fd, 32, 0).decode().strip())
    except (OSError, ValueError, UnicodeDecodeError):
        return "written", None


def _busy(folder: Path, fd: int, shared: bool) -> ResultsBusy:
    what, pid = _holder(fd)
    who = f" (pid {pid})" if pid else ""
    then = "wait for it to finish" if shared else "wait or use another --out"
    return ResultsBusy(f"{folder}: being {what} by another scararepro process{who}; {then}")


@contextlib.contextmanager
def results_lock(folder: Path, *, shared: bool = False) -> Iterator[None]:
    """Hold the advisory lock of a results folder (``folder/.lock``) for the ``with`` block.

    Exclusive (a writer; creates ``folder``) or ``shared`` (a reader; no lock file means
    no lock-aware writer ever wrote there, and nothing is locked). A POSIX record lock
    (``fcntl.lockf``): the kernel drops it when the process dies, and unlike ``flock`` it is
    not inherited by forked workers, so a stale lock never blocks. A writer records its
    pid in the file. Another process holding a conflicting lock raises :class:`ResultsBusy`
    at once, whose one-line message names the folder and that process.
    """
    folder = Path(folder)
    key = folder.resolve()
    if key in _HELD:  # POSIX locks are per process: a second one in the same process
        if shared and _HELD[key]:  # would be granted, and its close would drop the first
            yield
            return
        raise ResultsBusy(
            f"{folder}: being written by this process (pid {os.getpid()}); "
            "wait or use another --out"
        )
    if shared:
        try:
            fd = os.open(folder / LOCK, os.O_RDONLY)
        except FileNotFoundError:
            yield
            return
    else:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.lockf(fd, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EACCES, errno.EAGAIN):
                raise
            raise _busy(folder, fd, shared) from None
        if not shared:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _HELD[key] = not shared
        try:
            yield
        finally:
            del _HELD[key]
    finally:
        os.close(fd)  # releases the lock
