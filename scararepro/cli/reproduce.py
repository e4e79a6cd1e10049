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

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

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


def run_plan(plan: Plan, runs: Path) -> int:
    """Run the experiments, then the sweeps (both resume); return the first non-zero code."""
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
    for exp, given in zip(plan.experiments, logs, strict=True):
        code = run_with_console(exp, runs, resume=True, profile=False, t_import=0.0, logs=given)
        if code:
            return code
    for path, sw in zip(plan.study_files, plan.sweeps, strict=True):
        print(f"== {path}", file=sys.stderr, flush=True)
        _, code = run_with_progress(sw, runs, executor=make_executor("local"), resume=True)
        if code:
            return code
        refine_after_sweep(sw, runs)  # a design study's best-point search (docs/model.md 7)
    return 0


def reproduce(root: Path, runs: Path, reports: Path, pdf: bool = True) -> int:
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

    plan = make_plan(root)
    code = run_plan(plan, runs)
    if code:
        return code
    index = build_report(runs, reports, pdf=pdf)
    print(f"report written to {index}", flush=True)
    return check_report.main([str(reports)] + ([] if pdf else ["--no-pdf"]))
