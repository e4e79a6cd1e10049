"""Terminal output of ``scararepro run`` and ``scararepro sweep``: progress, then a summary.

On a terminal the summary is a rich table; in a pipe (stdout not a terminal) it is plain
text, one line a trial, never cut; ``--json`` prints a JSON document instead. Progress goes
to stderr, results to stdout.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from rich.console import Console
from rich.table import Table

from scararepro.config import Experiment, TrialConfig
from scararepro.results.runner import TrialOutcome, run_experiment
from scararepro.sweeps.executors import ClusterLost
from scararepro.sweeps.run import DONE_STATUSES, SWEEP_TABLE, SweepSummary, run_sweep
from scararepro.sweeps.spec import Sweep, SweepTrial, replicates_are_identical

#: exit code of a sweep whose Dask cluster failed (docs/cli.md); what finished is kept
EXIT_CLUSTER = 3
#: Seconds between two plain progress lines when stderr is not a terminal.
PLAIN_PROGRESS_S = 10.0
RESUME_HINT = "run the same command again to resume"

_COLUMNS = ("trial", "status", "IAE", "ITAE", "max|e1|", "max|e2|", "chatter u1", "")


def clock(seconds: float) -> str:
    """``h:mm:ss`` of a duration (``--:--`` when not finite).

    >>> clock(3725.4), clock(59.6), clock(float("inf"))
    ('1:02:05', '0:01:00', '--:--')
    """
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    m, sec = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}"


def _status(m: dict) -> str:
    return m["status"] if m["status"] == "ok" else f"diverged at {m.get('diverged_at')} s"


def _num(x: Any, digits: int, unit: str) -> str:
    """A figure with its unit; ``n/a`` when absent or not finite (an empty chatter window).

    >>> _num(2.8647, 3, "deg"), _num(None, 3, "%"), _num(float("nan"), 3, "%")
    ('2.86 deg', 'n/a', 'n/a')
    """
    if not isinstance(x, int | float) or not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g} {unit}"


def _cells(o: TrialOutcome) -> list[str]:
    m = o.metrics
    u = m.get("units", "")
    return [
        o.name, _status(m), _num(m["IAE"], 4, f"{u}·s"), _num(m["ITAE"], 4, f"{u}·s²"),
        _num(m.get("max_abs_e1"), 3, u), _num(m.get("max_abs_e2"), 3, u),
        _num(m.get("chatter_pct_u1"), 3, "%"), "(stored)" if o.skipped else "",
    ]  # fmt: skip


def summary_table(title: str, outcomes: list[TrialOutcome]) -> Table:
    """The rich table of a run's trials (one row a trial)."""
    table = Table(title=title)
    for col in _COLUMNS:
        table.add_column(col, justify="left" if col in ("trial", "status", "") else "right")
    for o in outcomes:
        table.add_row(*_cells(o))
    return table


def _all_joints(m: dict) -> str:
    """``, max|e| over n joints X`` for an arm of more than 2 joints (its e1, e2 are not all)."""
    errs = [m.get(f"max_abs_e{i}") for i in range(1, 100) if f"max_abs_e{i}" in m]
    vals = [x for x in errs if isinstance(x, int | float)]
    if len(errs) <= 2 or not vals:
        return ""
    return f", max|e| over {len(errs)} joints {_num(max(vals), 3, m.get('units', ''))}"


def summary_lines(title: str, outcomes: list[TrialOutcome]) -> list[str]:
    """Plain-text summary: a title line, then ``name: key value, ...`` per trial, uncut."""
    out = [title]
    for o in outcomes:
        c = _cells(o)
        extra = f" {c[7]}" if c[7] else ""
        out.append(
            f"{c[0]}: {c[1]}, IAE {c[2]}, ITAE {c[3]}, max|e1| {c[4]}, max|e2| {c[5]}"
            f"{_all_joints(o.metrics)}, chatter u1 {c[6]}{extra}"
        )
    return out


def summary_json(exp: Experiment, out: Path, outcomes: list[TrialOutcome]) -> dict[str, Any]:
    """The ``--json`` document of a run."""
    exp_dir = Path(out) / exp.folder
    return {
        "experiment": exp.name,
        "tag": exp.tag,
        "results": str(exp_dir),
        "trials": [
            {
                "name": o.name,
                "dir": str(exp_dir / o.dirname),
                "status": o.metrics.get("status"),
                "stored": o.skipped,
                "IAE": o.metrics.get("IAE"),
                "ITAE": o.metrics.get("ITAE"),
                "units": o.metrics.get("units"),
                "diverged_at": o.metrics.get("diverged_at"),
                "engine": o.metrics.get("engine"),
                "plant_engine": o.metrics.get("plant_engine"),
            }
            for o in outcomes
        ],
    }


