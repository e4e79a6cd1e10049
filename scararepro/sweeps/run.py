"""Running a sweep: one task a trial on an executor, stored as a tidy table and a manifest.

Results (``runs/<name>/``): ``sweep.parquet``, one tidy row per trial (swept keys as
columns named by their dotted path, metrics as columns, ``status``, ``config_hash``,
``seed``), and ``manifest.json`` (the runner's schema with ``kind: sweep``; its
``trials`` lists only the trials stored in the runner's layout, i.e. with
``store_series: true`` a folder ``<trial dir>/`` holding ``series.parquet`` and
``metrics.json``; error trials have no folder).

A rerun skips a trial whose config hash is stored with status ``ok`` or ``diverged`` (and,
with ``store_series``, whose folder is whole and of that config); a damaged one is rerun
with a note, a stored trial of another config is refused until ``--fresh``, and ``error``
trials are retried. One writer holds a sweep folder at a time (the folder lock).
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scararepro.config import (
    Experiment,
    TrialConfig,
)
from scararepro.sweeps.spec import Sweep, SweepTrial

#: File name of the tidy table under ``runs/<sweep name>/``.
SWEEP_TABLE = "sweep.parquet"
#: Least time between two checkpoints of the table [s] (a 1000-trial manifest is ~3 MB).
CHECKPOINT_MIN_S = 5.0
#: Largest share of a sweep's wall time spent writing checkpoints: the next one waits at
#: least ``last checkpoint's duration / CHECKPOINT_SHARE`` (a 6144-trial manifest is 17 MB
#: and took about 2 s to write, every 5 s, on the loaded 2-core machine).
CHECKPOINT_SHARE = 0.05
#: Statuses of a stored trial that a rerun does not repeat.
DONE_STATUSES = ("ok", "diverged")


# --------------------------------------------------------------------------- tasks
@dataclass(frozen=True)
class TrialTask:
    """Trial configs (``TrialConfig.model_dump(mode="json")``) to run in one call."""

    configs: list[dict]
    store_series: bool = False
    #: ``auto`` (compiled engine when it supports the config), ``reference`` or ``numba``.
    engine: str = "auto"


@dataclass
class TrialResult:
    """A trial's ``metrics.json`` payload (status ok | diverged | error) and its series."""

    metrics: dict
    series: Any = None
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def _run_one(cfg_json: dict, store_series: bool, engine: str = "auto") -> TrialResult:
    import time

    from scararepro.config import TrialConfig
    from scararepro.core import loop
    from scararepro.results import records

    cfg = TrialConfig.model_validate(cfg_json)
    t0 = time.perf_counter()
    try:
        # the true mismatch delta is a series column only: not computed without the series
        res, used = loop.run(cfg, engine=engine, delta=store_series)
        m = records.sim_record(cfg, res, used)
        series = res.to_pandas() if store_series else None
    except Exception as exc:  # recorded as an error trial; the sweep goes on
        m, series = records.error_record(cfg, f"{type(exc).__name__}: {exc}"), None
    return TrialResult(m, series, time.perf_counter() - t0)


def run_task(task: TrialTask) -> list[TrialResult]:
    """Run every trial of ``task`` (the function every executor calls)."""
    return [_run_one(c, task.store_series, task.engine) for c in task.configs]


# --------------------------------------------------------------------------- the table
_ID_COLUMNS = ("trial_index", "trial", "variant", "replicate", "seed")
_STATUS_COLUMNS = (
    "status", "reason", "diverged_at", "config_hash", "controller", "saturation", "law_form",
    "units", "T", "Ts", "engine",
)  # fmt: skip
_DROP_FROM_METRICS = {"schema_version", "source", "complete", *_ID_COLUMNS}


def _cell(v: Any) -> Any:
    if v is None or isinstance(v, str | bool | int | float):
        return v
    return json.dumps(v, sort_keys=True, separators=(",", ":"))


