"""Thin typer app: parses arguments and calls the runner or the report. Nothing at import.

Bad input exits with code 2 and a one-line ``error: ...`` on stderr, without a traceback.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

_T_START = time.perf_counter()

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Reproduce the GRNN-SMC SCARA experiments from YAML configs.",
    pretty_exceptions_enable=False,
)


def fail(msg: str, code: int = 2) -> None:
    """Print a one-line error and exit (2 = bad input)."""
    typer.echo(f"error: {' '.join(str(msg).split())}", err=True)
    raise typer.Exit(code)


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="Experiment YAML file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Results folder.")] = Path("runs"),
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a config key, e.g. controller.gains.b1=40."),
    ] = None,
    fresh: Annotated[bool, typer.Option(help="Re-run trials even if already stored.")] = False,
    profile: Annotated[bool, typer.Option(help="Print the time split.")] = False,
    strict: Annotated[
        bool, typer.Option(help="Logged trials: treat unit warnings as errors.")
    ] = False,
    engine: Annotated[
        str,
        typer.Option(
            help="Simulation loop: auto (compiled where supported, else reference), "
            "reference (sim.py) or numba."
        ),
    ] = "auto",
) -> None:
    """Run every trial of CONFIG and store series, metrics and a manifest under OUT."""
    from scararepro.config import ConfigError, load_experiment

    t_import = time.perf_counter() - _T_START
    if engine not in ("auto", "reference", "numba"):
        fail(f"--engine {engine!r}: expected auto, reference or numba")
    try:
        exp = load_experiment(config, set_ or [])
    except ConfigError as exc:
        fail(str(exc))
        return
    _check_logs(exp, strict)  # issue 4: every log validated before anything is written
    from scararepro.console import run_with_console

    code = run_with_console(
        exp, out, resume=not fresh, profile=profile, t_import=t_import, engine=engine
    )
    raise typer.Exit(code)


@app.command()
def report(
    runs_dir: Annotated[Path, typer.Argument(help="Results folder.")] = Path("runs"),
    out: Annotated[Path, typer.Option("--out", "-o", help="Report folder.")] = Path("reports"),
    pdf: Annotated[bool, typer.Option(help="Also render report.pdf.")] = True,
) -> None:
    """Regenerate Figures 2, 4-13 and Tables 1-2 (HTML, PDF) from RUNS_DIR."""
    try:
        from scararepro.report import PdfUnavailable, build_report
    except ImportError as exc:  # pragma: no cover - the report is part of the package
        fail(f"report is not available ({exc})", 1)
        return
    from scararepro.storage import ResultsError

    try:
        written = build_report(runs_dir, out, pdf=pdf)
    except ResultsError as exc:
        fail(str(exc))
        return
    except PdfUnavailable as exc:  # HTML, figures and tables are written
        fail(f"{exc} (HTML written to {out / 'index.html'})", 1)
        return
    typer.echo(f"report written to {written}")


# --- logs commands (issue 4): export, observe ---
def _check_logs(exp, strict: bool) -> None:
    """Read every ``source: log`` trial; print its warnings; exit 2 on a bad log."""
    from scararepro.logs import LogError, read_trial_log

    for cfg in exp.trials:
        if cfg.source != "log":
            continue
        try:
            data = read_trial_log(cfg, strict=strict)
        except LogError as exc:
            fail(str(exc))
            return
        for w in data.warnings:
            typer.echo(f"warning: {w}", err=True)


@app.command()
def export(
    run_dir: Annotated[Path, typer.Argument(help="Experiment folder or one trial folder.")],
    format_: Annotated[str, typer.Option("--format", "-f", help="csv or parquet.")] = "csv",
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the logs.")] = Path(
        "exports"
    ),
    every: Annotated[int, typer.Option(help="Keep every N-th sample (decimate).")] = 1,
) -> None:
    """Write stored trials in the log format (rad, s; docs/logs.md), one file per trial."""
    from scararepro.export import export_run
    from scararepro.storage import ResultsError

    try:
        done = export_run(run_dir, out, format_, every)
    except ResultsError as exc:
        fail(str(exc))
        return
    for d in done:
        for w in d.warnings:
            typer.echo(f"warning: {d.trial}: {w}", err=True)
        typer.echo(f"{d.trial}: {d.rows} rows -> {d.path}")


@app.command()
def observe(
    log: Annotated[Path, typer.Argument(help="Log file (CSV or Parquet).")],
    config: Annotated[Path, typer.Option("--config", "-c", help="Experiment YAML.")],
    trial: Annotated[
        str | None, typer.Option(help="Trial whose controller to replay (default: first GRNN/MLP).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write delta_hat here (.csv or .parquet).")
    ] = None,
) -> None:
    """Replay the GRNN/MLP observer of a config's trial offline over LOG."""
    import json

    from scararepro.config import ConfigError, load_experiment
    from scararepro.logs import LogError, read_log, read_trial_log
    from scararepro.observe import replay, summary

    try:
        exp = load_experiment(config)
    except ConfigError as exc:
        fail(str(exc))
        return
    names = [t.name for t in exp.trials]
    if trial is None:
        pick = [t for t in exp.trials if t.controller.kind != "smc"] or list(exp.trials)
        cfg = pick[0]
    elif trial in names:
        cfg = exp.trials[names.index(trial)]
    else:
        import difflib

        close = difflib.get_close_matches(trial, names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        fail(f"{config}: --trial {trial!r}: no such trial{hint} (trials: {', '.join(names)})")
        return
    if cfg.controller.kind == "smc":
        fail(f"{config}: trial {cfg.name!r} has controller smc: no observer to replay")
        return
    try:
        if cfg.source == "log":  # read LOG with that trial's units and resampling rule
            data = read_trial_log(cfg.model_copy(update={"path": str(log)}))
        else:
            data = read_log(log)
    except LogError as exc:
        fail(str(exc))
        return
    for w in data.warnings:
        typer.echo(f"warning: {w}", err=True)
    rep = replay(cfg, data)
    if out is not None:
        from scararepro.export import write_log

        suffix = out.suffix.lower()
        if suffix not in (".csv", ".parquet"):
            fail(f"--out {out}: expected a .csv or .parquet file name")
            return
        header = [f"scararepro observe: {cfg.controller.kind} of trial {cfg.name!r} over {log}"]
        write_log(rep.to_pandas(), out, suffix[1:], header)
    typer.echo(json.dumps({"trial": cfg.name, "log": str(log), **summary(rep, data)}, indent=2))


# --- sweep commands (issue 6): sweep ---
@app.command()
def sweep(
    spec: Annotated[Path, typer.Argument(help="Experiment YAML with sweep:, or base: file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Results folder.")] = Path("runs"),
    workers: Annotated[
        int | None, typer.Option(help="Processes / Dask workers (default: CPU count).")
    ] = None,
    executor: Annotated[str, typer.Option(help="local or dask.")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Dask scheduler, tcp://HOST:PORT (dask only).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a config key of every base trial."),
    ] = None,
    fresh: Annotated[bool, typer.Option(help="Re-run trials even if already stored.")] = False,
    engine: Annotated[
        str, typer.Option(help="auto (compiled loop where supported), reference or numba.")
    ] = "auto",
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
) -> None:
    """Expand SPEC (grid / zip / random, replicates), run every trial, store sweep.parquet."""
    from scararepro.config import ConfigError
    from scararepro.executors import ExecutorError, make_executor
    from scararepro.storage import ResultsError
    from scararepro.sweep import load_sweep, run_with_progress

    if engine not in ("auto", "reference", "numba"):
        fail(f"--engine {engine!r}: expected auto, reference or numba")
    try:
        sw = load_sweep(spec, set_ or [])
        ex = make_executor(executor, workers=workers, address=address)
    except (ConfigError, ExecutorError) as exc:
        fail(str(exc))
        return
    try:
        _, code = run_with_progress(
            sw, out, executor=ex, resume=not fresh, engine=engine, show=progress
        )
    except ResultsError as exc:
        fail(str(exc))
        return
    raise typer.Exit(code)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        typer.echo("interrupted; finished trials are kept, rerun to resume", err=True)
        sys.exit(130)


# --- packaged reproduction (issue 9): init, reproduce ---
@app.command("init")
def init_cmd(
    dest: Annotated[Path, typer.Argument(help="Folder to write configs/ and docs/ into.")],
    force: Annotated[bool, typer.Option(help="Overwrite files that exist.")] = False,
) -> None:
    """Write the paper, study and example configs (with the sample log) and the docs into DEST."""
    from scararepro.reproduce import InitError, init_folder

    try:
        written = init_folder(dest, force=force)
    except InitError as exc:
        fail(str(exc))
        return
    typer.echo(
        f"{len(written)} files written under {dest}: configs/ (paper, studies, examples), docs/"
    )
    typer.echo(f"next: scararepro reproduce {dest}")


@app.command("reproduce")
def reproduce_cmd(
    root: Annotated[Path, typer.Argument(help="Folder holding configs/ (see init).")] = Path("."),
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Results folder (default: ROOT/runs).")
    ] = None,
    reports: Annotated[
        Path | None, typer.Option("--reports", "-r", help="Report folder (default: ROOT/reports).")
    ] = None,
    pdf: Annotated[bool, typer.Option(help="Also render and check report.pdf.")] = True,
) -> None:
    """Run both paper experiments and every study of ROOT/configs, then the report and its check."""
    from scararepro.config import ConfigError
    from scararepro.report import PdfUnavailable
    from scararepro.reproduce import ReproduceError, reproduce
    from scararepro.storage import ResultsError

    try:
        code = reproduce(root, out or root / "runs", reports or root / "reports", pdf=pdf)
    except (ReproduceError, ConfigError, ResultsError) as exc:
        fail(str(exc))
        return
    except PdfUnavailable as exc:
        fail(str(exc), 1)
        return
    raise typer.Exit(code)
