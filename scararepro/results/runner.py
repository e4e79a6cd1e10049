"""Expand an experiment into trials, run them, and store results with their provenance.

This is the I/O layer above the pure core. It writes the layout of
:mod:`scararepro.results.storage`, holding the folder's lock. A stored trial that is whole and has
the config hash asked for is skipped, so an interrupted run resumes where it stopped; a
damaged one is rerun (with a note); one of another config is never replaced silently:
:func:`check_stored` raises :class:`scararepro.results.storage.StoredConfigDiffers` first.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scararepro import plugins
from scararepro.config import Experiment, TrialConfig
from scararepro.core import loop
from scararepro.results import records
from scararepro.results.provenance import build_info, package_versions, workdir_repository
from scararepro.results.storage import (
    MANIFEST,
    NO_SERIES_HASH,
    RESULTS_SCHEMA,
    ResultsError,
    StoredConfigDiffers,
    clean_stale,
    inspect_trial,
    read_json,
    results_lock,
    write_json,
    write_trial,
)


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


@dataclass
class TrialOutcome:
    """One trial of a run: its metrics, whether it was stored already, and a note.

    ``note`` says why a stored trial was not reused (damaged, mixed, older format).
    """

    name: str
    dirname: str
    metrics: dict
    skipped: bool
    seconds: dict = field(default_factory=dict)
    note: str | None = None


def run_log_trial(cfg, trial_dir: Path, data=None) -> TrialOutcome:
    """Ingest one logged trial (``source: log``) into the same layout as a simulated one.

    ``data`` is the already validated :class:`scararepro.results.logs.LogData`, else the log is
    read (and fully validated) here before anything is written.
    """
    from scararepro.results import logs

    t0 = time.perf_counter()
    if data is None:
        data = logs.read_trial_log(cfg)
    series = logs.to_series(data, cfg.controller.gains.alpha_pair, cfg.plant.link_lengths)
    m = records.log_record(cfg, data, data.metrics or logs.trial_metrics(cfg, data))
    t1 = time.perf_counter()
    m = write_trial(trial_dir, series, m)
    t2 = time.perf_counter()
    return TrialOutcome(cfg.name, trial_dir.name, m, False, {"simulate": t1 - t0, "write": t2 - t1})


def run_trial(
    cfg: TrialConfig, trial_dir: Path, progress=None, engine: str = "auto"
) -> TrialOutcome:
    """Simulate one trial and store its series and metrics as one unit (:func:`write_trial`).

    ``engine``: ``auto`` (the compiled :mod:`scararepro.core.engine` when it supports ``cfg``,
    else the reference), ``reference`` (:func:`scararepro.core.sim.simulate`) or ``numba``.
    ``metrics.json`` records the one used as ``engine``; ``seconds["compile"]`` is the
    one-off compile / cache-load time of the compiled loop (0 after the first trial).
    """
    if cfg.source == "log":  # a LogTrialConfig (issue 4)
        return run_log_trial(cfg, trial_dir)
    t0 = time.perf_counter()
    compile_s = loop.compile_seconds(cfg, engine)
    res, used = loop.run(cfg, engine=engine, progress=progress)
    t1 = time.perf_counter()
    m = write_trial(trial_dir, res.to_pandas(), records.sim_record(cfg, res, used))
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
        "tag": exp.tag,
        "description": exp.description,
        "config_file": str(src),
        "config_file_sha256": file_sha,
        "config_hash": hashlib.sha256(repr(resolved).encode()).hexdigest()[:16],
        "resolved_config": resolved,
        "overrides": list(exp.overrides),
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
        "plugins": [p.record() for p in plugins.loaded()],
        "scararepro": build_info(),
        "workdir_repository": workdir_repository(),
        "wall_time_s": round(wall, 3),
    }


TrialRunner = Callable[[TrialConfig, Path], TrialOutcome]


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as ``{dotted path: leaf value}`` (lists are leaves).

    >>> flatten({"timing": {"T": 50.0, "Ts": 0.001}, "name": "a"})
    {'timing.T': 50.0, 'timing.Ts': 0.001, 'name': 'a'}
    """
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        out.update(flatten(v, key) if isinstance(v, dict) and v else {key: v})
    return out


