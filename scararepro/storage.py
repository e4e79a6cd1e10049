"""The results layout on disk, and atomic writes. This is the interface later stages read.

Layout (``RESULTS_SCHEMA = 1``)::

    DIR/<experiment>/manifest.json          run provenance, resolved config, trial list
    DIR/<experiment>/<trial>/metrics.json   float metrics + status ("ok" | "diverged")
    DIR/<experiment>/<trial>/series.parquet time series, columns scararepro.sim.SERIES_COLUMNS

Every file is written to a temporary sibling and renamed into place, so a reader never
sees a half-written file and an interrupted run never corrupts a finished one.
"""

from __future__ import annotations

import functools
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd

RESULTS_SCHEMA = 1
MANIFEST = "manifest.json"
METRICS = "metrics.json"
SERIES = "series.parquet"


class ResultsError(Exception):
    """A results folder that is missing or damaged. ``str()`` is one line."""


@functools.cache
def _umask() -> int:
    """The process umask, read once (os.umask can only be read by setting it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: Path, write) -> None:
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
    _atomic(Path(path), lambda fh: fh.write(blob))


def write_parquet(path: Path, df: pd.DataFrame) -> None:
    """Atomically write ``df`` as Parquet (no index)."""
    _atomic(Path(path), lambda fh: df.to_parquet(fh, index=False))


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


def experiments(runs_dir: Path) -> list[Path]:
    """Experiment folders (those holding a manifest) under ``runs_dir``, sorted."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise ResultsError(f"{runs_dir}: no such results folder")
    return sorted(p for p in runs_dir.iterdir() if (p / MANIFEST).is_file())