def table_row(st: SweepTrial, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """One tidy row: identity, swept values, status, then every metric."""
    row: dict[str, Any] = {
        "trial_index": st.index,
        "trial": st.config.name,
        "variant": st.variant,
        "replicate": st.replicate,
        "seed": st.config.timing.seed,
    }
    for k, v in st.point.items():
        row[k] = _cell(v)
    for k, v in st.drawn.items():
        row[k] = _cell(v)
    for k, v in st.design.items():
        row[k] = v
    for k in _STATUS_COLUMNS:
        row[k] = metrics.get(k)
    row["config_hash"] = st.config_hash
    for k, v in metrics.items():
        # dotted keys are swept columns of an older spec, not metrics
        if k not in row and k not in _DROP_FROM_METRICS and "." not in k:
            row[k] = _cell(v)
    return row


def _metric_patterns() -> frozenset[str]:
    """The names of :func:`scararepro.core.metrics.compute`'s numbers, joints as ``#``
    (the built-in ones, and the registered metrics by name)."""
    import numpy as np

    from scararepro.core.metrics import METRICS, compute

    z = np.zeros((2, 2))
    try:
        names = set(compute(np.array([0.0, 1.0]), z, z))
    except Exception:  # a registered metric that cannot take two zero samples
        names = set()
    return frozenset(re.sub(r"\d+", "#", k) for k in names | set(METRICS))


def _is_metric(column: str) -> bool:
    """Whether ``column`` is one of :func:`scararepro.core.metrics.compute`'s numbers (any
    joint) or ``diverged_at``: a float column even when every row holds no value (null).

    >>> _is_metric("chatter_pct_u7"), _is_metric("diverged_at"), _is_metric("reason")
    (True, True, False)
    """
    return column == "diverged_at" or re.sub(r"\d+", "#", column) in _metric_patterns()


def build_table(sw: Sweep, rows: Mapping[int, Mapping[str, Any]]):
    """The tidy DataFrame of ``rows`` (by trial index), columns in a fixed order."""
    import pandas as pd

    ordered = [rows[i] for i in sorted(rows)]
    lead = [*_ID_COLUMNS, *sw.swept_keys, *sw.spec.drawn_keys, *_STATUS_COLUMNS]
    rest = sorted({k for r in ordered for k in r} - set(lead))
    metric_first = [c for c in ("IAE", "ITAE") if c in rest]
    cols = lead + metric_first + [c for c in rest if c not in metric_first]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in ordered], columns=cols)
    for c in df.columns:
        if df[c].dtype == object:
            vals = [v for v in df[c] if v is not None]
            if not vals and _is_metric(c):  # e.g. every chattering window empty: NaN, float
                df[c] = df[c].astype(float)
            elif vals and not all(isinstance(v, str) for v in vals):
                if all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
                    df[c] = df[c].astype(float)
                elif not all(isinstance(v, bool) for v in vals):
                    df[c] = df[c].map(lambda v: None if v is None else str(v))
    return df


# --------------------------------------------------------------------------- running
@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""

    out_dir: Path
    total: int
    ran: int
    skipped: int
    counts: dict[str, int]
    wall_s: float
    complete: bool
    dropped_stale: int = 0

    def as_json(self) -> dict[str, Any]:
        """The ``sweep --json`` document: where the table is, and what ran."""
        return {
            "sweep": self.out_dir.name,
            "results": str(self.out_dir),
            "table": str(self.out_dir / SWEEP_TABLE),
            "total": self.total,
            "ran": self.ran,
            "stored": self.skipped,
            "counts": dict(self.counts),
            "complete": self.complete,
            "wall_s": round(self.wall_s, 3),
            "dropped_stale": self.dropped_stale,
        }


def _stored_rows(table_path: Path) -> dict[str, dict]:
    """Stored rows by config hash (only those a rerun may skip)."""
    import pandas as pd

    from scararepro.results.storage import ResultsError

    if not table_path.is_file():
        return {}
    try:
        df = pd.read_parquet(table_path)
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise ResultsError(f"{table_path}: damaged Parquet ({type(exc).__name__})") from None
    if "config_hash" not in df.columns or "status" not in df.columns:
        raise ResultsError(f"{table_path}: missing column 'config_hash' or 'status'")
    out = {}
    for rec in df.to_dict(orient="records"):
        if rec["status"] in DONE_STATUSES:
            out[str(rec["config_hash"])] = {
                k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in rec.items()
            }
    return out


