"""Expand an experiment into trials, run them, and store results with their provenance.

This is the I/O layer above the pure core. It writes the layout of
:mod:`scararepro.storage`; a trial whose stored ``config_hash`` matches is skipped, so an
interrupted run resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import platform
import re
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from scararepro import __version__
from scararepro import metrics as metrics_mod
from scararepro.config import Experiment, TrialConfig
from scararepro.storage import (
    MANIFEST,
    METRICS,
    RESULTS_SCHEMA,
    SERIES,
    ResultsError,
    read_json,
    write_json,
    write_parquet,
)

_PACKAGES = ("numpy", "scipy", "pandas", "pyarrow", "pydantic", "pyyaml", "numba")


def trial_dirname(name: str) -> str:
    """A file-system-safe folder name for a trial; a short hash keeps it unique.

    >>> trial_dirname("grnn_smc")
    'grnn_smc'
    >>> trial_dirname("a/b")[:4]
    'a_b-'
    """
    slug = re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".") or "trial"
    if slug == name:
        return slug
    return f"{slug[:60]}-{hashlib.sha256(name.encode()).hexdigest()[:8]}"


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "scararepro": __version__}
    for p in _PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "absent"
    return out


def git_commit(where: Path | None = None) -> str | None:
    """The commit of the source tree (``-dirty`` if modified), or None outside git."""
    cwd = where or Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=5
        )
        if sha.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd, capture_output=True, text=True, timeout=5,
        )  # fmt: skip
        return sha.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


@dataclass
class TrialOutcome:
    name: str
    dirname: str
    metrics: dict
    skipped: bool
    seconds: dict = field(default_factory=dict)


def trial_identity(cfg: TrialConfig) -> dict:
    """What names a simulated trial in its metrics: config hash, variant, units, T, Ts."""
    return {
        "config_hash": cfg.config_hash(),
        "controller": cfg.controller.kind,
        "saturation": cfg.saturation.kind,
        "law_form": cfg.controller.law_form,
        "units": cfg.metrics.units,
        "T": cfg.timing.T,
        "Ts": cfg.timing.Ts,
    }


def trial_metrics(cfg: TrialConfig, result) -> dict:
    """The ``metrics.json`` payload of a simulated trial."""
    m = metrics_mod.compute(
        result.t, result.e, result.u,
        units=cfg.metrics.units, chatter_window=cfg.metrics.chatter_window,
        chatter_skip=cfg.metrics.chatter_skip,
    )  # fmt: skip
    return {
        "schema_version": metrics_mod.METRICS_SCHEMA,
        "trial": cfg.name,
        "source": "sim",
        "status": result.status,
        "diverged_at": result.diverged_at,
        "reason": result.reason,
        "complete": result.status == "ok",
        "seed": cfg.timing.seed,
        **trial_identity(cfg),
        "loop_fallbacks": result.loop_fallbacks,
        **m,
        **weight_metrics(result.w_norms),
    }


def weight_metrics(w_norms) -> dict[str, float]:
    """Final and largest observer weight norms (``a``- and ``B``-weights): weight drift."""
    if len(w_norms) == 0:
        return {}
    return {
        "w_norm_a_final": float(w_norms[-1, 0]),
        "w_norm_b_final": float(w_norms[-1, 1]),
        "w_norm_a_max": float(w_norms[:, 0].max()),
        "w_norm_b_max": float(w_norms[:, 1].max()),
    }


def _stored_hash(trial_dir: Path) -> str | None:
    try:
        if not (trial_dir / SERIES).is_file():
            return None
        return read_json(trial_dir / METRICS).get("config_hash")
    except ResultsError:
        return None


def run_log_trial(cfg, trial_dir: Path, data=None) -> TrialOutcome:
    """Ingest one logged trial (``source: log``) into the same layout as a simulated one.

    ``data`` is the already validated :class:`scararepro.logs.LogData`, else the log is
    read (and fully validated) here before anything is written.
    """
    from scararepro import logs

    t0 = time.perf_counter()
    if data is None:
        data = logs.read_trial_log(cfg)
    series = logs.to_series(data, cfg.controller.gains.alpha_pair, cfg.plant.link_lengths)
    m = logs.log_metrics(cfg, data)
    t1 = time.perf_counter()
    write_parquet(trial_dir / SERIES, series)
    write_json(trial_dir / METRICS, m)
    t2 = time.perf_counter()
    return TrialOutcome(cfg.name, trial_dir.name, m, False, {"simulate": t1 - t0, "write": t2 - t1})


def run_trial(
    cfg: TrialConfig, trial_dir: Path, progress=None, engine: str = "auto"
) -> TrialOutcome:
    """Simulate one trial and store its series and metrics (series first, metrics last).

    ``engine``: ``auto`` (the compiled :mod:`scararepro.engine` when it supports ``cfg``,
    else the reference), ``reference`` (:func:`scararepro.sim.simulate`) or ``numba``.
    ``metrics.json`` records the one used as ``engine``; ``seconds["compile"]`` is the
    one-off compile / cache-load time of the compiled loop (0 after the first trial).
    """
    if cfg.source == "log":  # a LogTrialConfig (issue 4)
        return run_log_trial(cfg, trial_dir)
    t0 = time.perf_counter()
    compile_s = 0.0
    if engine == "reference":
        from scararepro.sim import simulate

        res, used = simulate(cfg, progress=progress), "reference"
    else:
        from scararepro import engine as eng  # numba: its import counts as compile time

        if engine == "numba" or eng.available(cfg):
            if eng.warmup() > 0.0:  # the first compiled trial of this process
                compile_s = time.perf_counter() - t0
        res, used = eng.run(cfg, engine=engine, progress=progress)
    t1 = time.perf_counter()
    m = {**trial_metrics(cfg, res), "engine": used}
    write_parquet(trial_dir / SERIES, res.to_pandas())
    write_json(trial_dir / METRICS, m)
    t2 = time.perf_counter()
    seconds = {"compile": compile_s, "simulate": t1 - t0 - compile_s, "write": t2 - t1}
    return TrialOutcome(cfg.name, trial_dir.name, m, False, seconds)


def manifest(exp: Experiment, outcomes: list[TrialOutcome], wall: float, complete: bool) -> dict:
    src = Path(exp.source_path)
    try:
        file_sha = hashlib.sha256(src.read_bytes()).hexdigest()
    except OSError:
        file_sha = None
    resolved = [t.model_dump(mode="json") for t in exp.trials]
    return {
        "schema_version": RESULTS_SCHEMA,
        "experiment": exp.name,
        "description": exp.description,
        "config_file": str(src),
        "config_file_sha256": file_sha,
        "config_hash": hashlib.sha256(repr(resolved).encode()).hexdigest()[:16],
        "resolved_config": resolved,
        "trials": [
            {
                "name": o.name,
                "dir": o.dirname,
                "config_hash": o.metrics.get("config_hash"),
                "seed": o.metrics.get("seed"),
                "status": o.metrics.get("status"),
                "source": o.metrics.get("source", "sim"),
            }
            for o in outcomes
        ],  # fmt: skip
        "complete": complete,
        "versions": package_versions(),
        "git_commit": git_commit(),
        "wall_time_s": round(wall, 3),
    }


TrialRunner = Callable[[TrialConfig, Path], TrialOutcome]


def _prepare_logs(exp: Experiment, exp_dir: Path, resume: bool) -> dict:
    """Read every logged trial that will run; raises scararepro.logs.LogError on a bad one."""
    todo = [
        c for c in exp.trials
        if c.source == "log"
        and not (resume and _stored_hash(exp_dir / trial_dirname(c.name)) == c.config_hash())
    ]  # fmt: skip
    if not todo:
        return {}
    from scararepro import logs

    return {c.name: logs.read_trial_log(c) for c in todo}


def run_experiment(
    exp: Experiment,
    out_dir: Path,
    *,
    resume: bool = True,
    on_start: Callable[[int, Any], None] | None = None,  # TrialConfig | LogTrialConfig
    on_done: Callable[[TrialOutcome], None] | None = None,
    progress=None,
    engine: str = "auto",
) -> list[TrialOutcome]:
    """Run every trial of ``exp`` under ``out_dir/<experiment>/`` and write the manifest.

    ``engine`` chooses the simulation loop of each trial, see :func:`run_trial`.

    Trials already stored with the same config hash are skipped when ``resume``. On
    KeyboardInterrupt the manifest is written (``complete: false``) and the interrupt
    re-raised; finished trials stay on disk.
    """
    exp_dir = Path(out_dir) / exp.name
    t0 = time.perf_counter()
    outcomes: list[TrialOutcome] = []
    complete = False
    # logged trials are read and validated in full before anything is written (issue 4)
    log_data = _prepare_logs(exp, exp_dir, resume)
    try:
        for i, cfg in enumerate(exp.trials):
            tdir = exp_dir / trial_dirname(cfg.name)
            if on_start:
                on_start(i, cfg)
            if resume and _stored_hash(tdir) == cfg.config_hash():
                o = TrialOutcome(cfg.name, tdir.name, read_json(tdir / METRICS), True)
            elif cfg.source == "log":
                o = run_log_trial(cfg, tdir, log_data.pop(cfg.name, None))
            else:
                o = run_trial(cfg, tdir, progress=progress, engine=engine)
            outcomes.append(o)
            if on_done:
                on_done(o)
        complete = True
    finally:
        write_json(exp_dir / MANIFEST, manifest(exp, outcomes, time.perf_counter() - t0, complete))
    return outcomes


def planned_action(exp: Experiment, cfg, out_dir: Path, *, fresh: bool = False) -> str:
    """What :func:`run_experiment` would do with trial ``cfg`` of ``exp`` (``run --dry-run``)."""
    stored = _stored_hash(Path(out_dir) / exp.name / trial_dirname(cfg.name))
    if stored is None:
        return "run"
    if fresh:
        return "run (--fresh: replaces the stored trial)"
    if stored == cfg.config_hash():
        return "skip (stored)"
    return "run (the stored trial has another config)"
