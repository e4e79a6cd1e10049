"""Write stored trials in the log format (docs/logs.md), so they can be ingested again.

The format is described in ``docs/logs.md`` of a checkout; installed, it is packaged at
``scararepro/data/docs/logs.md`` and ``scararepro init DIR`` writes it to ``DIR/docs/``.

``scararepro export RUN_DIR`` takes an experiment folder (with ``manifest.json``) or one
trial folder (with ``metrics.json`` and ``series.parquet``) and writes one file per trial
(a ``.mcap`` file or a ``.rosbag2`` folder for the bag formats, :mod:`scararepro.results.bags`):
columns :data:`scararepro.results.logs.LOG_COLUMNS` in rad, rad/s and s. The velocities are
exported too, so an ingest derives nothing and gives the same metrics. CSV floats are
written as the shortest text that reads back to the same float64 (Python's ``repr``:
``0.03``, not ``0.029999999999999999``), so the file round-trips exactly and stays short.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from scararepro.results.logdata import LOG_COLUMNS
from scararepro.results.storage import (
    MANIFEST,
    METRICS,
    ResultsError,
    atomic_write,
    read_json,
    read_manifest,
    read_series,
)

#: How CSV floats are written: None is pandas' default, the shortest round-trip text
#: (``repr``); float64 -> text -> float64 is exact.
CSV_FLOAT_FORMAT: str | None = None


@dataclass
class Exported:
    """One written file and what to know about it."""

    trial: str
    path: Path
    rows: int
    warnings: list[str] = field(default_factory=list)


def _trials(run_dir: Path) -> tuple[str | None, list[tuple[str, Path]]]:
    """``(experiment or None, [(trial name, trial folder)])`` of RUN_DIR."""
    if (run_dir / MANIFEST).is_file():
        man = read_manifest(run_dir)
        if not man["trials"]:
            why = (
                "a sweep keeps only sweep.parquet unless its spec sets store_series: true"
                if man.get("kind") == "sweep"
                else "the run stored no trial"
            )
            raise ResultsError(f"{run_dir}: no stored trial series to export ({why})")
        return man.get("experiment"), [(t["name"], run_dir / t["dir"]) for t in man["trials"]]
    if (run_dir / METRICS).is_file():
        m = read_json(run_dir / METRICS)
        return None, [(str(m.get("trial", run_dir.name)), run_dir)]
    raise ResultsError(
        f"{run_dir}: neither an experiment folder ({MANIFEST}) nor a trial folder ({METRICS})"
    )


def measured(series: pd.DataFrame, alpha: tuple[float, float]) -> pd.DataFrame:
    """``series`` with q, dq replaced by what the controller measured.

    The stored series holds the plant's true q, dq, and the errors the controller saw:
    ``e = q_m - q_ref`` and ``r = de + alpha e``. So ``q_m = q_ref + e`` and
    ``dq_m = dq_ref + r - alpha e`` (eqs. 5-6), which is what a real logger records.
    """
    out = series.copy()
    for j, a in enumerate(alpha, start=1):
        e, r = series[f"e{j}"], series[f"r{j}"]
        out[f"q{j}"] = series[f"q{j}_ref"] + e
        out[f"dq{j}"] = series[f"dq{j}_ref"] + (r - a * e)
    return out


def _alpha_of(run_dir: Path, name: str) -> tuple[float, float] | None:
    """The trial's alpha from the experiment manifest's resolved config, if there is one."""
    for d in (run_dir, run_dir.parent):
        if (d / MANIFEST).is_file():
            for t in read_manifest(d).get("resolved_config", []):
                if t.get("name") == name and t.get("source", "sim") == "sim":
                    a = t["controller"]["gains"]["alpha"]
                    return (float(a), float(a)) if isinstance(a, int | float) else tuple(a)
    return None


def log_frame(
    series: pd.DataFrame, every: int = 1, alpha: tuple[float, float] | None = None
) -> tuple[pd.DataFrame, list[str]]:
    """The log-format columns of a stored series, keeping every ``every``-th row.

    Rows from the first non-finite value on (a diverged trial) are dropped; delta_hat is
    left out when it is entirely NaN (a log without it). When the controller saw other
    values than the true states (noise, quantisation, stale measurements) and ``alpha`` is
    known, the measured q, dq are exported (:func:`measured`). Returns the frame and
    warnings.
    """
    warnings: list[str] = []
    if alpha is not None and {"e1", "r1", "q1_ref", "dq1_ref"} <= set(series.columns):
        e = series[["e1", "e2"]].to_numpy()
        qe = series[["q1", "q2"]].to_numpy() - series[["q1_ref", "q2_ref"]].to_numpy()
        if not np.array_equal(e, qe):
            series = measured(series, alpha)
            warnings.append(
                "the controller saw noisy/quantised/stale measurements: exported q, dq are "
                "those measurements (q_ref + e, dq_ref + r - alpha e), not the true states"
            )
    cols = [c for c in LOG_COLUMNS if c in series.columns]
    df = series[cols].astype(np.float64)
    if "delta_hat1" in df and df[["delta_hat1", "delta_hat2"]].isna().all().all():
        df = df.drop(columns=["delta_hat1", "delta_hat2"])
    finite = np.isfinite(df.to_numpy()).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        warnings.append(f"non-finite values from row {first + 1}: exported rows 1..{first}")
        df = df.iloc[:first]
    if alpha is None and {"e1", "q1", "q1_ref"} <= set(series.columns):
        e = series[["e1", "e2"]].to_numpy()[: len(df)]
        qe = (series[["q1", "q2"]].to_numpy() - series[["q1_ref", "q2_ref"]].to_numpy())[: len(df)]
        if not np.array_equal(e, qe):
            warnings.append(
                "the controller saw noisy/quantised measurements: the exported q, dq are the "
                "plant's true states, so metrics of the log differ from the trial's"
            )
    return df.iloc[::every].reset_index(drop=True), warnings


def write_log(df: pd.DataFrame, path: Path, fmt: str, header: list[str]) -> None:
    """Atomically write a log-format frame as CSV (``#`` comment header) or Parquet."""
    if fmt == "csv":

        def write(fh) -> None:
            text = "".join(f"# {line}\n" for line in header)
            text += df.to_csv(index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
            fh.write(text.encode())

        atomic_write(path, write)
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = {**(table.schema.metadata or {}), b"scararepro": json.dumps(header).encode()}
        table = table.replace_schema_metadata(meta)
        atomic_write(path, lambda fh: pq.write_table(table, fh))


def export_run(run_dir: Path, out: Path, fmt: str = "csv", every: int = 1) -> list[Exported]:
    """Export every trial of ``run_dir`` to ``out/<trial dir>.<fmt>``; returns what was written.

    Raises ResultsError for a missing or damaged results folder.
    """
    from scararepro.results.runner import trial_dirname

    if fmt not in ("csv", "parquet", "mcap", "rosbag2"):
        raise ResultsError(f"--format {fmt!r}: expected csv, parquet, mcap or rosbag2")
    if every < 1:
        raise ResultsError(f"--every {every}: expected an integer >= 1")
    run_dir = Path(run_dir)
    experiment, trials = _trials(run_dir)
    done = []
    for name, tdir in trials:
        m = read_json(tdir / METRICS)
        df, warnings = log_frame(read_series(tdir), every, _alpha_of(run_dir, name))
        if len(df) == 0:
            raise ResultsError(f"{tdir}: no finite rows to export")
        source = m.get("source", "sim")
        kind = "SIMULATED trial (not hardware)" if source == "sim" else f"{source} trial"
        header = [
            "scararepro export, log format (docs/logs.md; `scararepro init DIR` writes it): "
            "angles rad, velocities rad/s, t s",
            f"{kind} {name!r}" + (f" of experiment {experiment!r}" if experiment else ""),
            f"config_hash {m.get('config_hash')}, controller {m.get('controller')}, "
            f"saturation {m.get('saturation')}, every {every} sample(s)",
        ]
        path = Path(out) / f"{trial_dirname(name)}.{fmt}"
        if fmt in ("mcap", "rosbag2"):
            from scararepro.results.bags import write_bag
            from scararepro.results.logdata import LogError

            try:
                write_bag(df, path, fmt, header)
            except LogError as exc:
                raise ResultsError(str(exc)) from None
        else:
            write_log(df, path, fmt, header)
        done.append(Exported(name, path, len(df), warnings))
    return done