def _sweep_plan(
    sw: Sweep, sdir: Path, stored: Mapping[str, dict]
) -> tuple[dict[int, dict], list[SweepTrial], list[str]]:
    """``(reused rows by index, trials to run, notes)`` of a resumed sweep.

    A trial is reused when the table holds its config hash with status ok/diverged and,
    with ``store_series``, its folder is whole and of that config; a folder that is not is
    rerun with a note. A stored trial of the same name but another config (in the table,
    or a whole folder the table does not list) raises
    :class:`scararepro.results.storage.StoredConfigDiffers` before anything is written.
    """
    from scararepro.results.runner import differs_message, read_old_manifest, trial_dirname
    from scararepro.results.storage import NO_SERIES_HASH, StoredConfigDiffers, inspect_trial

    by_name = {str(r.get("trial")): r for r in stored.values()}
    rows: dict[int, dict] = {}
    todo: list[SweepTrial] = []
    notes: list[str] = []
    differ: list[tuple[SweepTrial, str | None]] = []
    for st in sw.trials:
        old = stored.get(st.config_hash)
        named = by_name.get(st.config.name)
        if old is None and named is not None:
            differ.append((st, str(named.get("config_hash"))))
            continue
        if sw.spec.store_series:
            f = inspect_trial(sdir / trial_dirname(st.config.name))
            if old is None:
                if f.exists and f.config_hash != st.config_hash and f.problem in (
                    None, NO_SERIES_HASH,
                ):  # fmt: skip
                    differ.append((st, f.config_hash))
                    continue
            elif not f.whole or f.config_hash != st.config_hash:
                if not f.exists:
                    why = "trial folder missing"
                else:
                    why = f.problem or f"its folder holds config {f.config_hash}"
                notes.append(f"{st.config.name}: stored trial not reused: {why}; rerun")
                old = None
        if old is not None:
            rows[st.index] = table_row(st, old)
        else:
            todo.append(st)
    if differ:
        st, h = differ[0]
        msg = differs_message(sdir, st.config, h, read_old_manifest(sdir), len(differ) - 1)
        raise StoredConfigDiffers(msg)
    return rows, todo, notes


def run_sweep(
    sw: Sweep,
    out_dir: Path,
    *,
    executor=None,
    resume: bool = True,
    engine: str = "auto",
    on_result: Callable[[SweepTrial, dict, bool], None] | None = None,
    on_plan: Callable[[int, int], None] | None = None,
    on_note: Callable[[str], None] | None = None,
) -> SweepSummary:
    """Run ``sw`` under ``out_dir/<name>/``; store the table and the manifest.

    Parameters
    ----------
    executor : a :class:`scararepro.sweeps.executors.Executor` (default: local processes).
    resume : skip trials stored whole with status ok/diverged and the same config hash
        (see :func:`_sweep_plan`; a stored trial of another config raises
        :class:`scararepro.results.storage.StoredConfigDiffers`). ``False`` (``--fresh``) reruns
        and replaces every trial.
    engine : ``auto`` (compiled loop where supported), ``reference`` (sim.py) or ``numba``.
    on_result : called as ``on_result(trial, row, skipped)`` after each trial.
    on_plan : called once as ``on_plan(total, to_run)`` before running.
    on_note : called with one line for each stored trial that is rerun, and why.

    The folder is locked while the sweep runs (another writer raises
    :class:`scararepro.results.storage.ResultsBusy`) and what a killed run left is cleaned
    first. With ``store_series`` each trial folder is written as one unit. On
    KeyboardInterrupt the executor is stopped, finished trials are written (``complete:
    false`` in the manifest) and the interrupt is re-raised.
    """
    from scararepro.results.storage import clean_stale, results_lock

    sdir = Path(out_dir) / sw.name
    with results_lock(sdir):
        clean_stale(sdir)
        return _run_sweep_locked(sw, sdir, executor, resume, engine, on_result, on_plan, on_note)


