"""Logged tracking runs: read, validate and derive them into the stored result shape.

This is the only module that parses log files (CSV or Parquet; format in docs/logs.md).
:func:`read_log` validates the whole file before anything is returned, converts units to
rad and s, resamples (if asked) and derives the missing velocities;
:func:`to_series` and :func:`log_metrics` turn the result into the same ``series.parquet``
and ``metrics.json`` payloads as a simulated trial. Nothing here writes files.

Every problem is raised as :class:`LogError`, whose message is one line naming the file,
the row or column, and what was expected.

Examples
--------
>>> import numpy as np
>>> t = np.arange(5) * 0.1
>>> derivative(t**2, 0.1)  # exact for a quadratic, including both ends
array([0. , 0.2, 0.4, 0.6, 0.8])
"""

from __future__ import annotations

import csv
import difflib
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from scararepro import metrics as metrics_mod
from scararepro.config import MAX_SAMPLES, LogTrialConfig

#: Columns every log must have: time, joint angles, references, commands.
REQUIRED = ("t", "q1", "q2", "q1_ref", "q2_ref", "u1", "u2")
#: Columns a log may have; missing velocities are derived, missing delta_hat stay NaN.
OPTIONAL = ("dq1", "dq2", "dq1_ref", "dq2_ref", "delta_hat1", "delta_hat2")
#: Column order of an exported log (the log format, rad and s).
LOG_COLUMNS = REQUIRED + OPTIONAL

#: Most data rows a log may have (same in-memory bound as a simulated trial).
MAX_ROWS = MAX_SAMPLES
#: Rows per chunk when reading CSV (bounded memory: ~13 columns x 8 B x this).
CSV_CHUNK_ROWS = 200_000
#: Sampling is irregular when some ``|dt - median dt|`` exceeds this fraction of the median.
DT_TOLERANCE = 0.01
#: With ``units.angle: rad``, ``|angle| >`` this [rad] (four turns) looks like degrees.
LOG_ANGLE_LIMIT = 8.0 * math.pi
#: Fewest rows: the second-order differentiator needs three samples.
MIN_ROWS = 3

_ANGLE_COLS = ("q1", "q2", "q1_ref", "q2_ref", "dq1", "dq2", "dq1_ref", "dq2_ref")


class LogError(Exception):
    """A log file that cannot be used as it is. ``str()`` is one line."""


@dataclass
class LogData:
    """A validated log in rad, rad/s and s on a uniform grid starting at ``t = 0``.

    Arrays have shape (N,) for ``t`` and (N, 2) otherwise. ``derived`` names the columns
    computed here (e.g. ``["dq", "dq_ref"]``); ``delta_hat`` is None when not logged.
    """

    path: Path
    format: str
    sha256: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    u: np.ndarray
    delta_hat: np.ndarray | None
    rows_read: int
    t0: float
    resampled: bool = False
    derived: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def dt(self) -> float:
        """Sample step of the uniform grid [s]."""
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))


# --------------------------------------------------------------------------- pure helpers
def derivative(x: np.ndarray, dt: float) -> np.ndarray:
    """Second-order finite differences on a uniform grid of step ``dt``.

    Central ``(x[k+1] - x[k-1]) / (2 dt)`` inside, one-sided second-order formulas at both
    ends (``numpy.gradient(x, dt, edge_order=2)``); exact for quadratics. Works per column.
    """
    return np.gradient(np.asarray(x, dtype=float), dt, axis=0, edge_order=2)


def sliding_variable(
    q: np.ndarray, dq: np.ndarray, q_ref: np.ndarray, dq_ref: np.ndarray, alpha
) -> tuple[np.ndarray, np.ndarray]:
    """``e = q - q_ref`` (eq. 5) and ``r = de + alpha e`` (eq. 6) with ``de = dq - dq_ref``."""
    e = q - q_ref
    return e, (dq - dq_ref) + np.asarray(alpha) * e


def check_sampling(t: np.ndarray) -> tuple[int, float] | None:
    """First row index whose step departs from the median by more than DT_TOLERANCE.

    Returns ``(row, dt)`` of the first irregular step, or None for a uniform grid.
    """
    d = np.diff(t)
    med = float(np.median(d))
    bad = np.flatnonzero(np.abs(d - med) > DT_TOLERANCE * med)
    return None if bad.size == 0 else (int(bad[0]) + 1, float(d[bad[0]]))