def config_diff(old: dict, new: dict, limit: int = 4) -> str:
    """The keys whose values differ, as ``key old -> new`` (at most ``limit``, then a count).

    >>> config_diff({"timing": {"T": 50.0}, "a": 1}, {"timing": {"T": 5.0}, "a": 1})
    'timing.T 50 -> 5'
    """

    def fmt(v: Any) -> str:
        if v is _ABSENT:
            return "absent"
        if isinstance(v, float):
            return f"{v:g}"
        return json.dumps(v) if not isinstance(v, str) else v

    a, b = flatten(old), flatten(new)
    keys = [
        k for k in (*a, *(k for k in b if k not in a)) if a.get(k, _ABSENT) != b.get(k, _ABSENT)
    ]
    parts = [f"{k} {fmt(a.get(k, _ABSENT))} -> {fmt(b.get(k, _ABSENT))}" for k in keys[:limit]]
    if len(keys) > limit:
        parts.append(f"and {len(keys) - limit} more")
    return ", ".join(parts)


_ABSENT = object()


def _old_config(old_manifest: dict | None, name: str, stored_hash: str | None) -> dict | None:
    """The stored resolved config of trial ``name`` if the manifest's entry is that trial's."""
    if not old_manifest:
        return None
    cfg = next(
        (c for c in old_manifest.get("resolved_config") or []
         if isinstance(c, dict) and c.get("name") == name),
        None,
    )  # fmt: skip
    if cfg is None:
        return None
    blob = json.dumps(cfg, sort_keys=True).encode()
    listed = {t.get("name"): t.get("config_hash") for t in old_manifest.get("trials") or []
              if isinstance(t, dict)}  # fmt: skip
    if stored_hash in (hashlib.sha256(blob).hexdigest()[:16], listed.get(name)):
        return cfg
    return None


def read_old_manifest(folder: Path) -> dict | None:
    """A folder's ``manifest.json`` if readable (for :func:`differs_message`), else None."""
    try:
        return read_json(Path(folder) / MANIFEST)
    except ResultsError:
        return None


def differs_message(
    folder: Path, cfg: Any, stored_hash: str | None, old_manifest: dict | None, more: int = 0
) -> str:
    """One line: which stored trial has another config than ``cfg``, and which keys differ."""
    old = _old_config(old_manifest, cfg.name, stored_hash)
    diff = config_diff(old, cfg.model_dump(mode="json")) if old is not None else ""
    if not diff:
        diff = f"config_hash {stored_hash} -> {cfg.config_hash()}"
    also = f" (and {more} more trial{'s' if more > 1 else ''})" if more else ""
    return (
        f"{Path(folder) / cfg.name}: stored trial has a different config ({diff}){also}; "
        "use --fresh to replace it, or another --out"
    )


@dataclass(frozen=True)
class Resume:
    """What a stored trial means for a run: ``metrics`` to reuse (None: run it), a note."""

    metrics: dict | None = None
    note: str | None = None


def check_stored(exp_dir: Path, trials) -> dict[str, Resume]:
    """Decide, before anything is written, what a resumed run does with each trial.

    A whole trial with the same config hash is reused; an absent one is run; a damaged
    or mixed one (series not the one its metrics were written with, a file missing, an
    older format without the series hash) is rerun, with a note saying why. A stored
    trial of another config raises :class:`scararepro.results.storage.StoredConfigDiffers`, whose
    message names the first such trial and the keys that differ (old -> new).
    """
    exp_dir = Path(exp_dir)
    out: dict[str, Resume] = {}
    differ = []
    for cfg in trials:
        st = inspect_trial(exp_dir / trial_dirname(cfg.name))
        if not st.exists:
            out[cfg.name] = Resume()
        elif st.config_hash != cfg.config_hash() and st.problem in (None, NO_SERIES_HASH):
            differ.append((cfg, st.config_hash))
        elif st.whole:
            out[cfg.name] = Resume(st.metrics)
        else:
            out[cfg.name] = Resume(None, f"stored trial not reused: {st.problem}; rerun")
    if differ:
        cfg, h = differ[0]
        raise StoredConfigDiffers(
            differs_message(exp_dir, cfg, h, read_old_manifest(exp_dir), len(differ) - 1)
        )
    return out


def _prepare_logs(trials, plan: dict[str, Resume], given: Mapping[str, Any]) -> dict:
    """Read every logged trial that will run (unless ``given`` holds it, read already);
    raises scararepro.results.logs.LogError on a bad one."""
    todo = [
        c for c in trials
        if c.source == "log" and (c.name not in plan or plan[c.name].metrics is None)
    ]  # fmt: skip
    if not todo:
        return {}
    from scararepro.results import logs

    return {c.name: given.get(c.name) or logs.read_trial_log(c) for c in todo}


