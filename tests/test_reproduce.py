"""``scararepro reproduce``'s progress, ``--workers``, ``-q`` and ``--json`` (issue 25.5), on a
small folder shaped like ``init``'s: both paper experiments at T = 1 s and one tiny study.

The CliRunner's stderr is not a terminal, as in CI's log: the progress is plain lines that
nothing cuts to 80 columns."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import yaml
from test_packaged import _paper_runs

from scararepro.cli import reproduce as rp
from scararepro.report import build as report


def _root(tmp_path: Path, replicates: int = 2) -> tuple[Path, Path]:
    root = tmp_path / "w"
    (root / "configs" / "paper").mkdir(parents=True)
    (root / "configs" / "studies").mkdir()
    runs = _paper_runs(tmp_path)
    for spec in report.PAPER_EXPERIMENTS:
        (tmp_path / f"{spec.name}.yaml").rename(root / spec.config)
    study = {
        "base": "../paper/exp2-saturations.yaml",
        "sweep": {"name": "tiny-study-with-a-long-name-so-that-its-progress-line-is-wide",
                  "grid": {"controller.gains.b2": [2.0, 5.0]}, "replicates": replicates},
    }  # fmt: skip
    (root / "configs/studies/tiny.yaml").write_text(yaml.safe_dump(study), encoding="utf-8")
    return root, runs


@pytest.fixture(scope="module")
def json_run(tmp_path_factory):
    from typer.testing import CliRunner

    from scararepro.cli.app import app

    tmp = tmp_path_factory.mktemp("repro")
    root, runs = _root(tmp)
    try:
        runner = CliRunner(mix_stderr=False)  # click < 8.2
    except TypeError:
        runner = CliRunner()
    res = runner.invoke(app, ["reproduce", str(root), "--out", str(runs), "--no-pdf",
                              "--json", "--workers", "1"], catch_exceptions=False)  # fmt: skip
    return root, runs, res


def test_json_is_the_only_stdout_and_says_what_ran(json_run):
    root, runs, res = json_run
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)  # nothing else on stdout
    assert doc["exit_code"] == 0 and doc["check_exit_code"] == 0
    exps = {e["experiment"]: e for e in doc["experiments"]}
    assert set(exps) == {s.name for s in report.PAPER_EXPERIMENTS}
    # the paper runs were stored before: resumed, none rerun
    assert all(e["stored"] == e["trials"] == 3 and e["counts"] == {"ok": 3} for e in exps.values())
    (study,) = doc["studies"]
    assert study["total"] == 2 * 3 * 2 and study["ran"] == 12 and study["counts"] == {"ok": 12}
    assert doc["trials"] == 6 + 12
    assert doc["report"] == str(root / "reports" / "index.html")
    # the disk use is the files' sizes, recomputed here
    size = sum(f.stat().st_size for f in runs.rglob("*") if f.is_file())
    assert doc["disk_bytes"]["results"] == size > 0 and doc["disk_bytes"]["reports"] > 0
    assert doc["wall_s"] > 0


def test_progress_lines_are_whole_in_a_pipe(json_run):
    _, _, res = json_run
    lines = res.stderr.splitlines()
    overall = [ln for ln in lines if ln.startswith("reproduce: ")]
    assert overall, res.stderr
    assert overall[-1].startswith("reproduce: 18/18 trials, 100 % of the samples, ")
    assert "elapsed" in overall[-1] and "0:00:00 left" in overall[-1]
    # the study's own progress: a plain line at its end, longer than 80 columns, whole
    name = "tiny-study-with-a-long-name-so-that-its-progress-line-is-wide"
    study = [ln for ln in lines if ln.startswith(f"{name}: 12/12 trials (100 %)")]
    assert study and len(study[-1]) > 80 and study[-1].endswith("diverged 0, error 0")
    assert "━" not in res.stderr and "…" not in res.stderr  # no bar, nothing cut


def test_quiet_prints_no_trial_lines_or_tables(cli, tmp_path):
    root, runs = _root(tmp_path, replicates=1)
    res = cli("reproduce", root, "--out", runs, "--no-pdf", "-q")
    assert res.exit_code == 0, res.stderr
    assert "[1/3]" not in res.stderr and "== " not in res.stderr  # no per-trial / study lines
    assert "IAE" not in res.stdout  # no summary tables
    assert "report written to" in res.stdout and "reproduce: 12/12 trials" in res.stderr
    loud = cli("reproduce", root, "--out", runs, "--no-pdf")
    assert "IAE" in loud.stdout and "== " in loud.stderr  # without -q: the tables are there


def test_workers_must_be_positive(cli, tmp_path):
    res = cli("reproduce", tmp_path, "--workers", "0")
    assert res.exit_code == 2 and "--workers" in res.stderr


def test_time_estimate_weighs_trials_by_their_samples():
    """Unit of the estimate: the sample. 1 s spent on a 1000-sample trial, 3000 samples to
    go: 3 s left; a stored (skipped) trial shortens what is left, not the rate."""

    class Cfg:
        source = "sim"

        def __init__(self, T, Ts=0.001):
            self.timing = type("T", (), {"T": T, "Ts": Ts})()

    a, b, c = Cfg(1.0), Cfg(2.0), Cfg(1.0)
    o = rp.Overall(trials=3, steps=sum(rp.trial_steps(x) for x in (a, b, c)))
    assert o.steps == pytest.approx(4000.0) and o.remaining_s() == float("inf")
    o.t0 = time.perf_counter() - 1.0
    o.add(a, skipped=False)
    assert o.remaining_s() == pytest.approx(3.0, rel=0.05)
    o.add(b, skipped=True)
    assert o.remaining_s() == pytest.approx(1.0, rel=0.05)
    assert "2/3 trials, 75 % of the samples" in o.line("x")
    log = type("L", (), {"source": "log"})()
    assert rp.trial_steps(log) == 0.0
