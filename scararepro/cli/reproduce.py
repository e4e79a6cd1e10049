"""``scararepro init`` and ``scararepro reproduce``: the whole reproduction without a checkout.

``init DIR`` writes the packaged ``configs/`` (paper, studies, examples with the sample log)
and ``docs/`` into DIR. ``reproduce DIR`` runs what ``make reproduce`` runs, from DIR's
configs: both paper experiments, every study of ``configs/studies/*.yaml``, the report, and
the check of :mod:`scararepro.report.check`. ``make reproduce`` calls ``scararepro reproduce .``
(in a checkout ``configs`` is a link to ``scararepro/data/configs``), so both take this path.

Examples
--------
>>> "configs/examples/sample.csv" in init_files()
True
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scararepro.packaged import INIT_FOLDERS, packaged, packaged_files

if TYPE_CHECKING:  # heavy modules load only when a command runs
    from scararepro.config import Experiment
    from scararepro.sweeps.spec import Sweep

#: Where the studies are, relative to the folder that ``reproduce`` runs in.
STUDIES = "configs/studies"


class InitError(Exception):
    """``init`` cannot write its files (they exist, or the folder is not writable)."""


class ReproduceError(Exception):
    """The folder given to ``reproduce`` lacks the configs it needs."""


def init_files() -> list[str]:
    """Every file ``init`` writes, relative to its folder (``configs/...``, ``docs/...``)."""
    return [f"{folder}/{rel}" for folder in INIT_FOLDERS for rel in packaged_files(folder)]


def init_folder(dest: Path, force: bool = False) -> list[Path]:
    """Write the packaged configs, sample log and documents into ``dest``.

    Parameters
    ----------
    dest : Path
        The folder; made (with its parents) if absent.
    force : bool
        Overwrite files that exist. Without it nothing is written when any file exists.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    InitError
        A file exists (and not ``force``), or a file cannot be written.
    """
    dest = Path(dest)
    files = init_files()
    if not force:
        exist = [dest / rel for rel in files if (dest / rel).exists()]
        if exist:
            raise InitError(
                f"{exist[0]}: exists ({len(exist)} of the {len(files)} files to write exist); "
                "pass --force to overwrite"
            )
    written = []
    for rel in files:
        target = dest / rel
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(packaged(rel).read_bytes())
        except OSError as exc:
            raise InitError(f"{target}: cannot write ({exc.strerror or exc})") from None
        written.append(target)
    return written


@dataclass(frozen=True)
class Plan:
    """What ``reproduce`` runs, validated before anything runs."""

    experiments: list[Experiment]
    sweeps: list[Sweep]
    study_files: list[Path]


def make_plan(root: Path) -> Plan:
    """Load the paper experiments and the studies under ``root``.

    Raises
    ------
    ReproduceError
        A paper config or the studies folder is missing.
    scararepro.config.ConfigError
        A config is invalid (one line naming the file, key and line).
    scararepro.results.prerun.PreRunError
        A trial cannot run as configured (the check ``run`` and ``sweep`` make).
    """
    from scararepro.config import load_experiment
    from scararepro.report.build import PAPER_EXPERIMENTS
    from scararepro.results.prerun import check_trials, plausibility_warnings
    from scararepro.sweeps.spec import load_sweep

    root = Path(root)
    hint = f"(run `scararepro init {root}` to write the configs)"
    configs = [root / spec.config for spec in PAPER_EXPERIMENTS]
    for cfg in configs:
        if not cfg.is_file():
            raise ReproduceError(f"{cfg}: no such config {hint}")
    if not (root / STUDIES).is_dir():
        raise ReproduceError(f"{root / STUDIES}: no such folder {hint}")
    studies = sorted((root / STUDIES).glob("*.yaml"))
    exps = [load_experiment(cfg) for cfg in configs]
    sweeps = [load_sweep(s) for s in studies]
    checked: list[tuple[Path, list]] = [
        (cfg, list(exp.trials)) for cfg, exp in zip(configs, exps, strict=True)
    ]
    checked += [(s, [t.config for t in sw.trials]) for s, sw in zip(studies, sweeps, strict=True)]
    for file, trials in checked:  # every trial, before anything runs (as run and sweep)
        check_trials(file, trials)
    for file, trials in checked:
        for w in plausibility_warnings(file, trials):
            print(f"warning: {w}", file=sys.stderr, flush=True)
    return Plan(exps, sweeps, studies)


def trial_steps(cfg: Any) -> float:
    """The cost weight of one trial for the time estimate: its samples ``T / Ts`` (the loop's
    time is proportional to them); 0 for a logged trial, which is only read."""
    if getattr(cfg, "source", "sim") == "log":
        return 0.0
    return float(cfg.timing.T) / float(cfg.timing.Ts)


@dataclass
class Overall:
    """Progress over every trial of a reproduction, with a time estimate.

    The estimate weighs each trial by its samples (:func:`trial_steps`): the time taken so
    far per sample of the trials that ran (not the stored ones, which a rerun skips) times
    the samples still to go. It assumes that every trial left will run.
    """

    trials: int
    steps: float
    done: int = 0
    done_steps: float = 0.0
    ran_steps: float = 0.0
    t0: float = field(default_factory=time.perf_counter)
    shown: float = field(default_factory=time.perf_counter)

    @classmethod
    def of(cls, plan: Plan) -> Overall:
        cfgs = [c for e in plan.experiments for c in e.trials]
        cfgs += [t.config for sw in plan.sweeps for t in sw.trials]
        return cls(len(cfgs), sum(trial_steps(c) for c in cfgs))

    def add(self, cfg: Any, skipped: bool) -> None:
        w = trial_steps(cfg)
        self.done += 1
        self.done_steps += w
        if not skipped:
            self.ran_steps += w

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining_s(self) -> float:
        """Estimated seconds left (inf before the first trial that ran)."""
        if self.ran_steps <= 0:
            return float("inf")
        return max(0.0, self.steps - self.done_steps) * self.elapsed() / self.ran_steps

    def line(self, where: str) -> str:
        from scararepro.cli.console import clock

        pct = 100.0 * self.done_steps / self.steps if self.steps else 100.0
        left = self.remaining_s()
        eta = f", about {clock(left)} left" if math.isfinite(left) else ""
        return (
            f"reproduce: {self.done}/{self.trials} trials, {pct:.0f} % of the samples, "
            f"{clock(self.elapsed())} elapsed{eta} ({where})"
        )


#: Seconds between two overall progress lines of ``reproduce`` (and one per experiment
#: and study).
OVERALL_EVERY_S = 30.0


def _du(path: Path) -> int:
    """Bytes of the files under ``path`` (0 when absent)."""
    p = Path(path)
    if not p.exists():
        return 0
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file() and not f.is_symlink())


def run_plan(
    plan: Plan, runs: Path, *, workers: int | None = None, quiet: bool = False,
    summary: dict[str, Any] | None = None,
) -> int:  # fmt: skip
    """Run the experiments, then the sweeps (both resume); return the first non-zero code.

    ``workers``: processes of the sweeps' local pool (default: one per core). ``quiet``:
    only warnings, errors and the overall progress lines. ``summary``: filled with what ran
    (the ``--json`` document's ``experiments`` and ``studies``); nothing is printed on stdout
    when it is given.
    """
    from scararepro.cli.console import run_with_console, run_with_progress
    from scararepro.cli.space import refine_after_sweep
    from scararepro.results.logs import read_trial_log
    from scararepro.sweeps.executors import make_executor

    # every log trial is read and validated before anything runs or is written (as `run`
    # does); a bad log raises scararepro.results.logdata.LogError
    logs = [
        {c.name: read_trial_log(c) for c in e.trials if c.source == "log"} for e in plan.experiments
    ]
    for given in logs:
        for data in given.values():
            for w in data.warnings:
                print(f"warning: {w}", file=sys.stderr, flush=True)
    silent = quiet or summary is not None
    overall = Overall.of(plan)

    def tell(where: str, force: bool = False) -> None:
        if force or time.perf_counter() - overall.shown >= OVERALL_EVERY_S:
            print(overall.line(where), file=sys.stderr, flush=True)
            overall.shown = time.perf_counter()

    exps_out: list[dict[str, Any]] = []
    for exp, given in zip(plan.experiments, logs, strict=True):
        cfgs = {c.name: c for c in exp.trials}
        counts: dict[str, int] = {}
        stored = [0]

        def on_trial(o, cfgs=cfgs, counts=counts, stored=stored, name=exp.folder) -> None:
            overall.add(cfgs[o.name], o.skipped)
            st = str(o.metrics.get("status"))
            counts[st] = counts.get(st, 0) + 1
            stored[0] += bool(o.skipped)
            tell(name)

        code = run_with_console(
            exp, runs, resume=True, profile=False, t_import=0.0, logs=given,
            quiet=silent, on_trial=on_trial,
        )  # fmt: skip
        exps_out.append({"experiment": exp.name, "results": str(Path(runs) / exp.folder),
                         "trials": len(exp.trials), "stored": stored[0], "counts": counts,
                         "exit_code": code})  # fmt: skip
        tell(f"{exp.folder} done", force=True)
        if code:
            return _fill(summary, exps_out, [], code)
    studies_out: list[dict[str, Any]] = []
    for path, sw in zip(plan.study_files, plan.sweeps, strict=True):
        if not silent:
            print(f"== {path}", file=sys.stderr, flush=True)

        def on_result(st, row, skipped, name=sw.name) -> None:
            overall.add(st.config, skipped)
            tell(name)

        done, code = run_with_progress(
            sw, runs, executor=make_executor("local", workers=workers), resume=True,
            quiet=silent, on_trial=on_result,
        )  # fmt: skip
        item: dict[str, Any] = {"study": str(path), "exit_code": code}
        if done is not None:
            item.update(done.as_json())
        studies_out.append(item)
        tell(f"{sw.name} done", force=True)
        if code:
            return _fill(summary, exps_out, studies_out, code)
        refine_after_sweep(sw, runs, quiet=silent)  # a design study's best point (model.md 7)
    return _fill(summary, exps_out, studies_out, 0)


def _fill(summary: dict[str, Any] | None, exps: list, studies: list, code: int) -> int:
    if summary is not None:
        summary["experiments"] = exps
        summary["studies"] = studies
    return code


def reproduce(
    root: Path, runs: Path, reports: Path, pdf: bool = True, *, workers: int | None = None,
    quiet: bool = False, as_json: bool = False,
) -> int:  # fmt: skip
    """Run everything ``make reproduce`` runs from ``root``'s configs; return the exit code.

    Parameters
    ----------
    root : Path
        A folder holding ``configs/paper`` and ``configs/studies`` (a checkout, or a folder
        written by :func:`init_folder`).
    runs, reports : Path
        The results folder and the report folder.
    pdf : bool
        Also render and check ``report.pdf``.
    workers : int, optional
        Processes of the sweeps' local pool (default: one per core).
    quiet : bool
        Only warnings, errors, the overall progress lines and the report's path.
    as_json : bool
        Print one JSON document on stdout at the end (:func:`summary_document`) and nothing
        else there; progress stays on stderr.

    Returns
    -------
    int
        0 when every run, the report and the check succeed; else the first failing code.

    Raises
    ------
    ReproduceError, scararepro.config.ConfigError, scararepro.results.storage.ResultsError,
    scararepro.report.build.PdfUnavailable
        Bad input, damaged results, or no PDF renderer (the HTML is written first).
    """
    from scararepro.report import check as check_report
    from scararepro.report.build import build_report

    t0 = time.perf_counter()
    plan = make_plan(root)
    summary: dict[str, Any] | None = {} if as_json else None
    code = run_plan(plan, runs, workers=workers, quiet=quiet, summary=summary)
    index = None
    check = None
    if not code:
        index = build_report(runs, reports, pdf=pdf)
        if not as_json:
            print(f"report written to {index}", flush=True)
        args = [str(reports)] + ([] if pdf else ["--no-pdf"])
        if as_json:  # the check's lines go to stderr; stdout holds only the document
            with contextlib.redirect_stdout(sys.stderr):
                check = check_report.main(args)
        else:
            check = check_report.main(args)
        code = check
    if summary is not None:
        doc = summary_document(summary, runs, reports, index, check, code,
                               time.perf_counter() - t0)  # fmt: skip
        print(json.dumps(doc, indent=2, allow_nan=False), flush=True)
    return code


def summary_document(
    summary: dict[str, Any], runs: Path, reports: Path, index: Path | None,
    check: int | None, code: int, wall_s: float,
) -> dict[str, Any]:  # fmt: skip
    """The ``reproduce --json`` document: what ran per experiment and study, the report,
    the check's exit code, the wall time [s] and the disk use [bytes] of both folders."""
    return {
        "results": str(runs),
        "reports": str(reports),
        "experiments": summary.get("experiments", []),
        "studies": summary.get("studies", []),
        "trials": sum(e["trials"] for e in summary.get("experiments", []))
        + sum(int(s.get("total", 0)) for s in summary.get("studies", [])),
        "report": None if index is None else str(index),
        "check_exit_code": check,
        "exit_code": code,
        "wall_s": round(wall_s, 3),
        "disk_bytes": {"results": _du(runs), "reports": _du(reports)},
    }
