"""Terminal output of ``scararepro run``: what is running, then a summary table (rich)."""

from __future__ import annotations

import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from scararepro.config import Experiment, TrialConfig
from scararepro.runner import TrialOutcome, run_experiment


def summary_table(title: str, outcomes: list[TrialOutcome]) -> Table:
    table = Table(title=title)
    for col in ("trial", "status", "IAE", "ITAE", "max|e1|", "max|e2|", "chatter u1 %", ""):
        table.add_column(col, justify="left" if col in ("trial", "status", "") else "right")
    for o in outcomes:
        m = o.metrics
        u = m.get("units", "")
        status = m["status"] if m["status"] == "ok" else f"diverged at {m.get('diverged_at')} s"
        table.add_row(
            o.name, status, f"{m['IAE']:.4g} {u}·s", f"{m['ITAE']:.4g} {u}·s²",
            f"{m.get('max_abs_e1', float('nan')):.3g}", f"{m.get('max_abs_e2', float('nan')):.3g}",
            f"{m.get('chatter_pct_u1', float('nan')):.3g}", "(stored)" if o.skipped else "",
        )  # fmt: skip
    return table


def run_with_console(
    exp: Experiment, out: Path, *, resume: bool, profile: bool, t_import: float,
    engine: str = "auto",
) -> int:  # fmt: skip
    """Run ``exp`` with progress on stderr and a summary on stdout; return the exit code."""
    console = Console(stderr=True)
    n = len(exp.trials)
    t0 = time.perf_counter()

    def on_start(i: int, cfg: TrialConfig) -> None:
        if getattr(cfg, "source", "sim") == "log":
            what = f"logged trial from {getattr(cfg, 'path', '?')}"
        else:
            what = (
                f"{cfg.controller.kind} + {cfg.saturation.kind}, "
                f"T={cfg.timing.T:g} s, Ts={cfg.timing.Ts:g} s"
            )
        console.print(f"[{i + 1}/{n}] {exp.name}/{cfg.name}: {what}", markup=False, highlight=False)

    def on_done(o: TrialOutcome) -> None:
        if o.note:
            console.print(f"note: {exp.name}/{o.name}: {o.note}", markup=False, highlight=False)

    try:
        outcomes = run_experiment(
            exp, out, resume=resume, on_start=on_start, on_done=on_done, engine=engine
        )
    except KeyboardInterrupt:
        console.print("interrupted: finished trials are kept; run again to resume")
        return 130
    Console().print(summary_table(f"{exp.name} -> {Path(out) / exp.name}", outcomes))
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