def resample_linear(t: np.ndarray, cols: dict[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """Linear interpolation onto ``t0 + k dt`` (``dt`` = median step) up to the last sample."""
    dt = float(np.median(np.diff(t)))
    n = int(math.floor((t[-1] - t[0]) / dt * (1.0 + 1e-12))) + 1
    grid = t[0] + np.arange(n) * dt
    return grid, {k: np.interp(grid, t, v) for k, v in cols.items()}


# --------------------------------------------------------------------------- reading
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _fmt(path: Path, fmt: str) -> str:
    if fmt != "auto":
        return fmt
    suf = path.suffix.lower()
    if suf in (".csv", ".txt"):
        return "csv"
    if suf in (".parquet", ".pq"):
        return "parquet"
    raise LogError(
        f"{path}: cannot tell the format from the suffix {suf!r}; "
        "expected .csv or .parquet (or set format: csv|parquet)"
    )


def _check_columns(path: Path, names: list[str]) -> tuple[list[str], list[str]]:
    """Required columns must all be present; return (present optional, warnings)."""
    names = [str(c).strip() for c in names]
    dup = sorted({c for c in names if names.count(c) > 1})
    if dup:
        raise LogError(f"{path}: column {dup[0]!r} appears more than once")
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        c = missing[0]
        extra = [n for n in names if n not in LOG_COLUMNS]
        close = difflib.get_close_matches(c, extra, n=1, cutoff=0.6)
        hint = f"; found {close[0]!r}, did you mean {c!r}?" if close else ""
        raise LogError(
            f"{path}: missing column {c!r}{hint} (required: {', '.join(REQUIRED)}; "
            f"found: {', '.join(names) or 'none'})"
        )
    warnings = []
    for n in names:
        if n not in LOG_COLUMNS:
            close = difflib.get_close_matches(n, OPTIONAL, n=1, cutoff=0.8)
            if close and close[0] not in names:
                warnings.append(f"{path}: column {n!r} is ignored; did you mean {close[0]!r}?")
    opt = [c for c in OPTIONAL if c in names]
    for a, b in (("dq1", "dq2"), ("dq1_ref", "dq2_ref"), ("delta_hat1", "delta_hat2")):
        if (a in opt) != (b in opt):
            have, lack = (a, b) if a in opt else (b, a)
            raise LogError(f"{path}: column {have!r} is present but {lack!r} is missing")
    return opt, warnings


def _too_many(path: Path, n: int) -> LogError:
    return LogError(
        f"{path}: {n:,} or more data rows exceeds the limit of {MAX_ROWS:,} rows "
        "(decimate the log, or split it into several trials)"
    )


def _numeric(path: Path, df: pd.DataFrame, row0: int, line0: int | None) -> pd.DataFrame:
    """Convert every column to float64, naming the first non-numeric cell."""
    out = {}
    for c in df.columns:
        col = df[c]
        if not pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col):
            num = pd.to_numeric(col, errors="coerce")
            bad = np.flatnonzero(num.isna().to_numpy() & col.notna().to_numpy())
            if bad.size:
                i = int(bad[0])
                where = f" (line {line0 + i})" if line0 is not None else ""
                raise LogError(
                    f"{path}: row {row0 + i}{where}, column {c!r}: "
                    f"expected a number, got {col.iloc[i]!r}"
                )
            col = num
        out[c] = col.to_numpy(dtype=np.float64)
    return pd.DataFrame(out)


def _read_csv(path: Path, cols: list[str] | None) -> tuple[pd.DataFrame, int]:
    """Read the needed CSV columns in chunks; returns the frame and the header's line."""
    skip = 0
    first = ""
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:
        for line in fh:
            if line.startswith("#"):
                skip += 1
                continue
            first = line
            break
    if not first.strip():
        raise LogError(
            f"{path}: empty file; expected a header line with columns {', '.join(REQUIRED)}"
        )
    names = [c.strip() for c in next(csv.reader([first]))]
    if cols is None:
        return pd.DataFrame(columns=names), skip + 1
    idx = [names.index(c) for c in cols]
    parts, n = [], 0
    try:
        reader = pd.read_csv(
            path, skiprows=skip, usecols=idx, chunksize=CSV_CHUNK_ROWS, skipinitialspace=True
        )
        for chunk in reader:
            chunk.columns = [names[i] for i in sorted(idx)]
            parts.append(_numeric(path, chunk, n + 1, skip + 2 + n))
            n += len(chunk)
            if n > MAX_ROWS:
                raise _too_many(path, n)
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        msg = " ".join(str(exc).split())
        raise LogError(f"{path}: not a valid CSV table ({msg})") from None
    df = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)
    return df, skip + 1


def _parquet_columns(path: Path) -> tuple[list[str], int]:
    import pyarrow.parquet as pq

    try:
        pf = pq.ParquetFile(path)
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise LogError(f"{path}: not a readable Parquet file ({type(exc).__name__})") from None
    return list(pf.schema_arrow.names), pf.metadata.num_rows


