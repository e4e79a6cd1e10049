"""The report's one reader of stored results: experiments (their trials) and sweeps.

Every section of the report reads the results folder through this module (layout of
:mod:`scararepro.results.storage`), each folder under its shared lock, so what is read is one
consistent snapshot; nothing here renders. A damaged folder raises
:class:`scararepro.results.storage.ResultsError`, one being written
:class:`~scararepro.results.storage.ResultsBusy`.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from scararepro.results.storage import (
    MANIFEST,
    ResultsError,
    experiments,
    read_json,
    read_manifest,
    read_metrics,
    read_series,
    results_lock,
    trial_dirs,
)

#: Columns a trial's series must have for the figures (the rest are optional).
REQUIRED_SERIES = ("t", "q1", "q2", "q1_ref", "q2_ref", "e1", "e2", "u1", "u2")


@dataclass
class TrialData:
    """One stored trial: its metrics, resolved config and (for paper experiments) series."""

    name: str
    dir: Path
    metrics: dict
    config: dict | None = None
    series: pd.DataFrame | None = None

    @property
    def status(self) -> str:
        return str(self.metrics["status"])

    @property
    def source(self) -> str:
        return str(self.metrics.get("source", "sim"))

    @property
    def units(self) -> str:
        return str(self.metrics.get("units", "deg"))


@dataclass
class ExperimentData:
    name: str
    dir: Path
    manifest: dict
    trials: list[TrialData] = field(default_factory=list)

    def trial(self, name: str) -> TrialData | None:
        return next((t for t in self.trials if t.name == name), None)

    @property
    def metrics(self) -> dict[str, dict]:
        return {t.name: t.metrics for t in self.trials}


def _check_series(path: Path, df: pd.DataFrame) -> None:
    missing = [c for c in REQUIRED_SERIES if c not in df.columns]
    if missing:
        raise ResultsError(f"{path}: missing column(s) {', '.join(missing)}")
    if len(df) == 0:
        raise ResultsError(f"{path}: no rows")


def _with_tip(df: pd.DataFrame, config: dict | None) -> pd.DataFrame:
    """Add ``x, y, x_ref, y_ref`` [m] from the joint angles when a series lacks them."""
    if all(c in df.columns for c in ("x", "y", "x_ref", "y_ref")):
        return df
    from scararepro.core.model import SR800_LINKS, forward_kinematics

    links = tuple((config or {}).get("plant", {}).get("link_lengths", SR800_LINKS))
    df = df.copy()
    xy = forward_kinematics(df[["q1", "q2"]].to_numpy(), links)  # type: ignore[arg-type]
    xr = forward_kinematics(df[["q1_ref", "q2_ref"]].to_numpy(), links)  # type: ignore[arg-type]
    df["x"], df["y"], df["x_ref"], df["y_ref"] = xy[:, 0], xy[:, 1], xr[:, 0], xr[:, 1]
    return df


def load_experiment_results(exp_dir: Path, with_series: bool) -> ExperimentData:
    """Read a manifest and every trial it lists, holding the folder's shared lock.

    Raises ResultsError when damaged, :class:`scararepro.results.storage.ResultsBusy` while
    another process writes the folder (so what is read is one consistent snapshot).
    """
    with results_lock(Path(exp_dir), shared=True):
        return _load_experiment_results(Path(exp_dir), with_series)


def _load_experiment_results(exp_dir: Path, with_series: bool) -> ExperimentData:
    man = read_manifest(exp_dir)
    configs = {c.get("name"): c for c in man.get("resolved_config") or [] if isinstance(c, dict)}
    data = ExperimentData(str(man.get("experiment", exp_dir.name)), exp_dir, man)
    for name, tdir in trial_dirs(exp_dir, man):
        metrics = read_metrics(tdir)
        cfg = configs.get(name)
        series = None
        if with_series:
            series = read_series(tdir)
            _check_series(tdir / "series.parquet", series)
            series = _with_tip(series, cfg)
        data.trials.append(TrialData(name, tdir, metrics, cfg, series))
    return data


def load_experiments(
    runs_dir: Path, paper_names: Collection[str]
) -> tuple[dict[str, ExperimentData], list[ExperimentData]]:
    """The experiments named in ``paper_names`` (by name, with series) and the other
    experiments (without series) under ``runs_dir``; sweeps are left to :func:`find_sweeps`."""
    dirs = experiments(runs_dir)
    if not dirs:
        raise ResultsError(f"{runs_dir}: no experiment (folder with manifest.json) found")
    paper: dict[str, ExperimentData] = {}
    other: list[ExperimentData] = []
    for d in dirs:
        if read_manifest(d).get("kind") == "sweep":
            continue  # sweeps have their own section (scararepro.report.sweep_section)
        if d.name in paper_names:
            paper[d.name] = load_experiment_results(d, with_series=True)
        else:
            other.append(load_experiment_results(d, with_series=False))
    return paper, other


def find_sweeps(runs_dir: Path) -> list[tuple[Path, dict, pd.DataFrame]]:
    """``(folder, manifest, table)`` of every sweep under ``runs_dir``, sorted by name."""
    from scararepro.sweeps.run import SWEEP_TABLE

    out: list[tuple[Path, dict, pd.DataFrame]] = []
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        return out
    for d in sorted(p for p in runs_dir.iterdir() if (p / MANIFEST).is_file()):
        with results_lock(d, shared=True):  # a consistent table and manifest, or ResultsBusy
            man = read_json(d / MANIFEST)
            if man.get("kind") != "sweep":
                continue
            table = d / str(man.get("table", SWEEP_TABLE))
            if not table.is_file():
                raise ResultsError(f"{table}: missing (listed by {d / MANIFEST})")
            try:
                df = pd.read_parquet(table)
            except Exception as exc:  # pyarrow raises several types for damaged files
                raise ResultsError(f"{table}: damaged Parquet ({type(exc).__name__})") from None
        out.append((d, man, df))
    return out
