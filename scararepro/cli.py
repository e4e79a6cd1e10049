"""Thin typer app: parses arguments and calls the runner or the report. Nothing at import.

Bad input exits with code 2 and a one-line ``error: ...`` on stderr, without a traceback.
"""

from __future__ import annotations

import os
import signal
import sys
import time

_T_START = time.perf_counter()
_INTERRUPTED = "interrupted; finished trials are kept, rerun to resume"
_INTERRUPTED_START = "interrupted while starting; nothing was run"


def _exit_at_start(signum: int, frame: object) -> None:  # pragma: no cover - in subprocesses
    """SIGINT handler while the CLI starts: one line, exit 130 at once (no exception).

    A ``KeyboardInterrupt`` raised inside an import is not reliable: CPython turns it into
    a ``RuntimeError`` in ``__set_name__``, pydantic-core prints and swallows it, ....
    Nothing has been written yet, so exiting here loses nothing.
    """
    os.write(2, f"{_INTERRUPTED_START}\n".encode())
    os._exit(130)


def _start_handler() -> object:
    """Install :func:`_exit_at_start` for SIGINT (main thread, default handler only).

    Returns
    -------
    object
        The previous handler, to give to :func:`_restore_handler`, or ``None`` if nothing
        was installed (SIGINT ignored, e.g. a background job, or not the main thread).
    """
    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            return signal.signal(signal.SIGINT, _exit_at_start)
    except ValueError:  # not the main thread
        pass
    return None


def _restore_handler(previous: object) -> None:
    if previous is not None:
        signal.signal(signal.SIGINT, previous)  # type: ignore[arg-type]


_previous = _start_handler()
from pathlib import Path  # noqa: E402
from typing import Annotated  # noqa: E402

import typer  # noqa: E402

_restore_handler(_previous)  # importing this module (tests) leaves SIGINT as it was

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


def _from_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` (a SystemExit) is typer's silent ``Exit(130)`` for a Ctrl-C."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def _exit_interrupted() -> None:
    """Exit with code 130 now, after the ``atexit`` handlers and a flush of stdout/stderr.

    Not ``sys.exit``: CPython exits by re-raising SIGINT (status -2, not 130) when a
    ``KeyboardInterrupt`` once surfaced in code run through ``PyRun_*`` (some C-extension
    imports do), even if it was caught later.
    """
    import atexit

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(130)


#: what each command imports (lazily) before its work starts; :func:`main` imports it
#: while Ctrl-C still exits at once (see :func:`_exit_at_start`)
_PRELOAD = {
    "sweep": (
        "scararepro.config", "scararepro.executors", "scararepro.storage",
        "scararepro.runner", "scararepro.sweep", "scararepro.stats", "pandas",
        "pyarrow.parquet", "rich.console", "rich.progress", "rich.table",
    ),
    "run": (
        "scararepro.config", "scararepro.console", "scararepro.runner", "scararepro.storage",
        "scararepro.logs", "pandas", "pyarrow.parquet",
    ),
    "export": ("scararepro.export", "scararepro.storage"),
    "observe": ("scararepro.config", "scararepro.logs", "scararepro.observe"),
}  # fmt: skip


def _preload(argv: list[str]) -> None:
    """Import the modules of the command in ``argv`` (not for ``--help``)."""
    import importlib

    words = [a for a in argv if not a.startswith("-")]
    if not words or "--help" in argv:
        return
    for name in _PRELOAD.get(words[0], ()):
        try:
            importlib.import_module(name)
        except ImportError:  # the command itself reports a missing module
            pass


def main() -> None:
    """Console-script entry point (also ``python -m scararepro``).

    Ctrl-C ends the CLI with one line on stderr and exit code 130, never a traceback:
    while it starts (imports, including the command's, see :data:`_PRELOAD`) at once; in
    a run or a sweep through the command's own handling (finished trials are written);
    anywhere else through typer, which turns a ``KeyboardInterrupt`` into a silent exit
    130 that gets the line here.
    """
    previous = _start_handler()
    _preload(sys.argv[1:])
    _restore_handler(previous)
    try:
        app()
    except SystemExit as exc:
        if exc.code != 130:
            raise
        if _from_interrupt(exc):
            typer.echo(_INTERRUPTED, err=True)
        _exit_interrupted()
    except KeyboardInterrupt:  # outside typer's own handling (e.g. at its start)
        typer.echo(_INTERRUPTED, err=True)
        _exit_interrupted()
