"""Terminal output of ``scararepro run``: what is running, then a summary.

On a terminal the summary is a rich table; in a pipe (stdout not a terminal) it is plain
text, one line a trial, never cut; ``--json`` prints a JSON document instead. Progress goes
to stderr, results to stdout.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from rich.console import Console
from rich.table import Table

from scararepro.config import Experiment, TrialConfig
from scararepro.results.runner import TrialOutcome, run_experiment

_COLUMNS = ("trial", "status", "IAE", "ITAE", "max|e1|", "max|e2|", "chatter u1 %", "")


def _status(m: dict) -> str:
    return m["status"] if m["status"] == "ok" else f"diverged at {m.get('diverged_at')} s"


def _cells(o: TrialOutcome) -> list[str]:
    m = o.metrics
    u = m.get("units", "")
    nan = float("nan")
    return [
        o.name, _status(m), f"{m['IAE']:.4g} {u}·s", f"{m['ITAE']:.4g} {u}·s²",
        f"{m.get('max_abs_e1', nan):.3g}", f"{m.get('max_abs_e2', nan):.3g}",
        f"{m.get('chatter_pct_u1', nan):.3g}", "(stored)" if o.skipped else "",
    ]  # fmt: skip


def summary_table(title: str, outcomes: list[TrialOutcome]) -> Table:
    """The rich table of a run's trials (one row a trial)."""
    table = Table(title=title)
    for col in _COLUMNS:
        table.add_column(col, justify="left" if col in ("trial", "status", "") else "right")
    for o in outcomes:
        table.add_row(*_cells(o))
    return table


def summary_lines(title: str, outcomes: list[TrialOutcome]) -> list[str]:
    """Plain-text summary: a title line, then ``name: key value, ...`` per trial, uncut."""
    out = [title]
    for o in outcomes:
        c = _cells(o)
        extra = f" {c[7]}" if c[7] else ""
        out.append(
            f"{c[0]}: {c[1]}, IAE {c[2]}, ITAE {c[3]}, max|e1| {c[4]}, max|e2| {c[5]}, "
            f"chatter u1 {c[6]} %{extra}"
        )
    return out


def summary_json(exp: Experiment, out: Path, outcomes: list[TrialOutcome]) -> dict[str, Any]:
    """The ``--json`` document of a run."""
    exp_dir = Path(out) / exp.name
    return {
        "experiment": exp.name,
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
            }
            for o in outcomes
        ],
    }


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
) -> int:  # fmt: skip
    """Run ``exp`` with progress on stderr and a summary on stdout; return the exit code.

    ``logs``: logged trials already read and validated, by name (see
    :func:`scararepro.results.runner.run_experiment`).
    """
    console = Console(stderr=True)
    n = len(exp.trials) if only is None else len(only)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not quiet:
            console.print(msg, markup=False, highlight=False)

    def on_start(i: int, cfg: TrialConfig) -> None:
        say(f"[{i + 1}/{n}] {exp.name}/{cfg.name}: {_describe(cfg)}")

    def on_done(o: TrialOutcome) -> None:
        if verbose:
            secs = ", ".join(f"{k} {v:.2f} s" for k, v in o.seconds.items())
            how = "stored" if o.skipped else f"engine {o.metrics.get('engine', 'log')}"
            say(f"    {o.name}: {how}" + (f"; {secs}" if secs else ""))
        if o.note:
            console.print(f"note: {exp.name}/{o.name}: {o.note}", markup=False, highlight=False)

    try:
        outcomes = run_experiment(
            exp, out, resume=resume, on_start=on_start, on_done=on_done, engine=engine,
            only=only, logs=logs,
        )  # fmt: skip
    except KeyboardInterrupt:
        console.print("interrupted: finished trials are kept; run again to resume")
        return 130
    title = f"{exp.name} -> {Path(out) / exp.name}"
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
        print(f"# {exp.name}/{item['name']}: {item['action']}")
        print(yaml.safe_dump(item["config"], sort_keys=False).rstrip())
        print("---")