def _read_parquet(path: Path, cols: list[str]) -> pd.DataFrame:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)
    for c in cols:
        typ = pf.schema_arrow.field(c).type
        if not (pa.types.is_floating(typ) or pa.types.is_integer(typ)):
            raise LogError(f"{path}: column {c!r} has type {typ}; expected numbers (float64)")
    table = pf.read(columns=cols)
    return pd.DataFrame({c: table.column(c).to_numpy().astype(np.float64) for c in cols})


def read_log(
    path: Path,
    *,
    fmt: str = "auto",
    angle: str = "rad",
    time: str = "s",
    resample: str = "refuse",
    unit_check: str = "warn",
) -> LogData:
    """Read, validate and complete one log file (see docs/logs.md for every rule).

    Parameters
    ----------
    path : CSV or Parquet file.
    fmt : ``"auto"`` (from the suffix), ``"csv"`` or ``"parquet"``.
    angle : unit of the angle columns, ``"rad"`` or ``"deg"`` (velocities: angle per time).
    time : unit of ``t``, ``"s"`` or ``"ms"``.
    resample : ``"refuse"`` an irregular log, or interpolate it ``"linear"``-ly.
    unit_check : ``"warn"`` or ``"error"`` when ``|angle| > LOG_ANGLE_LIMIT`` with rad.

    Returns
    -------
    LogData in rad, rad/s and s, ``t`` shifted to start at 0.

    Raises
    ------
    LogError
        With a one-line message naming the file, row or column, and what was expected.
    """
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: log file does not exist")
    if not path.is_file():
        raise LogError(f"{path}: not a regular file")
    kind = _fmt(path, fmt)
    line0: int | None = None
    if kind == "csv":
        if path.stat().st_size == 0:
            raise LogError(
                f"{path}: empty file; expected a header line with columns {', '.join(REQUIRED)}"
            )
        head, _ = _read_csv(path, None)
        opt, warnings = _check_columns(path, list(head.columns))
        cols = [*REQUIRED, *opt]
        df, header_line = _read_csv(path, cols)
        line0 = header_line + 1  # line of data row 1
    else:
        names, nrows = _parquet_columns(path)
        opt, warnings = _check_columns(path, names)
        cols = [*REQUIRED, *opt]
        if nrows > MAX_ROWS:
            raise _too_many(path, nrows)
        df = _read_parquet(path, cols)
    n = len(df)

    def where(i: int) -> str:
        return f"row {i + 1}" + (f" (line {line0 + i})" if line0 is not None else "")

    if n == 0:
        raise LogError(f"{path}: no data rows (header only); expected at least {MIN_ROWS} rows")
    a = {c: df[c].to_numpy(dtype=np.float64) for c in cols}
    for c in cols:
        bad = np.flatnonzero(~np.isfinite(a[c]))
        if bad.size:
            i = int(bad[0])
            what = "empty/NaN" if np.isnan(a[c][i]) else "infinite"
            raise LogError(
                f"{path}: {where(i)}, column {c!r}: {what} value; expected a finite number"
            )
    if n < MIN_ROWS:
        raise LogError(f"{path}: {n} data rows; expected at least {MIN_ROWS}")
    t = a.pop("t")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        how = "repeats" if d[i - 1] == 0 else "goes back from"
        raise LogError(
            f"{path}: {where(i)}, column 't': time {how} {float(t[i - 1])!r} "
            f"(t = {float(t[i])!r}); "
            "expected strictly increasing times"
        )
    if time == "ms":
        t = t / 1000.0
    t0 = float(t[0])
    t = t - t0
    irregular = check_sampling(t)
    resampled = False
    if irregular is not None:
        i, step = irregular
        if resample != "linear":
            med = float(np.median(np.diff(t)))
            raise LogError(
                f"{path}: {where(i)}, column 't': irregular sampling, step {step:.6g} s vs "
                f"median {med:.6g} s (tolerance {DT_TOLERANCE:.0%}); "
                "expected a uniform grid, or set resample: linear"
            )
        t, a = resample_linear(t, a)
        resampled = True
        warnings.append(
            f"{path}: irregular sampling from {where(i)}; resampled linearly onto "
            f"{len(t):,} samples at dt = {np.median(np.diff(t)):.6g} s"
        )
    if angle == "deg":
        for c in _ANGLE_COLS:
            if c in a:
                a[c] = np.deg2rad(a[c])
    if time == "ms":  # velocities are angle per time unit
        for c in ("dq1", "dq2", "dq1_ref", "dq2_ref"):
            if c in a:
                a[c] = a[c] * 1000.0
    if angle == "rad":
        for c in ("q1", "q2", "q1_ref", "q2_ref"):
            big = np.flatnonzero(np.abs(a[c]) > LOG_ANGLE_LIMIT)
            if big.size:
                i = int(big[0])
                msg = (
                    f"{path}: {where(i) if not resampled else f'sample {i + 1}'}, column {c!r}: "
                    f"|{c}| = {abs(a[c][i]):.4g} > {LOG_ANGLE_LIMIT:.4g} rad (4 turns); "
                    "are the angles in degrees? (set units.angle: deg)"
                )
                if unit_check == "error":
                    raise LogError(msg)
                warnings.append(msg)
                break

    def pair(c: str) -> np.ndarray:
        return np.stack([a[f"{c}1"], a[f"{c}2"]], axis=1) if f"{c}1" in a else np.empty(0)

    dt = float((t[-1] - t[0]) / (len(t) - 1))
    q, q_ref = np.stack([a["q1"], a["q2"]], 1), np.stack([a["q1_ref"], a["q2_ref"]], 1)
    derived = []
    dq = pair("dq")
    if dq.size == 0:
        dq = derivative(q, dt)
        derived.append("dq")
    if "dq1_ref" in a:
        dq_ref = np.stack([a["dq1_ref"], a["dq2_ref"]], 1)
    else:
        dq_ref = derivative(q_ref, dt)
        derived.append("dq_ref")
    dh = np.stack([a["delta_hat1"], a["delta_hat2"]], 1) if "delta_hat1" in a else None
    return LogData(
        path=path, format=kind, sha256=_sha256(path), t=t, q=q, dq=dq, q_ref=q_ref,
        dq_ref=dq_ref, u=np.stack([a["u1"], a["u2"]], 1), delta_hat=dh, rows_read=n, t0=t0,
        resampled=resampled, derived=derived, warnings=warnings,
    )  # fmt: skip