def _run_sweep_locked(
    sw: Sweep,
    sdir: Path,
    executor: Any,
    resume: bool,
    engine: str,
    on_result: Callable[[SweepTrial, dict, bool], None] | None,
    on_plan: Callable[[int, int], None] | None,
    on_note: Callable[[str], None] | None,
) -> SweepSummary:
    """The body of :func:`run_sweep`, run holding the folder's lock."""
    from scararepro.results import records
    from scararepro.results.runner import TrialOutcome, manifest, trial_dirname
    from scararepro.results.storage import MANIFEST, METRICS, write_json, write_parquet, write_trial
    from scararepro.sweeps.executors import LocalExecutor

    table_path = sdir / SWEEP_TABLE
    t0 = time.perf_counter()
    stored = _stored_rows(table_path) if resume else {}
    current = {t.config_hash for t in sw.trials}
    dropped = sum(1 for h in stored if h not in current)

    rows, todo, notes = _sweep_plan(sw, sdir, stored)
    skipped = len(rows)
    for note in notes:
        if on_note:
            on_note(note)
    if on_plan:
        on_plan(len(sw.trials), len(todo))
    for st in sw.trials:
        if st.index in rows and on_result:
            on_result(st, rows[st.index], True)

    # the runner's manifest (resolved configs, versions, git commit) is built once; each
    # checkpoint only updates the trial list, counts and wall time
    base_man = manifest(sw.experiment(), [], 0.0, False)
    last_save = [time.perf_counter(), 0.0]  # when the last checkpoint ended, and its cost

    def checkpoint(complete: bool) -> None:
        started = time.perf_counter()
        write_parquet(table_path, build_table(sw, rows))
        # the manifest lists the trials stored in the runner's layout (store_series), so
        # a reader of experiments sees only folders that exist; the table has them all
        outcomes = []
        for i in sorted(rows):
            st, r = sw.trials[i], rows[i]
            d = trial_dirname(st.config.name)
            if not (sw.spec.store_series and (sdir / d / METRICS).is_file()):
                continue
            m = {"config_hash": r["config_hash"], "seed": r["seed"], "status": r["status"],
                 "source": "sim"}  # fmt: skip
            outcomes.append(TrialOutcome(st.config.name, d, m, False))
        trials = manifest(
            Experiment(name=sw.name, description="", source_path="", trials=(), raw={}),
            outcomes, 0.0, complete,
        )["trials"]  # fmt: skip
        man = {
            **base_man, "trials": trials, "complete": complete,
            "wall_time_s": round(time.perf_counter() - t0, 3),
        }  # fmt: skip
        counts: dict[str, int] = {}
        for r in rows.values():
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        man.update(
            kind="sweep",
            table=SWEEP_TABLE,
            sweep={
                "spec": sw.spec.model_dump(mode="json"),
                "swept_keys": list(sw.swept_keys),
                "variants": sorted({t.variant for t in sw.trials}),
                "n_trials": len(sw.trials),
                "counts": counts,
                "dropped_stale": dropped,
            },
        )
        write_json(sdir / MANIFEST, man)
        last_save[0] = time.perf_counter()
        last_save[1] = last_save[0] - started

    ex = executor if executor is not None else LocalExecutor()
    by_hash = {st.config_hash: st for st in todo}
    by_name = {st.config.name: st for st in todo}

    def by_hash_cfg(c: dict) -> TrialConfig:
        return by_name[c["name"]].config

    tasks = [
        TrialTask([st.config.model_dump(mode="json")], sw.spec.store_series, engine) for st in todo
    ]
    complete = False
    since = 0
    try:
        if tasks:
            for done in ex.run(run_task, tasks):
                if done.error is not None:
                    items = [
                        TrialResult(records.error_record(by_hash_cfg(c), done.error))
                        for c in done.task.configs
                    ]
                else:
                    items = done.value
                for item in items:
                    st = by_hash[item.metrics["config_hash"]]
                    if item.series is not None:
                        write_trial(sdir / trial_dirname(st.config.name), item.series, item.metrics)
                    rows[st.index] = table_row(st, item.metrics)
                    since += 1
                    if on_result:
                        on_result(st, rows[st.index], False)
                wait = max(CHECKPOINT_MIN_S, last_save[1] / CHECKPOINT_SHARE)
                if since >= sw.spec.save_every and time.perf_counter() - last_save[0] >= wait:
                    checkpoint(False)
                    since = 0
        complete = len(rows) == len(sw.trials)
    except BaseException:
        ex.close(cancel=True)
        checkpoint(False)
        raise
    ex.close(cancel=False)
    checkpoint(complete)
    counts: dict[str, int] = {}
    for r in rows.values():
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return SweepSummary(
        sdir, len(sw.trials), len(rows) - skipped, skipped, counts,
        time.perf_counter() - t0, complete, dropped,
    )  # fmt: skip


def iter_table(sw: Sweep, out_dir: Path) -> Iterator[dict]:
    """Rows of a stored sweep table as dicts (helper for tests and notebooks)."""
    import pandas as pd

    yield from pd.read_parquet(Path(out_dir) / sw.name / SWEEP_TABLE).to_dict(orient="records")