def _engines(m: dict) -> str:
    """``-v``'s words on what computed a trial: the loop and the plant's engine.

    >>> _engines({"engine": "numba", "plant_engine": "mujoco"})
    'engine numba, plant mujoco'
    >>> _engines({"source": "log"})
    'engine log'
    """
    plant = m.get("plant_engine")
    return f"engine {m.get('engine', 'log')}" + (
        f", plant {plant}" if isinstance(plant, str) else ""
    )


def _describe(cfg: Any) -> str:
    if getattr(cfg, "source", "sim") == "log":
        return f"logged trial from {getattr(cfg, 'path', '?')}"
    return (
        f"{cfg.controller.kind} + {cfg.saturation.kind}, "
        f"T={cfg.timing.T:g} s, Ts={cfg.timing.Ts:g} s"
    )


def run_with_console(
    exp: Experiment, out: Path, *, resume: bool, profile: bool, t_import: float,
    engine: str = "auto", only: list[str] | None = None, as_json: bool = False,
    quiet: bool = False, verbose: bool = False, logs: dict | None = None,
    on_trial: Callable[[TrialOutcome], None] | None = None,
) -> int:  # fmt: skip
    """Run ``exp`` with progress on stderr and a summary on stdout; return the exit code.

    ``logs``: logged trials already read and validated, by name (see
    :func:`scararepro.results.runner.run_experiment`). ``on_trial(outcome)`` is called after
    each trial (``scararepro reproduce``'s overall progress and ``--json``).
    """
    console = Console(stderr=True, soft_wrap=True)  # a message is one line, never wrapped
    n = len(exp.trials) if only is None else len(only)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not quiet:
            console.print(msg, markup=False, highlight=False)

    def on_start(i: int, cfg: TrialConfig) -> None:
        say(f"[{i + 1}/{n}] {exp.folder}/{cfg.name}: {_describe(cfg)}")

    def on_done(o: TrialOutcome) -> None:
        if verbose:
            secs = ", ".join(f"{k} {v:.2f} s" for k, v in o.seconds.items())
            how = "stored" if o.skipped else _engines(o.metrics)
            say(f"    {o.name}: {how}" + (f"; {secs}" if secs else ""))
        if o.note:
            console.print(f"note: {exp.folder}/{o.name}: {o.note}", markup=False, highlight=False)
        if on_trial is not None:
            on_trial(o)

    try:
        outcomes = run_experiment(
            exp, out, resume=resume, on_start=on_start, on_done=on_done, engine=engine,
            only=only, logs=logs,
        )  # fmt: skip
    except KeyboardInterrupt:
        console.print("interrupted: finished trials are kept; run again to resume")
        return 130
    title = f"{exp.folder} -> {Path(out) / exp.folder}"
    if as_json:
        print(json.dumps(summary_json(exp, out, outcomes), indent=2, allow_nan=False))
    elif not quiet and sys.stdout.isatty():
        Console().print(summary_table(title, outcomes))
    elif not quiet:
        print("\n".join(summary_lines(title, outcomes)))
    diverged = [o.name for o in outcomes if o.metrics["status"] != "ok"]
    if diverged:
        console.print(f"diverged: {', '.join(diverged)}", markup=False)
    if profile:
        sim = sum(o.seconds.get("simulate", 0.0) for o in outcomes)
        wr = sum(o.seconds.get("write", 0.0) for o in outcomes)
        comp = sum(o.seconds.get("compile", 0.0) for o in outcomes)
        total = time.perf_counter() - t0
        console.print(
            f"profile: import {t_import:.2f} s, compile {comp:.2f} s, simulate {sim:.2f} s, "
            f"write {wr:.2f} s, other {max(total - comp - sim - wr, 0):.2f} s",
            markup=False,
        )
    return 0