def read_trial_log(cfg: LogTrialConfig, *, strict: bool = False) -> LogData:
    """:func:`read_log` with a log trial's settings; ``strict`` turns unit warnings to errors."""
    return read_log(
        Path(cfg.path),
        fmt=cfg.format,
        angle=cfg.units.angle,
        time=cfg.units.time,
        resample=cfg.resample,
        unit_check="error" if strict else cfg.unit_check,
    )


# --------------------------------------------------------------------------- result shape
def to_series(data: LogData, alpha, links: tuple[float, float]) -> pd.DataFrame:
    """The stored series (``scararepro.sim.SERIES_COLUMNS``) of a log.

    ``e``, ``r`` are derived with ``alpha``; x, y by forward kinematics with ``links`` [m];
    ``delta_hat`` is NaN when not logged; ``w_norm_a``, ``w_norm_b`` are always NaN (a log
    does not know the observer's weights).
    """
    from scararepro.model import forward_kinematics
    from scararepro.sim import SERIES_COLUMNS

    e, r = sliding_variable(data.q, data.dq, data.q_ref, data.dq_ref, alpha)
    n = len(data.t)
    dh = data.delta_hat if data.delta_hat is not None else np.full((n, 2), np.nan)
    cols = [
        data.t[:, None], data.q, data.dq, data.q_ref, data.dq_ref, e, r, data.u, dh,
        np.full((n, 2), np.nan), forward_kinematics(data.q, links),
        forward_kinematics(data.q_ref, links),
    ]  # fmt: skip
    return pd.DataFrame(np.hstack(cols), columns=list(SERIES_COLUMNS))


def log_metrics(cfg: LogTrialConfig, data: LogData) -> dict:
    """The ``metrics.json`` payload of a logged trial (same keys as a simulated one)."""
    e = data.q - data.q_ref
    m = metrics_mod.compute(
        data.t, e, data.u, units=cfg.metrics.units, chatter_window=cfg.metrics.chatter_window
    )
    return {
        "schema_version": metrics_mod.METRICS_SCHEMA,
        "trial": cfg.name,
        "source": "log",
        "status": "ok",
        "diverged_at": None,
        "reason": None,
        "complete": True,
        "config_hash": cfg.config_hash(),
        "seed": None,
        "controller": cfg.controller.kind,
        "saturation": cfg.saturation.kind,
        "law_form": cfg.controller.law_form,
        "units": cfg.metrics.units,
        "T": float(data.t[-1]),
        "Ts": data.dt,
        "loop_fallbacks": 0,
        "metadata": cfg.metadata.model_dump(mode="json"),
        "log": {
            "path": str(data.path),
            "format": data.format,
            "sha256": data.sha256,
            "rows": data.rows_read,
            "samples": len(data.t),
            "t0_s": data.t0,
            "resampled": data.resampled,
            "derived": list(data.derived),
            "angle_unit": cfg.units.angle,
            "time_unit": cfg.units.time,
            "warnings": list(data.warnings),
        },
        **m,
    }