def run_experiment(
    exp: Experiment,
    out_dir: Path,
    *,
    resume: bool = True,
    on_start: Callable[[int, Any], None] | None = None,  # TrialConfig | LogTrialConfig
    on_done: Callable[[TrialOutcome], None] | None = None,
    progress=None,
    engine: str = "auto",
    only: Sequence[str] | None = None,
    logs: Mapping[str, Any] | None = None,
) -> list[TrialOutcome]:
    """Run every trial of ``exp`` under ``out_dir/<experiment>/`` and write the manifest.

    The folder is ``exp.folder``: ``<experiment>@<tag>`` for a run named by ``run --tag``.

    ``engine`` chooses the simulation loop of each trial, see :func:`run_trial`. ``only``
    names the trials to run (``run --trial`` / ``-k``); the others are left as they are on
    disk, and the manifest still lists those stored whole with their config (the returned
    outcomes are those of ``only``). ``logs`` holds logged trials already read and
    validated (:func:`scararepro.results.logs.read_trial_log`), by name, so each log is read once.

    The folder is locked for the whole run (:func:`scararepro.results.storage.results_lock`;
    another writer raises :class:`scararepro.results.storage.ResultsBusy`) and what a killed run
    left is cleaned first. With ``resume``, stored trials are checked by
    :func:`check_stored` before anything is written: whole trials of the same config are
    skipped, damaged ones rerun (``TrialOutcome.note`` says why), and a trial of another
    config raises :class:`scararepro.results.storage.StoredConfigDiffers`. ``resume=False``
    (``--fresh``) reruns and replaces every trial. On KeyboardInterrupt the manifest is
    written (``complete: false``) and the interrupt re-raised; finished trials stay on disk.
    """
    exp_dir = Path(out_dir) / exp.folder
    chosen = [c for c in exp.trials if only is None or c.name in only]
    with results_lock(exp_dir):
        clean_stale(exp_dir)
        plan = check_stored(exp_dir, chosen) if resume else {}
        # logged trials are read and validated in full before anything is written (issue 4)
        log_data = _prepare_logs(chosen, plan, logs or {})
        kept = _stored_elsewhere(exp_dir, [c for c in exp.trials if c not in chosen])
        t0 = time.perf_counter()
        outcomes: list[TrialOutcome] = []
        complete = False
        try:
            for i, cfg in enumerate(chosen):
                tdir = exp_dir / trial_dirname(cfg.name)
                if on_start:
                    on_start(i, cfg)
                stored = plan.get(cfg.name, Resume())
                if stored.metrics is not None:
                    o = TrialOutcome(cfg.name, tdir.name, stored.metrics, True)
                elif cfg.source == "log":
                    o = run_log_trial(cfg, tdir, log_data.pop(cfg.name, None))
                else:
                    o = run_trial(cfg, tdir, progress=progress, engine=engine)
                o.note = stored.note
                outcomes.append(o)
                if on_done:
                    on_done(o)
            complete = True
        finally:
            wall = time.perf_counter() - t0
            listed = {o.name: o for o in (*kept, *outcomes)}
            ordered = [listed[c.name] for c in exp.trials if c.name in listed]
            whole = complete and len(ordered) == len(exp.trials)
            write_json(exp_dir / MANIFEST, manifest(exp, ordered, wall, whole))
    return outcomes


def _stored_elsewhere(exp_dir: Path, trials) -> list[TrialOutcome]:
    """Trials not chosen for this run that are stored whole with the config asked for."""
    out = []
    for cfg in trials:
        tdir = exp_dir / trial_dirname(cfg.name)
        st = inspect_trial(tdir)
        if st.whole and st.config_hash == cfg.config_hash():
            assert st.metrics is not None
            out.append(TrialOutcome(cfg.name, tdir.name, st.metrics, True))
    return out


def planned_action(exp: Experiment, cfg, out_dir: Path, *, fresh: bool = False) -> str:
    """What :func:`run_experiment` would do with trial ``cfg`` of ``exp`` (``run --dry-run``).

    The same decision as :func:`check_stored`, for one trial, without raising.
    """
    exp_dir = Path(out_dir) / exp.folder
    st = inspect_trial(exp_dir / trial_dirname(cfg.name))
    if not st.exists:
        return "run"
    if fresh:
        return "run (--fresh: replaces the stored trial)"
    if st.config_hash != cfg.config_hash() and st.problem in (None, NO_SERIES_HASH):
        return "refused: " + differs_message(
            exp_dir, cfg, st.config_hash, read_old_manifest(exp_dir)
        )
    if st.whole:
        return "skip (stored)"
    return f"run (stored trial not reused: {st.problem})"
