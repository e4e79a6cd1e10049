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
) -> None:
    """Run every trial of CONFIG and store series, metrics and a manifest under OUT."""
    from scararepro.config import ConfigError, load_experiment

    t_import = time.perf_counter() - _T_START
    try:
        exp = load_experiment(config, set_ or [])
    except ConfigError as exc:
        fail(str(exc))
        return
    from scararepro.console import run_with_console

    code = run_with_console(exp, out, resume=not fresh, profile=profile, t_import=t_import)
    raise typer.Exit(code)


@app.command()
def report(
    runs_dir: Annotated[Path, typer.Argument(help="Results folder.")] = Path("runs"),
    out: Annotated[Path, typer.Option("--out", "-o", help="Report folder.")] = Path("reports"),
    pdf: Annotated[bool, typer.Option(help="Also render report.pdf.")] = True,
) -> None:
    """Regenerate Figures 2, 4-13 and Tables 1-2 (HTML, PDF) from RUNS_DIR."""
    try:
        from scararepro.report import build_report
    except ImportError as exc:  # pragma: no cover - the report is part of the package
        fail(f"report is not available ({exc})", 1)
        return
    from scararepro.storage import ResultsError

    try:
        written = build_report(runs_dir, out, pdf=pdf)
    except ResultsError as exc:
        fail(str(exc))
        return
    typer.echo(f"report written to {written}")


# --- logs commands (issue 4): export, observe ---


# --- sweep commands (issue 6): sweep ---


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        typer.echo("interrupted; finished trials are kept, rerun to resume", err=True)
        sys.exit(130)
