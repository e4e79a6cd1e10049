"""Thin typer app: parses arguments and calls the runner or the report. Nothing at import.

Bad input exits with code 2 and a one-line ``error: ...`` on stderr, without a traceback.
Every command takes ``-h``; ``run``, ``sweep`` and ``report`` take ``--json`` (a summary on
stdout for scripts) and ``-q`` / ``-v``. The precedence of ``--set`` and the exit codes are
written down in docs/cli.md.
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
from enum import StrEnum  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Annotated  # noqa: E402

import typer  # noqa: E402
from typer.core import TyperGroup  # noqa: E402

try:  # typer >= 0.2x vendors its own click; its exceptions are the ones raised
    from typer import _click as click  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - older typer on the real click
    import click  # type: ignore[no-redef]

_restore_handler(_previous)  # importing this module (tests) leaves SIGINT as it was


def _no_flag_metavar(params: list) -> list:
    """A flag takes no value: its help shows no metavar (typer shows ``<bool>``)."""
    for p in params:
        if getattr(p, "is_flag", False) and p.metavar is None:
            p.metavar = ""
    return params


class _OneLineErrors(TyperGroup):
    """The app's group: a usage error (bad option, bad choice) is one line, exit 2; a Ctrl-C
    that no command handled is one line, exit 130 (typer's own would be silent). Flags show
    no ``<bool>`` metavar in the help (:func:`_no_flag_metavar`)."""

    def get_params(self, ctx):
        return _no_flag_metavar(super().get_params(ctx))

    def get_command(self, ctx, cmd_name):
        cmd = super().get_command(ctx, cmd_name)
        if cmd is not None and not getattr(cmd, "_flag_metavars", False):
            get = cmd.get_params
            cmd.get_params = lambda c, _get=get: _no_flag_metavar(_get(c))  # type: ignore[method-assign]
            cmd._flag_metavars = True  # type: ignore[attr-defined]
        return cmd

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo(_INTERRUPTED, err=True)
            raise

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.NoArgsIsHelpError as exc:
            if not standalone_mode:
                raise
            exc.show()
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            if not standalone_mode:
                raise
            ctx = getattr(exc, "ctx", None)
            hint = f" (see '{ctx.command_path} -h')" if ctx is not None else ""
            msg = " ".join(exc.format_message().split()).replace("Value error, ", "")
            click.echo(f"error: {msg}{hint}", err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:
            if not standalone_mode:
                raise
            click.echo(_INTERRUPTED, err=True)
            sys.exit(130)
        if not standalone_mode:
            return rv
        sys.exit(rv if isinstance(rv, int) else 0)


app = typer.Typer(
    cls=_OneLineErrors,
    add_completion=True,
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Reproduce the GRNN-SMC SCARA experiments from YAML configs.",
    pretty_exceptions_enable=False,
)


class Engine(StrEnum):
    """Simulation loop: compiled where supported (auto), the reference, or compiled only."""

    auto = "auto"
    reference = "reference"
    numba = "numba"


class ExecutorKind(StrEnum):
    local = "local"
    dask = "dask"


class ExportFormat(StrEnum):
    csv = "csv"
    parquet = "parquet"
    mcap = "mcap"
    rosbag2 = "rosbag2"


_SET_HELP = "Override a config key by its dotted path, e.g. timing.T=5; repeat for several. "
#: ``--set`` of each command, with that command's own precedence in its help.
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help=_SET_HELP + "Applied last: it wins over the file's defaults and trials.",
    ),
]
SweepSetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help=_SET_HELP + "Applied last: it wins over the base file's defaults and trials and "
        "the spec's defaults; a key the sweep varies is refused.",
    ),
]
ObserveSetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help=_SET_HELP + "Applied last, to the config of --config or of --run's manifest.",
    ),
]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Print only errors and results.")]
Verbose = Annotated[
    bool, typer.Option("--verbose", "-v", help="Print more: engine and times per trial.")
]
Json = Annotated[
    bool, typer.Option("--json", help="Print a machine-readable JSON summary on stdout.")
]
EngineOpt = Annotated[
    Engine,
    typer.Option(
        help="Simulation loop: auto (compiled where supported, else reference), "
        "reference (sim.py) or numba (compiled only)."
    ),
]


def fail(msg: str, code: int = 2) -> None:
    """Print a one-line error and exit (2 = bad input)."""
    typer.echo(f"error: {' '.join(str(msg).split())}", err=True)
    raise typer.Exit(code)


def _version(value: bool) -> None:
    if value:
        from scararepro.results.provenance import build_info

        info = build_info()
        commit = f" (commit {info['commit']})" if info.get("commit") else ""
        typer.echo(f"scararepro {info['version']}{commit}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Show the version and exit."
        ),
    ] = False,
) -> None:
    """Reproduce the GRNN-SMC SCARA experiments from YAML configs."""


def _writable_dir(option: str, path: Path) -> None:
    """Exit 2 with one line naming ``option`` unless ``path`` is (or can be) a writable folder."""
    from scararepro.results.paths import OutDirError, ensure_writable_dir

    try:
        ensure_writable_dir(path)
    except OutDirError as exc:
        fail(f"{option} {exc}")


def _load(config: Path, sets: list[str] | None):
    from scararepro.config import ConfigError, load_experiment

    try:
        return load_experiment(config, sets or [])
    except ConfigError as exc:
        fail(str(exc))
        raise AssertionError from None  # unreachable: fail() exits


def _echo_json(payload: dict) -> None:
    import json

    typer.echo(json.dumps(payload, indent=2, sort_keys=False, allow_nan=False, default=str))


@app.command(epilog="Example: scararepro run configs/paper/exp1-controllers.yaml --out runs")
def run(
    config: Annotated[Path, typer.Argument(help="Experiment YAML file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Results folder.")] = Path("runs"),
    set_: SetOpt = None,
    trial: Annotated[
        list[str] | None,
        typer.Option("--trial", "-t", metavar="NAME", help="Run only this trial; repeatable."),
    ] = None,
    pattern: Annotated[
        str | None,
        typer.Option(
            "-k", metavar="PATTERN", help="Run only trials whose name matches (substring or glob)."
        ),
    ] = None,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run", help="Print every trial's resolved config and whether it would run."
        ),
    ] = False,
    fresh: Annotated[
        bool, typer.Option(help="Re-run trials even if stored; replace a different config.")
    ] = False,
    profile: Annotated[bool, typer.Option(help="Print the time split.")] = False,
    strict: Annotated[
        bool, typer.Option(help="Logged trials: treat unit warnings as errors.")
    ] = False,
    engine: EngineOpt = Engine.auto,
    tag: Annotated[
        str | None,
        typer.Option(
            metavar="TAG",
            help="Name this run: its folder is OUT/EXPERIMENT@TAG (letters, digits, . _ -), "
            "e.g. --tag delay2ms; compare runs with `scararepro compare`.",
        ),
    ] = None,
    json_: Json = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
) -> None:
    """Run every trial of CONFIG and store series, metrics and a manifest under OUT."""
    from scararepro.config import ConfigError, with_tag
    from scararepro.selection import SelectionError, select_names

    t_import = time.perf_counter() - _T_START
    try:
        exp = with_tag(_load(config, set_), tag)
    except ConfigError as exc:
        fail(str(exc))
    only = None
    if trial or pattern is not None:
        try:
            only = select_names([t.name for t in exp.trials], trial or [], pattern)
        except SelectionError as exc:
            fail(f"{config}: {exc}")
    _pre_run(config, exp.trials, only, engine.value)  # the same with or without --dry-run
    logs = _check_logs(exp, strict, only)  # every log validated before anything is written
    if dry_run:  # (a log that run would refuse is refused here too)
        from scararepro.cli.console import print_dry_run

        print_dry_run(exp, out, only=only, fresh=fresh, as_json=json_)
        raise typer.Exit(0)
    _writable_dir("--out", out)
    from scararepro.cli.console import run_with_console
    from scararepro.results.storage import ResultsError

    try:
        code = run_with_console(
            exp, out, resume=not fresh, profile=profile, t_import=t_import, only=only, logs=logs,
            engine=engine.value, as_json=json_, quiet=quiet, verbose=verbose,
        )  # fmt: skip
    except ResultsError as exc:
        fail(str(exc))
        return
    raise typer.Exit(code)


@app.command(epilog="Example: scararepro report runs -o reports --no-pdf")
def report(
    runs_dir: Annotated[Path, typer.Argument(help="Results folder.")] = Path("runs"),
    out: Annotated[Path, typer.Option("--out", "-o", help="Report folder.")] = Path("reports"),
    pdf: Annotated[bool, typer.Option(help="Also render report.pdf.")] = True,
    json_: Json = False,
    quiet: Quiet = False,
) -> None:
    """Regenerate Figures 2, 4-13 and Tables 1-2 (HTML, PDF) from RUNS_DIR."""
    if not runs_dir.is_dir():
        what = "is not a folder" if runs_dir.exists() else "no such results folder"
        fail(f"{runs_dir}: {what} (run `scararepro run CONFIG --out {runs_dir}` first)")
    _writable_dir("--out", out)
    from scararepro.report.build import PdfUnavailable, build_report
    from scararepro.results.storage import ResultsError

    try:
        written = build_report(runs_dir, out, pdf=pdf)
    except ResultsError as exc:
        fail(str(exc))
        return
    except PdfUnavailable as exc:  # HTML, figures and tables are written
        fail(f"{exc} (HTML written to {out / 'index.html'})", 1)
        return
    pdf_path = out / "report.pdf"
    if json_:
        _echo_json(
            {
                "runs": str(runs_dir),
                "html": str(written),
                "pdf": str(pdf_path) if pdf and pdf_path.is_file() else None,
            }
        )
    elif not quiet:
        typer.echo(f"report written to {written}")


@app.command(
    epilog="Example: scararepro compare runs/exp2-saturations runs/exp2-saturations@delay2ms "
    "--report reports/delay"
)
def compare(
    runs: Annotated[
        list[Path],
        typer.Argument(help="Run folders (OUT/EXPERIMENT[@TAG] or a sweep's); the first is A."),
    ],
    metric: Annotated[
        list[str] | None,
        typer.Option(
            "--metric",
            "-m",
            metavar="NAME",
            help="Metric to compare; repeatable "
            "(default IAE, ITAE, e_norm_max, max_abs_e1/2, chatter_pct_u1/2).",
        ),
    ] = None,
    report_dir: Annotated[
        Path | None,
        typer.Option(
            "--report",
            "-r",
            metavar="DIR",
            help="Also write the comparison report (HTML, PDF, overlays) here.",
        ),
    ] = None,
    pdf: Annotated[bool, typer.Option(help="With --report: also render report.pdf.")] = True,
    json_: Json = False,
) -> None:
    """Compare stored runs with the first: paired differences and ratios per trial, the
    config differences, and (--report) overlays of e, u and ||e||."""
    from scararepro.report.build import PdfUnavailable
    from scararepro.report.compare_section import build_compare_report, text_lines
    from scararepro.results.compare import compare as compare_runs
    from scararepro.results.storage import ResultsError

    try:
        cmp = compare_runs(runs, metric)
    except ResultsError as exc:
        fail(str(exc))
        return
    written = None
    if report_dir is not None:
        _writable_dir("--report", report_dir)
        try:
            written = build_compare_report(cmp, report_dir, pdf=pdf)
        except ResultsError as exc:
            fail(str(exc))
        except PdfUnavailable as exc:
            fail(f"{exc} (HTML written to {report_dir / 'index.html'})", 1)
    if json_:
        _echo_json({**cmp.as_json(), "html": None if written is None else str(written)})
        return
    typer.echo("\n".join(text_lines(cmp)))
    if written is not None:
        typer.echo(f"report written to {written}")


def _pre_run(
    file: Path | None, trials, only: list[str] | None = None, engine: str = "auto"
) -> None:
    """The results layer's one pre-run check (:func:`scararepro.results.prerun.check_trials`)
    on the selected trials: exit 2 with its line; print its plausibility warnings."""
    from scararepro.results.prerun import PreRunError, check_trials, plausibility_warnings

    try:
        check_trials(file, trials, only, engine)
    except PreRunError as exc:
        fail(str(exc))
    for w in plausibility_warnings(file, trials, only):
        typer.echo(f"warning: {w}", err=True)


# --- logs commands: export, observe ---
def _check_logs(exp, strict: bool, only: list[str] | None = None) -> dict:
    """Read every ``source: log`` trial to run; print its warnings; exit 2 on a bad log.

    Returns the validated logs by trial name, handed to the runner (each read once).
    """
    from scararepro.results.logs import LogError, read_trial_log

    out = {}
    for cfg in exp.trials:
        if cfg.source != "log" or (only is not None and cfg.name not in only):
            continue
        try:
            out[cfg.name] = data = read_trial_log(cfg, strict=strict)
        except LogError as exc:
            fail(str(exc))
        for w in data.warnings:
            typer.echo(f"warning: {w}", err=True)
    return out


@app.command(epilog="Example: scararepro export runs/exp1-controllers --format csv -o exports")
def export(
    run_dir: Annotated[Path, typer.Argument(help="Experiment folder or one trial folder.")],
    format_: Annotated[
        ExportFormat, typer.Option("--format", "-f", help="File format of the logs.")
    ] = ExportFormat.csv,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the logs.")] = Path(
        "exports"
    ),
    every: Annotated[int, typer.Option(min=1, help="Keep every N-th sample (decimate).")] = 1,
) -> None:
    """Write stored trials in the log format (rad, s; docs/logs.md, which scararepro init
    writes), one file per trial."""
    from scararepro.results.export import export_run
    from scararepro.results.storage import ResultsError

    if not run_dir.exists():
        fail(f"{run_dir}: no such folder")
    _writable_dir("--out", out)
    try:
        done = export_run(run_dir, out, format_.value, every)
    except ResultsError as exc:
        fail(str(exc))
        return
    for d in done:
        for w in d.warnings:
            typer.echo(f"warning: {d.trial}: {w}", err=True)
        typer.echo(f"{d.trial}: {d.rows} rows -> {d.path}")


@app.command(epilog="Example: scararepro observe exports/grnn_smc.csv --run runs/exp1-controllers")
def observe(
    log: Annotated[
        Path, typer.Argument(help="Log file (CSV or Parquet) or ROS bag (.mcap, rosbag2 folder).")
    ],
    config: Annotated[Path | None, typer.Option("--config", "-c", help="Experiment YAML.")] = None,
    run_dir: Annotated[
        Path | None,
        typer.Option("--run", help="Experiment results folder: use its manifest's config."),
    ] = None,
    trial: Annotated[
        str | None, typer.Option(help="Trial whose controller to replay (default: first GRNN/MLP).")
    ] = None,
    set_: ObserveSetOpt = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write delta_hat here (.csv or .parquet).")
    ] = None,
) -> None:
    """Replay the GRNN/MLP observer of a config's trial offline over LOG."""
    import json

    from scararepro.config import ConfigError
    from scararepro.results.logs import LogError, read_log, read_trial_log
    from scararepro.results.observe import ObserveError, choose_trial, replay, summary
    from scararepro.results.replay_inputs import experiment_of_run, log_config_hash

    if (config is None) == (run_dir is None):
        fail("observe: give exactly one of --config CONFIG.yaml or --run RESULTS/EXPERIMENT")
    try:
        if run_dir is not None:
            exp = experiment_of_run(run_dir, set_ or [])
        else:
            assert config is not None
            exp = _load(config, set_)
        cfg = choose_trial(exp, trial)
    except (ConfigError, ObserveError) as exc:
        fail(str(exc))
        return
    _pre_run(config if config is not None else run_dir, [cfg])
    if out is not None and out.suffix.lower() not in (".csv", ".parquet"):
        fail(f"--out {out}: expected a .csv or .parquet file name")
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
    stamped = log_config_hash(log)
    if stamped is not None and cfg.source == "sim" and stamped != cfg.config_hash():
        typer.echo(
            f"warning: {log}: exported from a trial with config_hash {stamped}, but trial "
            f"{cfg.name!r} has config_hash {cfg.config_hash()}: the replay uses another config",
            err=True,
        )
    rep = replay(cfg, data)
    if out is not None:
        from scararepro.results.export import write_log

        _writable_dir("--out", out.parent)
        header = [f"scararepro observe: {cfg.controller.kind} of trial {cfg.name!r} over {log}"]
        write_log(rep.to_pandas(), out, out.suffix.lower()[1:], header)
    typer.echo(json.dumps({"trial": cfg.name, "log": str(log), **summary(rep, data)}, indent=2))


# --- sweep command ---
@app.command(epilog="Example: scararepro sweep configs/studies/saturations.yaml --workers 2")
def sweep(
    spec: Annotated[Path, typer.Argument(help="Experiment YAML with sweep:, or base: file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Results folder.")] = Path("runs"),
    workers: Annotated[
        int | None, typer.Option(min=1, help="Processes / Dask workers (default: CPU count).")
    ] = None,
    executor: Annotated[ExecutorKind, typer.Option(help="Where trials run.")] = ExecutorKind.local,
    address: Annotated[
        str | None, typer.Option(help="Dask scheduler, tcp://HOST:PORT (dask only).")
    ] = None,
    dask_timeout: Annotated[
        float | None,
        typer.Option(
            min=0.1,
            metavar="SECONDS",
            help="Dask only: how long to wait for a scheduler that does not answer, or for a "
            "worker while there is none, before stopping with exit 3 (default 30).",
        ),
    ] = None,  # fmt: skip
    set_: SweepSetOpt = None,
    design_n: Annotated[
        int | None,
        typer.Option(
            "--design-n",
            min=2,
            metavar="N",
            help="Points of the spec's design: (e.g. the full design of a study whose file "
            "holds a reduced one; a Sobol' design of the same seed extends it, so stored "
            "trials are reused).",
        ),
    ] = None,
    fresh: Annotated[bool, typer.Option(help="Re-run trials even if already stored.")] = False,
    engine: EngineOpt = Engine.auto,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
    json_: Json = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
) -> None:
    """Expand SPEC (grid / zip / random, replicates), run every trial, store sweep.parquet."""
    from scararepro.cli.console import EXIT_CLUSTER, run_with_progress
    from scararepro.config import ConfigError
    from scararepro.results.storage import ResultsError
    from scararepro.sweeps.executors import ClusterLost, ExecutorError, make_executor
    from scararepro.sweeps.spec import load_sweep

    try:
        sw = load_sweep(spec, set_ or [], design_n=design_n)
    except ConfigError as exc:
        fail(str(exc))
        return
    _pre_run(spec, [t.config for t in sw.trials], engine=engine.value)
    _writable_dir("--out", out)
    try:
        ex = make_executor(
            executor.value, workers=workers, address=address, timeout=dask_timeout,
            library_logs=verbose,
        )  # fmt: skip
    except ExecutorError as exc:
        fail(str(exc))
        return
    except ClusterLost as exc:
        fail(f"{exc}; nothing was run; run the same command again once it is up", EXIT_CLUSTER)
        return
    try:
        summary, code = run_with_progress(
            sw, out, executor=ex, resume=not fresh, engine=engine.value,
            show=progress and not quiet, quiet=quiet or json_, verbose=verbose,
        )  # fmt: skip
        if code == 0 and summary is not None and summary.complete:
            from scararepro.cli.space import refine_after_sweep

            refine_after_sweep(sw, out, engine=engine.value, quiet=quiet or json_)
    except ResultsError as exc:
        fail(str(exc))
        return
    if json_ and summary is not None:
        _echo_json(summary.as_json())
    raise typer.Exit(code)


# --- packaged reproduction (issue 9): init, reproduce ---
@app.command("init")
def init_cmd(
    dest: Annotated[Path, typer.Argument(help="Folder to write configs/ and docs/ into.")],
    force: Annotated[bool, typer.Option(help="Overwrite files that exist.")] = False,
) -> None:
    """Write the paper, study and example configs (with the sample log) and the docs into DEST."""
    from scararepro.cli.reproduce import InitError, init_folder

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
    workers: Annotated[
        int | None, typer.Option(min=1, help="Processes of the sweeps (default: CPU count).")
    ] = None,
    quiet: Annotated[
        bool,
        typer.Option(
            "--quiet",
            "-q",
            help="Print only warnings, errors, the overall progress, the report and its check.",
        ),
    ] = False,
    as_json: Json = False,
) -> None:
    """Run both paper experiments and every study of ROOT/configs, then the report and its check.

    Progress goes to stderr: each experiment's and study's, and a line on all of them
    (trials done, the share of the samples, elapsed time and an estimate of the time left)
    every 30 s and after each experiment and study.
    """
    from scararepro.cli.reproduce import ReproduceError, reproduce
    from scararepro.config import ConfigError
    from scararepro.report.build import PdfUnavailable
    from scararepro.results.logdata import LogError
    from scararepro.results.prerun import PreRunError
    from scararepro.results.storage import ResultsError

    try:
        code = reproduce(
            root, out or root / "runs", reports or root / "reports", pdf=pdf,
            workers=workers, quiet=quiet, as_json=as_json,
        )  # fmt: skip
    except (ReproduceError, ConfigError, ResultsError, PreRunError, LogError) as exc:
        # LogError: a log trial in a paper config, refused before its experiment writes anything
        fail(str(exc))
        return
    except PdfUnavailable as exc:
        fail(str(exc), 1)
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
        "scararepro.config", "scararepro.sweeps.executors", "scararepro.results.storage",
        "scararepro.results.runner", "scararepro.sweeps.run", "scararepro.core.stats", "pandas",
        "pyarrow.parquet", "rich.console", "rich.progress", "rich.table",
    ),
    "run": (
        "scararepro.config", "scararepro.cli.console", "scararepro.results.runner",
        "scararepro.results.storage", "scararepro.results.logs", "pandas", "pyarrow.parquet",
    ),
    "export": ("scararepro.results.export", "scararepro.results.storage"),
    "observe": ("scararepro.config", "scararepro.results.logs", "scararepro.results.observe"),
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
    except OSError as exc:  # a disk or permission problem during a run: one line, no traceback
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        typer.echo(f"error: {where}{exc.strerror or exc}", err=True)
        sys.exit(1)