def dry_run_plan(
    exp: Experiment, out: Path, *, only: list[str] | None = None, fresh: bool = False
) -> list[dict[str, Any]]:
    """What ``run`` would do with each trial, without running or writing anything.

    Each item: ``name``, ``action`` (``run`` or ``skip (stored)``), ``config`` (resolved).
    """
    from scararepro.results.runner import planned_action

    return [
        {
            "name": cfg.name,
            "action": planned_action(exp, cfg, Path(out), fresh=fresh),
            "config": cfg.model_dump(mode="json"),
        }
        for cfg in exp.trials
        if only is None or cfg.name in only
    ]


def print_dry_run(
    exp: Experiment, out: Path, *, only: list[str] | None = None, fresh: bool = False,
    as_json: bool = False,
) -> None:  # fmt: skip
    """Print :func:`dry_run_plan` as YAML documents (or one JSON document) on stdout."""
    plan = dry_run_plan(exp, out, only=only, fresh=fresh)
    if as_json:
        print(json.dumps({"experiment": exp.name, "trials": plan}, indent=2))
        return
    for item in plan:
        print(f"# {exp.folder}/{item['name']}: {item['action']}")
        print(yaml.safe_dump(item["config"], sort_keys=False).rstrip())
        print("---")


# --------------------------------------------------------------------------- sweeps
def run_with_progress(
    sw: Sweep,
    out_dir: Path,
    *,
    executor=None,
    resume: bool = True,
    engine: str = "auto",
    show: bool = True,
    quiet: bool = False,
    verbose: bool = False,
    on_trial: Callable[[SweepTrial, dict, bool], None] | None = None,
) -> tuple[SweepSummary | None, int]:
    """Run ``sw`` with a rich progress bar on stderr and a summary on stdout.

    ``quiet`` prints only warnings and errors (no table, no summary line); ``verbose`` adds
    one line per finished trial. In a pipe, the summary table is plain text. When stderr is
    not a terminal (a log file, CI) the bar is replaced by a plain line every
    :data:`PLAIN_PROGRESS_S` seconds and at the end, never cut to a width. ``on_trial(trial,
    row, skipped)`` is called after each trial (``scararepro reproduce``'s overall progress).

    Returns ``(summary, exit code)``: 0 if every trial is ok or diverged, 1 if some trial
    raised (status ``error``; it is retried on rerun), 130 on Ctrl-C and
    :data:`EXIT_CLUSTER` when the Dask cluster failed (both with summary ``None``; one line
    on stderr says how many trials are stored).
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    err = Console(stderr=True, soft_wrap=True)
    if replicates_are_identical(sw):
        err.print(
            f"warning: {sw.name}: the {sw.spec.replicates} replicates differ only in seeds "
            "that nothing uses (no plant.noise, no MLP seed key): they will be identical",
            markup=False, highlight=False,
        )  # fmt: skip
    plain = show and not err.is_terminal  # a pipe or a file: plain lines, not a bar
    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TaskProgressColumn(), TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
        TextColumn("ETA"), TimeRemainingColumn(),
        TextColumn("diverged {task.fields[diverged]}  error {task.fields[errors]}"),
        console=err, disable=not show or plain, transient=False,
    )  # fmt: skip
    state = {"diverged": 0, "errors": 0, "ran": 0, "done": 0, "t0": time.perf_counter(),
             "n": 0, "shown": time.perf_counter(), "shown_n": -1}  # fmt: skip

    def plain_line() -> None:
        dt = time.perf_counter() - state["t0"]
        left = len(sw.trials) - state["n"]
        eta = f", about {clock(left * dt / state['ran'])} left" if state["ran"] else ""
        print(
            f"{sw.name}: {state['n']}/{len(sw.trials)} trials "
            f"({100 * state['n'] / max(1, len(sw.trials)):.0f} %), {clock(dt)} elapsed{eta}; "
            f"diverged {state['diverged']}, error {state['errors']}",
            file=sys.stderr, flush=True,
        )  # fmt: skip
        state["shown"] = time.perf_counter()
        state["shown_n"] = state["n"]

    task = progress.add_task(sw.name, total=len(sw.trials), rate="", diverged=0, errors=0)

    notes: list[str] = []

    def on_plan(total: int, to_run: int) -> None:
        for note in notes[:5]:
            err.print(f"note: {note}", markup=False, highlight=False)
        if len(notes) > 5:
            err.print(f"note: and {len(notes) - 5} more stored trials are rerun", markup=False)
        if total > to_run and not quiet:
            err.print(f"{sw.name}: {total - to_run} of {total} trials already stored (skipped)")
        progress.start()

    def on_result(st: SweepTrial, row: dict, skipped: bool) -> None:
        s = row.get("status")
        if verbose and not skipped:
            err.print(
                f"{st.config.name}: {s}, IAE {row.get('IAE')}, {_engines(row)}",
                markup=False, highlight=False,
            )  # fmt: skip
        state["diverged"] += s == "diverged"
        state["errors"] += s == "error"
        state["done"] += s in DONE_STATUSES  # stored, and skipped by a rerun
        if not skipped:
            state["ran"] += 1
        dt = time.perf_counter() - state["t0"]
        rate = f"{state['ran'] / dt:.2f} trials/s" if state["ran"] and dt > 0 else ""
        progress.update(
            task, advance=1, rate=rate, diverged=state["diverged"], errors=state["errors"]
        )
        state["n"] += 1
        if plain and time.perf_counter() - state["shown"] >= PLAIN_PROGRESS_S:
            plain_line()
        if on_trial is not None:
            on_trial(st, row, skipped)

    try:
        try:  # the bar starts once the plan is made (a refused sweep prints only its error)
            summary = run_sweep(
                sw, out_dir, executor=executor, resume=resume, engine=engine,
                on_result=on_result, on_plan=on_plan, on_note=notes.append,
            )  # fmt: skip
        finally:
            progress.stop()
            if plain and state["n"] and state["shown_n"] != state["n"]:
                plain_line()  # the last state, unless just printed
    except KeyboardInterrupt:
        err.print("interrupted: finished trials are kept in sweep.parquet; run again to resume")
        return None, 130
    except ClusterLost as exc:  # the finished trials were written before this arrives
        err.print(
            f"error: {exc}; {state['done']} of {len(sw.trials)} trials are stored; {RESUME_HINT}",
            markup=False, highlight=False, soft_wrap=True,
        )  # fmt: skip
        return None, EXIT_CLUSTER
    c = summary.counts
    if quiet:
        return summary, 1 if c.get("error", 0) else 0
    title, table, rule = sweep_summary_table(sw, summary.out_dir / SWEEP_TABLE)
    if sys.stdout.isatty():
        out = Console()
    else:  # a pipe: plain lines, never cut
        table.box = None
        out = Console(width=10_000, no_color=True)
    out.print(title, markup=False, highlight=False)
    out.print(table)
    out.print(rule, markup=False, highlight=False)
    err.print(
        f"{sw.name}: {summary.total} trials ({summary.ran} run, {summary.skipped} stored): "
        f"ok {c.get('ok', 0)}, diverged {c.get('diverged', 0)}, error {c.get('error', 0)}; "
        f"{summary.wall_s:.1f} s -> {summary.out_dir / SWEEP_TABLE}",
        markup=False, highlight=False,
    )  # fmt: skip
    if summary.dropped_stale:
        err.print(
            f"note: {summary.dropped_stale} stored trials are not in this spec and were dropped"
        )
    return summary, 1 if c.get("error", 0) else 0


def sweep_summary_table(sw: Sweep, table_path: Path):
    """``(title, table, rule)``: a rich table per variant and every grid / zip value, with
    counts (lost tracking among them) and the mean IAE of the kept trials with its bootstrap
    interval and the median (scararepro.sweeps.summaries: the same rows as the report); the
    title says what each row is over, the rule line how trials were excluded."""
    import pandas as pd
    from rich.table import Table

    from scararepro.sweeps import summaries as sm

    df = pd.read_parquet(table_path)
    keys = sm.group_keys(sw.spec, df)
    units = df["units"].dropna().iloc[0] if df["units"].notna().any() else ""
    title = (
        f"{sw.name}: IAE [{units}·s] of the {sm.KEPT}, mean [{sm.INTERVAL}] and median; "
        f"per {' / '.join(keys)}, {sm.pooled_over(sw.spec, df)}"
    )
    table = Table()
    for k in (*keys, "n", "kept", "lost", "diverged", "error", "IAE mean", "IAE median"):
        table.add_column(k, justify="left" if k in keys else "right")
    for r in sm.summary_rows(df, sw.spec, keys=keys):
        table.add_row(
            *(str(v) for v in r.group), str(r.trials), str(r.kept), str(r.lost),
            str(r.diverged), str(r.errors), sm.mean_text(r.mean), sm.fmt(r.median),
        )  # fmt: skip
    return title, table, sm.rule_text(sw.spec)
